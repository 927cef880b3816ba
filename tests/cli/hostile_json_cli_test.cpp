// JSON inputs, solids files and images through the CLI as an attacker gives them (issue 9,
// cases 1, 9 and 12): one clean error line, fast, for nesting, devices, FIFOs, oversized and
// runaway files; escaped control characters; no nlohmann text; wrong cache metadata remade.
#include <cubist/core/hash.h>

#include "test_support.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/stat.h>

using namespace cubist;
using cubist::test::spit;
using cubist::test::expectErrorLine;
using cubist::test::runCubist;
using cubist::test::runCubistFor;

namespace fs = std::filesystem;

using cubist::test::put;

namespace {

/// A valid .cbs file holding no solids and `metadata`.
std::string emptySolids(const std::string& metadata)
{
    std::string payload;
    put<std::uint32_t>(payload, std::uint32_t(metadata.size()));
    payload += metadata;
    put<std::uint64_t>(payload, 0);
    std::string f = "CBSOLIDS";
    put<std::uint32_t>(f, 1);
    put<std::uint32_t>(f, 0);
    put<std::uint64_t>(f, payload.size());
    put<std::uint64_t>(f, fnv1a64(payload));
    return f + payload;
}

/// A folder holding sq.vdb (the moving square, 64x48x16) and a FIFO "fifo".
class HostileJsonCli : public ::testing::Test {
protected:
    void SetUp() override
    {
        const auto r = runCubist({"ingest", test::sourcePath("data-samples/moving_square"), "-o", sq});
        ASSERT_EQ(r.status, 0) << r.err;
        ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    }
    test::TempDir d;
    const std::string sq = d / "sq.vdb";
    const std::string fifo = d / "fifo";
    const std::string out = d / "out";

    test::RunResult render(const std::vector<std::string>& extra)
    {
        std::vector<std::string> args = {"render", sq, "-o", out, "--frames", "0:1"};
        args.insert(args.end(), extra.begin(), extra.end());
        return runCubistFor(30, args);
    }
    test::RunResult renderParams(const std::string& json, const std::vector<std::string>& extra = {})
    {
        spit(d / "p.json", json);
        std::vector<std::string> args = {"--params", d / "p.json"};
        args.insert(args.end(), extra.begin(), extra.end());
        return render(args);
    }
    test::RunResult sliceKeys(const std::string& json)
    {
        spit(d / "k.json", json);
        return runCubistFor(30, {"slice", sq, "--keys", d / "k.json", "-o", d / "slices/s.####.exr"});
    }
};

} // namespace

TEST_F(HostileJsonCli, DeeplyNestedStyleFileIsOneErrorLine)
{
    const std::string deep = std::string(100000, '[') + std::string(100000, ']');
    expectErrorLine(renderParams(R"({"paint": {"length": )" + deep + "}}"), {"p.json", "nested deeper than 64"});
    expectErrorLine(renderParams(R"({"paint": {"length": [[[[1]]]]}})"), {"p.json", "paint.length"});
    spit(d / "l.json", R"({"lines": )" + deep + "}");
    expectErrorLine(render({"--style", "shards", "--lines", d / "l.json"}), {"l.json", "nested deeper than 64"});
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(HostileJsonCli, ControlCharactersInKeysAreEscaped)
{
    expectErrorLine(renderParams(R"({"paint": {"bad\nkey": 1}})"), {"p.json", "unknown key paint.bad\\nkey"});
    expectErrorLine(renderParams(R"({"\u001b[2J": 1})"), {"p.json", "unknown key \\x1b[2J", "expected one of"});
    expectErrorLine(renderParams(R"({"tiles": {"a\u0000tail": 1}})"), {"p.json", "unknown key tiles.a\\x00tail: expected one of"});
}

TEST_F(HostileJsonCli, NoLibraryTextForNumbersOrTypes)
{
    auto line = expectErrorLine(renderParams(R"({"paint": {"length": 1e999}})"), {"p.json", "1e999"});
    EXPECT_EQ(line.find("json.exception"), std::string::npos) << line;
    // solids metadata that is JSON but not an object, or with a "kind" of another type
    for (const std::string& meta : std::vector<std::string>{"[1]", R"({"kind": 5})", "\"shards\"", "{\"kind\": [[[[[[1]]]]]]}", "{not json"}) {
        spit(d / "s.cbs", emptySolids(meta));
        line = expectErrorLine(render({"--style", "shards", "--solids", d / "s.cbs"}), {"s.cbs"});
        EXPECT_EQ(line.find("json.exception"), std::string::npos) << line;
        EXPECT_EQ(line.find("internal error"), std::string::npos) << line;
    }
    spit(d / "s.cbs", emptySolids(R"({"kind": 5})"));
    expectErrorLine(render({"--style", "shards", "--solids", d / "s.cbs"}), {"s.cbs", "\"kind\"", "a string"});
}

TEST_F(HostileJsonCli, DevicesAndFifosAreRefusedAtOnce)
{
    expectErrorLine(render({"--params", fifo}), {fifo, "FIFO", "not a regular file"});
    expectErrorLine(render({"--params", "/dev/zero"}), {"/dev/zero", "not a regular file"});
    expectErrorLine(render({"--style", "shards", "--lines", fifo}), {fifo, "not a regular file"});
    expectErrorLine(render({"--style", "shards", "--lines", "/dev/zero"}), {"/dev/zero", "not a regular file"});
    expectErrorLine(renderParams(R"({"style": "shards", "shards": {"lines": "/dev/zero"}})"), {"/dev/zero", "not a regular file"});
    expectErrorLine(render({"--style", "paint", "--solids", fifo}), {fifo, "not a regular file"});
    expectErrorLine(render({"--style", "paint", "--solids", "/dev/zero"}), {"/dev/zero", "not a regular file"});
    expectErrorLine(renderParams(R"({"paint": {"atlas": [")" + fifo + "\"]}}"), {fifo, "not a regular file"});
    expectErrorLine(renderParams(R"({"paint": {"texture": "/dev/zero"}})"), {"/dev/zero", "not a regular file"});
    const std::string fifoMp4 = d / "b.mp4";
    ASSERT_EQ(::mkfifo(fifoMp4.c_str(), 0600), 0);
    expectErrorLine(renderParams(R"({"style": "shards", "shards": {"video_b": ")" + fifoMp4 + "\"}}",
                                 {"--lines", test::sourcePath("data-samples/box_lines.json")}),
                    {fifoMp4, "not a regular file"});
    expectErrorLine(runCubistFor(30, {"slice", sq, "--keys", fifo, "-o", d / "s.####.exr"}), {fifo, "not a regular file"});
    expectErrorLine(runCubistFor(30, {"slice", sq, "--keys", "/dev/zero", "-o", d / "s.####.exr"}),
                    {"/dev/zero", "not a regular file"});
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(HostileJsonCli, OversizedStyleFilesStateTheCap)
{
    expectErrorLine(renderParams(R"({"paint": {"length": 20}})" + std::string(std::size_t(1) << 21, ' ')),
                    {"p.json", "1048576"});
}

TEST_F(HostileJsonCli, ImagesAreMeasuredBeforeTheyAreDecoded)
{
    // a PNG header claiming 2^30 x 2^30 pixels: refused from its header, naming the budget
    std::string png = "\x89PNG\r\n\x1a\n";
    png += std::string("\0\0\0\x0dIHDR", 8);
    png += std::string("\x40\0\0\0\x40\0\0\0\x08\x02\0\0\0", 13);
    png += std::string(4, '\0'); // CRC (never reached)
    spit(d / "huge.png", png);
    expectErrorLine(renderParams(R"({"paint": {"atlas": [")" + d / "huge.png" + "\"]}}"),
                    {"huge.png", "1073741824x1073741824", "memory limit"});
    expectErrorLine(renderParams(R"({"paint": {"texture": ")" + d / "huge.png" + "\"}}"), {"huge.png", "memory limit"});
}

TEST_F(HostileJsonCli, RunawayKeysFilesNameTheLimit)
{
    expectErrorLine(sliceKeys(R"({"frames": 2147483647, "keys": [{"frame": 0, "time": 1}]})"), {"k.json", "\"frames\"", "1000000"});
    expectErrorLine(sliceKeys(R"({"keys": [{"frame": 0, "center": [32, 24, 8], "normal": [0, 0, 1], "extent": [1e9, 1e9]}]})"),
                    {"k.json", "extent", "65536"});
    auto line = expectErrorLine(sliceKeys(R"({"keys": [{"frame": 1e300, "time": 1}]})"), {"k.json", "\"frame\"", "1000000"});
    EXPECT_EQ(line.find("nothing to write"), std::string::npos) << line;
    line = expectErrorLine(sliceKeys(R"({"keys": [{"frame": 0, "center": [1e308, 1, 1], "normal": [0, 1, 0]}]})"),
                           {"k.json", "center", "1000000"});
    EXPECT_EQ(line.find("zero length"), std::string::npos) << line;
    expectErrorLine(sliceKeys(R"({"keys": [{"frame": 0, "points": [[0, 0, 0], [900000, 0, 0], [0, 900000, 0]]}]})"),
                    {"k.json: key 0", "900000x900000", "65536"});
    EXPECT_FALSE(fs::exists(d / "slices"));
    // a sane keys file still slices
    const auto ok = sliceKeys(R"({"frames": 3, "keys": [{"frame": 0, "time": 1}, {"frame": 2, "time": 5}]})");
    EXPECT_EQ(ok.status, 0) << ok.err;
}

TEST_F(HostileJsonCli, CachedSolidsWithWrongMetadataAreRemade)
{
    auto r = render({"--style", "paint"});
    ASSERT_EQ(r.status, 0) << r.err;
    std::string cached;
    for (const auto& f : test::listFiles(sq + ".cubist-cache"))
        if (fs::path(f).filename().string().rfind("worms-", 0) == 0) cached = f;
    ASSERT_FALSE(cached.empty());
    for (const std::string& meta : std::vector<std::string>{"[1]", R"({"cache_key": 5})", "7", "{\"cache_key\": [[[[[[[[1]]]]]]]]}", "{not json"}) {
        spit(cached, emptySolids(meta));
        r = render({"--style", "paint"});
        EXPECT_EQ(r.status, 0) << meta << ": " << r.err;
        EXPECT_NE(r.err.find("remade"), std::string::npos) << meta << ": " << r.err;
        EXPECT_EQ(r.err.find("json.exception"), std::string::npos) << r.err;
        // remade as promised: the next run reads it without a note
        r = render({"--style", "paint"});
        EXPECT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(r.err.find("remade"), std::string::npos) << meta << ": " << r.err;
    }
}
