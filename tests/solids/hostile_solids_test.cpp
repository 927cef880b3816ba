// Solids files, cutting lines and plane keys as an attacker writes them (issue 9, cases 1, 9
// and 12): every count checked against the bytes that remain before memory is taken, version 0
// and unknown flags refused, JSON nesting bounded, magnitudes bounded and named.
#include <cubist/core/error.h>
#include <cubist/core/hash.h>
#include <cubist/solids/shards.h>
#include <cubist/solids/solids_file.h>
#include <cubist/volume/plane.h>

#include "test_support.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <sys/stat.h>

using namespace cubist;
using cubist::test::spit;
using namespace cubist::solids;

using cubist::test::put;

namespace {

/// A .cbs file around `payload`, with a valid checksum.
std::string cbs(const std::string& payload, std::uint32_t version = 1, std::uint32_t flags = 0)
{
    std::string f = "CBSOLIDS";
    put<std::uint32_t>(f, version);
    put<std::uint32_t>(f, flags);
    put<std::uint64_t>(f, payload.size());
    put<std::uint64_t>(f, fnv1a64(payload));
    return f + payload;
}

/// Metadata "{}" and the start of one solid (kind, id, t0, t1), before its track count.
std::string oneSolid(double t0 = 0, double t1 = 10, std::uint64_t count = 1)
{
    std::string p;
    put<std::uint32_t>(p, 2);
    p += "{}";
    put<std::uint64_t>(p, count);
    put<std::uint8_t>(p, 0);
    put<std::uint64_t>(p, 7);
    put<double>(p, t0);
    put<double>(p, t1);
    return p;
}

/// One solid with one track "x" of `n` declared control points, `have` of them present.
std::string trackPayload(std::uint32_t n, std::uint32_t have)
{
    std::string p = oneSolid();
    put<std::uint32_t>(p, 1);
    put<std::uint16_t>(p, 1);
    p += "x";
    put<double>(p, 0);
    put<double>(p, 10);
    put<std::uint32_t>(p, n);
    for (std::uint32_t i = 0; i < have; ++i) put<double>(p, i);
    return p;
}

/// readSolids fails with an IoError naming the file and `part`, and SolidsReader with the same
/// message, both as it reads a large file (through a buffer, a solid at a time) and a small one
/// (its bytes held).
/// readSolids' message for `file`, which must refuse it with an IoError naming it and `part`
/// ("" where it does not).
std::string refusal(const std::string& file, const std::string& part)
{
    try {
        readSolids(file);
        ADD_FAILURE() << "accepted; expected: " << part;
        return "";
    } catch (const IoError& e) {
        const std::string whole = e.what();
        EXPECT_NE(whole.find(part), std::string::npos) << whole;
        EXPECT_NE(whole.find(file), std::string::npos) << whole;
        return whole;
    }
}

void expectRefused(const std::string& bytes, const std::string& part)
{
    test::TempDir d;
    spit(d / "h.cbs", bytes);
    const std::string whole = refusal(d / "h.cbs", part);
    for (const std::uint64_t hold : {std::uint64_t(0), SolidsReader::kHoldBytes}) // streamed, held
        try {
            SolidsReader r(d / "h.cbs", hold);
            ADD_FAILURE() << "SolidsReader accepted; expected: " << part << " (hold " << hold << ")";
        } catch (const IoError& e) {
            EXPECT_EQ(std::string(e.what()), whole) << "hold " << hold;
        }
}

} // namespace

TEST(HostileSolidsFile, CountsAreCheckedAgainstTheBytesThatRemain)
{
    // a track declaring 0x7FFFFFFF control points (16 GiB) over a payload of a few bytes
    expectRefused(cbs(trackPayload(0x7FFFFFFF, 4)), "2147483647 control points");
    expectRefused(cbs(trackPayload(0xFFFFFFFF, 4)), "4294967295 control points");
    expectRefused(cbs(trackPayload(40, 39)), "40 control points");
    // huge solid, track, metadata and name counts
    {
        std::string p;
        put<std::uint32_t>(p, 0);
        put<std::uint64_t>(p, std::uint64_t(1) << 62);
        expectRefused(cbs(p), std::to_string(std::uint64_t(1) << 62) + " solids");
    }
    {
        std::string p = oneSolid();
        put<std::uint32_t>(p, 0xFFFFFFFF);
        expectRefused(cbs(p), "4294967295 tracks");
    }
    {
        std::string p;
        put<std::uint32_t>(p, 0xFFFFFFF0);
        expectRefused(cbs(p), "metadata of 4294967280 bytes");
    }
    {
        std::string p = oneSolid();
        put<std::uint32_t>(p, 1);
        put<std::uint16_t>(p, 65535);
        p += std::string(40, 'n'); // enough for one track's fixed fields, not for the name
        expectRefused(cbs(p), "name of 65535 bytes");
    }
    // a well-formed file of the same shape is read
    test::TempDir d;
    spit(d / "ok.cbs", cbs(trackPayload(4, 4)));
    const auto f = readSolids(d / "ok.cbs");
    ASSERT_EQ(f.solids.size(), 1u);
    EXPECT_EQ(f.solids[0].track("x").control.size(), 4u);
}

TEST(HostileSolidsFile, VersionZeroUnknownFlagsAndBadIntervalsAreRefused)
{
    expectRefused(cbs(trackPayload(4, 4), 0), "version 0");
    expectRefused(cbs(trackPayload(4, 4), 1, 1), "flags 0x1");
    expectRefused(cbs(trackPayload(4, 4), 1, 0x80000000u), "flags 0x80000000");
    // (Version 2, the track ranges of issue 10, is read now; the next one is refused.)
    expectRefused(cbs(trackPayload(4, 4), kSolidsFormatVersion + 1), "newer cubist");
    for (const auto& [t0, t1] : std::vector<std::pair<double, double>>{{std::nan(""), 1},
                                                                      {0, std::numeric_limits<double>::infinity()},
                                                                      {5, 1}}) {
        std::string p = oneSolid(t0, t1);
        put<std::uint32_t>(p, 0);
        expectRefused(cbs(p), "interval");
    }
}

TEST(HostileSolidsFile, VersionTwoTrackRangesAreCheckedAndRequired)
{
    // A version 2 track ends with its range: lo <= hi, never NaN; without it the record is short.
    expectRefused(cbs(trackPayload(4, 4), 2), "runs past the payload");
    for (const auto& [lo, hi] : std::vector<std::pair<double, double>>{{std::nan(""), 1}, {0, std::nan("")}, {2, 1}}) {
        std::string p = trackPayload(4, 4);
        put<double>(p, lo);
        put<double>(p, hi);
        expectRefused(cbs(p, 2), "expected lo <= hi");
    }
    std::string p = trackPayload(4, 4);
    put<double>(p, -std::numeric_limits<double>::infinity());
    put<double>(p, 0.5);
    test::TempDir d;
    spit(d / "ok.cbs", cbs(p, 2));
    const auto f = readSolids(d / "ok.cbs");
    EXPECT_EQ(f.solids[0].track("x").hi, 0.5);
    EXPECT_EQ(f.solids[0].track("x").at(10), 0.5); // control points 0..3 reach 3: held at 0.5
}

TEST(HostileSolidsFile, TheVersionReadIsTheFilesAndTheVersionWrittenIsTheCurrentOne)
{
    // `cubist info` names the version a file is in, not this build's: readSolids and both
    // SolidsReader paths (streamed, held) say 1 for a version 1 file and 2 for a version 2 one
    test::TempDir d;
    std::string v2 = trackPayload(4, 4);
    put<double>(v2, -std::numeric_limits<double>::infinity());
    put<double>(v2, std::numeric_limits<double>::infinity());
    spit(d / "v1.cbs", cbs(trackPayload(4, 4), 1));
    spit(d / "v2.cbs", cbs(v2, 2));
    for (const auto& [file, version] : std::vector<std::pair<std::string, std::uint32_t>>{{"v1.cbs", 1}, {"v2.cbs", 2}}) {
        EXPECT_EQ(readSolids(d / file).version, version) << file;
        for (const std::uint64_t hold : {std::uint64_t(0), SolidsReader::kHoldBytes})
            EXPECT_EQ(SolidsReader(d / file, hold).version(), version) << file << ", hold " << hold;
    }
    // written back, a version 1 file is in the current version, whatever the field says
    SolidsFile f = readSolids(d / "v1.cbs");
    f.version = 1;
    writeSolids(f, d / "again.cbs");
    const std::string bytes = test::slurp(d / "again.cbs");
    ASSERT_GE(bytes.size(), 12u);
    std::uint32_t written = 0;
    std::memcpy(&written, bytes.data() + 8, sizeof written);
    EXPECT_EQ(written, kSolidsFormatVersion);
    EXPECT_EQ(readSolids(d / "again.cbs").version, kSolidsFormatVersion);
    EXPECT_EQ(SolidsFile{}.version, kSolidsFormatVersion);
}

namespace {

/// A valid version 3 file of 5 solids of about 6 KB each (two fit a block of kSolidsBlockBytes,
/// 16 KiB, three do not), in 3 blocks (2, 2 and 1 solids), and where its parts lie.
struct V3File {
    std::string bytes;
    std::size_t headEnd = 0, indexAt = 0;
    std::uint64_t blocks = 0;
    V3File()
    {
        test::TempDir d;
        SolidsFile f;
        f.metadata = "{}";
        for (int k = 0; k < 5; ++k) {
            Solid s;
            s.id = std::uint64_t(k);
            s.t0 = 10 * k;
            s.t1 = 10 * k + 30;
            s.tracks.emplace_back("x", Track{BSplineLayout(s.t0, s.t1, 750), std::vector<double>(750, k)});
            f.solids.push_back(s);
        }
        writeSolids(f, d / "v3.cbs");
        bytes = test::slurp(d / "v3.cbs");
        locate();
    }
    void locate()
    {
        std::uint32_t metaLen = 0;
        std::memcpy(&metaLen, bytes.data() + 32, 4);
        headEnd = 32 + 4 + metaLen + 16;
        std::memcpy(&blocks, bytes.data() + headEnd - 8, 8);
        indexAt = bytes.size() - std::size_t(36 * blocks);
    }
    template <typename T>
    void set(std::size_t at, T v)
    {
        std::memcpy(&bytes[at], &v, sizeof(T));
    }
    template <typename T>
    T get(std::size_t at) const
    {
        T v;
        std::memcpy(&v, bytes.data() + at, sizeof(T));
        return v;
    }
    std::size_t entry(std::size_t k) const { return indexAt + 36 * k; }
    /// Block k's checksum, made right for its bytes as the index now places them.
    void resumBlock(std::size_t k)
    {
        const std::uint64_t a = get<std::uint64_t>(entry(k)), b = k + 1 < blocks ? get<std::uint64_t>(entry(k + 1)) : indexAt - 32;
        set<std::uint64_t>(entry(k) + 28, fnv1a64(bytes.substr(std::size_t(32 + a), std::size_t(b - a))));
    }
    /// The header's checksum, made right for the head and the index as they are now.
    std::string resummed()
    {
        locate();
        set<std::uint64_t>(24, fnv1a64(bytes.substr(32, headEnd - 32) + bytes.substr(indexAt)));
        return bytes;
    }
};

/// readSolids refuses `bytes` with an IoError naming the file and `part`, and SolidsReader with
/// the same message: held, when it opens; streamed, when it opens or when the blocks are read.
void expectRefused3(const std::string& bytes, const std::string& part)
{
    test::TempDir d;
    spit(d / "h.cbs", bytes);
    const std::string whole = refusal(d / "h.cbs", part);
    if (whole.empty()) return;
    try {
        SolidsReader r(d / "h.cbs");
        ADD_FAILURE() << "held SolidsReader accepted; expected: " << part;
    } catch (const IoError& e) {
        EXPECT_EQ(std::string(e.what()), whole);
    }
    try {
        SolidsReader r(d / "h.cbs", 0);
        for (const std::uint32_t i : r.meeting(-1e300, 1e300)) (void)r.read(i);
        ADD_FAILURE() << "streamed SolidsReader read every solid; expected: " << part;
    } catch (const IoError& e) {
        EXPECT_EQ(std::string(e.what()), whole);
    }
}

} // namespace

TEST(HostileSolidsFile, VersionThreeBlockIndexesThatLieAreRefused)
{
    const V3File good;
    ASSERT_EQ(good.blocks, 3u);
    {
        test::TempDir d;
        spit(d / "ok.cbs", good.bytes);
        EXPECT_EQ(readSolids(d / "ok.cbs").solids.size(), 5u);
    }
    // block counts of 2^31 and 2^62 over a file of 30 KB, before any memory is taken
    for (const std::uint64_t n : {std::uint64_t(1) << 31, std::uint64_t(1) << 62}) {
        V3File f = good;
        f.set<std::uint64_t>(f.headEnd - 8, n);
        expectRefused3(f.bytes, std::to_string(n) + " blocks, but only");
    }
    {
        V3File f = good; // a solid count of 2^62 (the index and its checksum right)
        f.set<std::uint64_t>(f.headEnd - 16, std::uint64_t(1) << 62);
        expectRefused3(f.resummed(), std::to_string(std::uint64_t(1) << 62) + " solids, but only");
    }
    {
        V3File f = good; // no blocks for 5 solids: the index is the records' last 108 bytes' place
        f.set<std::uint64_t>(f.headEnd - 8, 0);
        expectRefused3(f.resummed(), "5 solids in 0 blocks");
    }
    {
        V3File f = good;
        f.set<std::uint64_t>(f.entry(0), f.get<std::uint64_t>(f.entry(0)) + 1);
        expectRefused3(f.resummed(), "block 0 of 3 starts at byte");
    }
    {
        // block 1 starts 8 bytes late: block 0's bytes are not the ones summed; summed again,
        // they hold more than its 2 solids
        V3File f = good;
        f.set<std::uint64_t>(f.entry(1), f.get<std::uint64_t>(f.entry(1)) + 8);
        expectRefused3(f.resummed(), "checksum mismatch in block 0 of 3");
        f.resumBlock(0);
        f.resumBlock(1);
        expectRefused3(f.resummed(), "block 0 of 3 longer than its 2 solids");
    }
    {
        V3File f = good; // block 2 starts after the index does
        f.set<std::uint64_t>(f.entry(2), f.indexAt);
        expectRefused3(f.resummed(), "block 2 of 3: 1 solids in no bytes");
    }
    {
        V3File f = good; // counts: none, too many, fewer than the head's
        f.set<std::uint32_t>(f.entry(1) + 8, 0);
        expectRefused3(f.resummed(), "block 1 of 3 holds 0 solids, expected 1 to 3");
        f.set<std::uint32_t>(f.entry(1) + 8, 3);
        expectRefused3(f.resummed(), "block 2 of 3 holds 1 solids, expected 1 to 0");
        f.set<std::uint32_t>(f.entry(1) + 8, 1);
        expectRefused3(f.resummed(), "the blocks hold 4 solids, the head says 5");
        // 3 and 1, adding up: block 0 has the bytes of 2
        f.set<std::uint32_t>(f.entry(0) + 8, 3);
        expectRefused3(f.resummed(), "runs past the payload");
    }
    {
        V3File f = good; // intervals: not finite, and not its solids'
        f.set<double>(f.entry(1) + 20, std::nan(""));
        expectRefused3(f.resummed(), "block 1 of 3: interval [20, nan] is not a finite interval");
        f.set<double>(f.entry(1) + 20, 70);
        f.set<double>(f.entry(1) + 12, 19);
        expectRefused3(f.resummed(), "block 1 of 3: its interval is [19, 70], its solids' [20, 60]");
        // wider than its solids' would let a window's reader skip it wrongly when narrower:
        f.set<double>(f.entry(1) + 12, 21);
        expectRefused3(f.resummed(), "block 1 of 3: its interval is [21, 70], its solids' [20, 60]");
    }
    {
        V3File f = good; // a block's own checksum
        f.set<std::uint64_t>(f.entry(2) + 28, f.get<std::uint64_t>(f.entry(2) + 28) ^ 1);
        expectRefused3(f.resummed(), "checksum mismatch in block 2 of 3");
        V3File g = good; // its records changed, the index not: the header's checksum holds
        g.bytes[g.indexAt - 100] ^= 0x10;
        expectRefused3(g.bytes, "checksum mismatch in block 2 of 3");
    }
}

TEST(HostileSolidsFile, OnlyRegularFiles)
{
    test::TempDir d;
    try {
        readSolids(d.path());
        ADD_FAILURE() << "a folder was read as a solids file";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("a folder"), std::string::npos) << e.what();
    }
    try {
        readSolids(d / "missing.cbs");
        ADD_FAILURE();
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("missing.cbs"), std::string::npos) << e.what();
    }
    // SolidsReader alike: a folder, a missing file, a FIFO (never opened for reading: no block)
    for (const std::string& p : {d.path(), std::string(d / "missing.cbs")})
        try {
            SolidsReader r(p);
            ADD_FAILURE() << "SolidsReader accepted " << p;
        } catch (const IoError& e) {
            EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
        }
    const std::string fifo = d / "fifo.cbs";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    for (int k = 0; k < 2; ++k)
        try {
            if (k == 0) readSolids(fifo);
            else SolidsReader r(fifo);
            ADD_FAILURE() << "a FIFO was read as a solids file";
        } catch (const IoError& e) {
            EXPECT_NE(std::string(e.what()).find("FIFO"), std::string::npos) << e.what();
        }
}

namespace {

std::string linesError(const std::string& text, int W = 64, int H = 48)
{
    try {
        parseCuttingLines(text, "l.json", W, H);
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no error for " << text.substr(0, 200);
    return {};
}

std::string key(const std::string& frame, const std::string& center, const std::string& direction)
{
    return R"({"lines": [{"keys": [{"frame": )" + frame + R"(, "center": )" + center + R"(, "direction": )" +
           direction + "}]}]}";
}

} // namespace

TEST(HostileCuttingLines, NestingNumbersAndMagnitudes)
{
    const std::string deep = std::string(100000, '[') + std::string(100000, ']');
    EXPECT_NE(linesError(R"({"lines": )" + deep + "}").find("nested deeper than 64"), std::string::npos);
    std::string m = linesError(key("1e999", "[1, 1]", "[1, 0]"));
    EXPECT_EQ(m.find("json.exception"), std::string::npos) << m;
    EXPECT_NE(m.find("l.json"), std::string::npos) << m;
    m = linesError(key("1e300", "[1, 1]", "[1, 0]"));
    EXPECT_NE(m.find("frame"), std::string::npos) << m;
    EXPECT_NE(m.find("1000000"), std::string::npos) << m;
    m = linesError(key("0", "[1, 1]", "[1e308, 1e308]"));
    EXPECT_NE(m.find("direction"), std::string::npos) << m;
    EXPECT_NE(m.find("1000000"), std::string::npos) << m;
    for (const std::string& text : std::vector<std::string>{R"({"lines": {"a": 1}})", R"({"lines": [5]})", R"({"lines": [{"keys": [5]}]})",
                                   R"({"lines": [{"keys": [[1]]}]})", R"({"lines": [{"keys": {"frame": 0}}]})",
                                   "null", "[]", key("\"0\"", "[1, 1]", "[1, 0]"), key("0", "{}", "[1, 0]"),
                                   key("0", "[1, 1]", "[1, 0, 0]"), key("0", "[1, \"a\"]", "[1, 0]")}) {
        m = linesError(text);
        EXPECT_EQ(m.find("json.exception"), std::string::npos) << m;
        EXPECT_NE(m.find("l.json"), std::string::npos) << m;
    }
}

TEST(HostileCuttingLines, FilesAreSmallRegularFiles)
{
    test::TempDir d;
    spit(d / "big.json", key("0", "[1, 1]", "[1, 0]") + std::string((std::size_t(16) << 20) + 1, ' '));
    try {
        readCuttingLines(d / "big.json", 64, 48);
        ADD_FAILURE() << "a 16 MiB lines file was read";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("16777216"), std::string::npos) << e.what();
    }
    try {
        readCuttingLines(d.path(), 64, 48);
        ADD_FAILURE() << "a folder was read as a lines file";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("a folder"), std::string::npos) << e.what();
    }
}

namespace {

std::string keysError(const std::string& text)
{
    test::TempDir d;
    spit(d / "k.json", text);
    int frames = 0;
    try {
        volume::readPlaneKeys(d / "k.json", frames);
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("k.json"), std::string::npos) << m;
        EXPECT_EQ(m.find("json.exception"), std::string::npos) << m;
        return m;
    }
    ADD_FAILURE() << "no error for " << text.substr(0, 200) << " (frames " << frames << ")";
    return {};
}

} // namespace

TEST(HostilePlaneKeys, FramesExtentsAndCoordinatesAreBounded)
{
    std::string m = keysError(R"({"frames": 2147483647, "keys": [{"frame": 0, "time": 1}]})");
    EXPECT_NE(m.find("\"frames\""), std::string::npos) << m;
    EXPECT_NE(m.find("1000000"), std::string::npos) << m;
    m = keysError(R"({"frames": 10000000000, "keys": [{"frame": 0, "time": 1}]})");
    EXPECT_NE(m.find("1000000"), std::string::npos) << m;
    m = keysError(R"({"keys": [{"frame": 0, "center": [1, 1, 1], "normal": [0, 0, 1], "extent": [1e9, 1e9]}]})");
    EXPECT_NE(m.find("extent"), std::string::npos) << m;
    EXPECT_NE(m.find("65536"), std::string::npos) << m;
    m = keysError(R"({"keys": [{"frame": 1e300, "time": 1}]})");
    EXPECT_NE(m.find("\"frame\""), std::string::npos) << m;
    EXPECT_NE(m.find("1000000"), std::string::npos) << m;
    EXPECT_EQ(m.find("nothing to write"), std::string::npos) << m;
    m = keysError(R"({"keys": [{"frame": 0, "center": [1e308, 1, 1], "normal": [0, 0, 1]}]})");
    EXPECT_NE(m.find("center"), std::string::npos) << m;
    EXPECT_NE(m.find("1000000"), std::string::npos) << m;
    EXPECT_EQ(m.find("zero length"), std::string::npos) << m;
    m = keysError(R"({"keys": [{"frame": 0, "center": [1, 1, 1], "normal": [0, 0, 0]}]})");
    EXPECT_NE(m.find("key 0 normal"), std::string::npos) << m;
    m = keysError(R"({"keys": [{"frame": 0, "time": 1e300}]})");
    EXPECT_NE(m.find("\"time\""), std::string::npos) << m;
    m = keysError(R"({"keys": [{"frame": -5, "time": 1}]})");
    EXPECT_NE(m.find("no frames"), std::string::npos) << m;
    m = keysError("{\"keys\": " + std::string(100000, '[') + std::string(100000, ']') + "}");
    EXPECT_NE(m.find("nested deeper than 64"), std::string::npos) << m;
    m = keysError(R"({"keys": [{"frame": 1e999, "time": 1}]})");
    for (const std::string& text : std::vector<std::string>{R"({"frames": "9", "keys": [{"frame": 0, "time": 1}]})", R"({"keys": [5]})",
                                   R"({"keys": {"frame": 0}})", R"({"keys": [{"frame": 0, "points": [1, 2, 3]}]})",
                                   R"({"keys": [{"frame": 0, "center": [1, 1, 1], "normal": [0, 0, 1], "up": 5}]})",
                                   "[]", "null"})
        keysError(text);
}

TEST(HostilePlaneKeys, PlanesLargerThanAnImageAreRefused)
{
    test::TempDir d;
    spit(d / "k.json", R"({"keys": [{"frame": 0, "points": [[0, 0, 0], [900000, 0, 0], [0, 900000, 0]]}]})");
    int frames = 0;
    const auto keys = volume::readPlaneKeys(d / "k.json", frames);
    volume::CubeInfo dims;
    dims.width = 16;
    dims.height = 12;
    dims.depth = 10;
    try {
        volume::interpolatePlane(keys, 0, dims, 0, 0);
        ADD_FAILURE() << "a 900000 x 900000 plane was accepted";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("65536"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("k.json: key 0"), std::string::npos) << e.what();
    }
    // a plane between two keys that degenerates names both keys
    spit(d / "k.json", R"({"keys": [{"frame": 0, "center": [8, 6, 5], "normal": [0, 0, 1]},
                                    {"frame": 10, "center": [8, 6, 5], "normal": [0, 0, -1], "up": [0, 1, 0]}]})");
    const auto opposite = volume::readPlaneKeys(d / "k.json", frames);
    try {
        volume::interpolatePlane(opposite, 5, dims, 0, 0);
        ADD_FAILURE() << "a plane with a zero normal was accepted";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("k.json: key 0 and key 1"), std::string::npos) << e.what();
    }
    // the output size given, an extent that is tiny on one side gives no runaway either
    EXPECT_THROW(volume::resolvePlane(volume::PlaneSpec::threePoints({0, 0, 0}, {60000, 0, 0}, {0, 0.001, 0}), dims, 0, 100),
                 ValueError);
    spit(d / "big.json", R"({"keys": [{"frame": 0, "time": 1}]})" + std::string((std::size_t(16) << 20) + 1, ' '));
    try {
        volume::readPlaneKeys(d / "big.json", frames);
        ADD_FAILURE() << "a 16 MiB keys file was read";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("16777216"), std::string::npos) << e.what();
    }
}
