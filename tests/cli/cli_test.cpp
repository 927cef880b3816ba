// Smoke tests of every subcommand on data-samples/, and the CLI's bad-input contract: one
// line on stderr naming the file and the problem, a non-zero exit, no output left behind.
#include "test_support.h"

#include <cubist/core/hash.h>

#include <ImfChannelList.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <unistd.h>
#include <sys/wait.h>
#include <sys/resource.h>

using namespace cubist;
using test::runCubist;
namespace fs = std::filesystem;

namespace {
const std::string kClip = test::sourcePath("data-samples/box_320x240_150f.mp4");
const std::string kSquare = test::sourcePath("data-samples/moving_square");

int lines(const std::string& s)
{
    int n = 0;
    for (char c : s) n += c == '\n';
    return n;
}

/// The failure contract; `mention` must appear in the message.
void expectCleanFailure(const test::RunResult& r, const std::string& mention, const std::string& outDir)
{
    EXPECT_NE(r.status, 0);
    std::string err = r.err;
    while (!err.empty() && (err.front() == '\n')) err.erase(err.begin());
    EXPECT_EQ(lines(err), 1) << r.err;
    EXPECT_NE(err.find("cubist: error: "), std::string::npos) << r.err;
    EXPECT_NE(err.find(mention), std::string::npos) << r.err;
    EXPECT_TRUE(test::listFiles(outDir).empty()) << "partial output left in " << outDir;
}
} // namespace

TEST(Cli, HelpForEverySubcommand)
{
    for (const char* sub : {"ingest", "info", "slice", "analyze", "grow", "render"}) {
        const auto r = runCubist({sub, "--help"});
        EXPECT_EQ(r.status, 0) << sub;
        EXPECT_NE(r.out.find("Usage:"), std::string::npos) << sub << r.out;
        EXPECT_NE(r.out.find("input"), std::string::npos) << sub << r.out;
    }
    EXPECT_NE(runCubist({}).status, 0);
    EXPECT_NE(runCubist({"nonsense"}).status, 0);
}

TEST(Cli, InfoOnAVideoReadsItsHeaderOnly)
{
    // issue 15: info reads the container's header (and the first and last claimed frames),
    // not the stream; the cube it describes is the one a decode gives, down to the cache key
    test::TempDir d;
    auto r = runCubist({"--cache-dir", d / "cache", "info", kClip});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("size        320 x 240 x 150 voxels (x, y, t)"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("frames      150 (as the container's header says; not decoded"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("fps         29.97"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("color        vec3   not decoded"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("range"), std::string::npos) << "no field was read: " << r.out;
    // a field computed from the decoded cube is current for the header's cube too
    r = runCubist({"--cache-dir", d / "cache", "analyze", kClip, "--fields", "importance"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"--cache-dir", d / "cache", "info", kClip});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("[current]"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("stale"), std::string::npos) << r.out;
}

TEST(Cli, IngestInfoSliceOnTheRealSample)
{
    test::TempDir d;
    auto r = runCubist({"ingest", kClip, "-o", d / "box.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("320x240x150"), std::string::npos) << r.out;
    r = runCubist({"info", d / "box.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("320 x 240 x 150"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("29.97"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("color"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("range [0, 1]"), std::string::npos) << r.out;

    r = runCubist({"slice", d / "box.vdb", "--time", "10:14", "--start-frame", "1001", "--alpha", "-o", d / "t/f.####.exr"});
    ASSERT_EQ(r.status, 0) << r.err;
    const auto files = test::listFiles(d / "t");
    ASSERT_EQ(files.size(), 5u);
    EXPECT_EQ(fs::path(files[0]).filename(), "f.1001.exr");
    Imf::InputFile in(files[0].c_str());
    EXPECT_EQ(in.header().dataWindow().max.x, 319);
    EXPECT_NE(in.header().channels().findChannel("A"), nullptr);

    r = runCubist({"slice", d / "box.vdb", "--center", "160,120,75", "--normal", "1,0,1", "--sample", "cubic", "--size", "200x0", "-o", d / "obl.png"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(d / "obl.png"));
    r = runCubist({"slice", d / "box.vdb", "--xt", "120", "-o", d / "xt.mp4"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_GT(fs::file_size(d / "xt.mp4"), 1000u);
}

TEST(Cli, SliceAVideoDirectlyAndAKeyedPlane)
{
    test::TempDir d;
    { std::ofstream(d / "keys.json") << R"({"frames": 6, "keys": [{"frame": 0, "time": 0},
        {"frame": 5, "center": [32, 24, 10], "normal": [1, 0, 1]}]})"; }
    const auto r = runCubist({"slice", kSquare, "--keys", d / "keys.json", "-o", d / "k/s.%04d.png", "--start-frame", "0"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(test::listFiles(d / "k").size(), 6u);
    EXPECT_TRUE(fs::exists(d / "k/s.0005.png"));
}

namespace {

/// Runs the built cubist with `args` (no shell) and returns its exit status and its own peak
/// resident set (wait4's rusage of that child alone), in KB.
std::pair<int, long> runMeasured(const std::vector<std::string>& args)
{
    std::vector<char*> argv{const_cast<char*>(CUBIST_EXE)};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const pid_t pid = fork();
    if (pid == 0) {
        std::freopen("/dev/null", "w", stdout);
        execv(CUBIST_EXE, argv.data());
        _exit(127);
    }
    int status = 0;
    struct rusage ru {};
    if (pid < 0 || wait4(pid, &status, 0, &ru) != pid) return {-1, 0};
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ru.ru_maxrss};
}

} // namespace

TEST(Cli, SliceOfAVideoHoldsOnlyTheFramesItsPlanesSpan)
{
    // Without --frames, a video's slice reads the container's header, then decodes only up
    // to the planes' last frame and holds from their first: the same pixels as the whole
    // video loaded (--frames over all of it), held in a fraction of the memory.
    test::TempDir d;
    const std::vector<std::vector<std::string>> planes = {
        {"--time", "100"}, {"--center", "160,120,147.6", "--normal", "0,0,1", "--sample", "cubic"}, {"--center", "160,120,75", "--normal", "1,0,3"},
        {"--center", "100,90,20.25", "--normal", "0,1,4", "--sample", "nearest"}};
    for (std::size_t k = 0; k < planes.size(); ++k) {
        const std::string a = d / ("a" + std::to_string(k) + ".exr"), b = d / ("b" + std::to_string(k) + ".exr");
        std::vector<std::string> win = {"slice", kClip, "-o", a, "--float"}, whole = {"slice", kClip, "--frames", "0:149", "-o", b, "--float"};
        win.insert(win.end(), planes[k].begin(), planes[k].end());
        whole.insert(whole.end(), planes[k].begin(), planes[k].end());
        const auto [sw, rssWin] = runMeasured(win);
        const auto [sh, rssWhole] = runMeasured(whole);
        ASSERT_EQ(sw, 0) << k;
        ASSERT_EQ(sh, 0) << k;
        EXPECT_EQ(test::slurp(a), test::slurp(b)) << "plane " << k;
        // 150 frames of 320x240 colour are 138 MB as floats; a time plane spans 2 to 4 frames
        if (k < 2) {
            EXPECT_LT(rssWin, rssWhole - 80 * 1024) << "plane " << k << ": " << rssWin << " KB against " << rssWhole << " KB";
        }
    }
}

TEST(Cli, IngestVolumeToVdbAndVti)
{
    test::TempDir d;
    const std::string mri = test::sourcePath("data-samples/mri_head/HeadMRVolume.mhd");
    auto r = runCubist({"ingest", mri, "-o", d / "mri.vti"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"ingest", d / "mri.vti", "-o", d / "mri.vdb", "--frames", "10:19"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"info", d / "mri.vdb"});
    EXPECT_NE(r.out.find("48 x 62 x 10"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("spacing     4 4 4"), std::string::npos) << r.out;
    r = runCubist({"slice", d / "mri.vdb", "--time", "5", "-o", d / "m.png"});
    ASSERT_EQ(r.status, 0) << r.err;
}

TEST(Cli, AnalyzeComputesCachesAndReuses)
{
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    auto r = runCubist({"analyze", d / "sq.vdb", "--fields", "importance,flow", "-o", d / "derived.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("importance: computed"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("flow: computed"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("orientation"), std::string::npos) << r.out; // not asked, not computed
    std::string importance; // importance-<16 hex>.vdb: the file of this field and its parameters
    for (const auto& f : test::listFiles(d / "sq.vdb.cubist-cache"))
        if (fs::path(f).filename().string().rfind("importance-", 0) == 0) importance = f;
    EXPECT_TRUE(fs::exists(importance));
    r = runCubist({"info", d / "derived.vdb"});
    EXPECT_NE(r.out.find("importance"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("flow"), std::string::npos) << r.out;
    r = runCubist({"analyze", d / "sq.vdb", "--fields", "importance"});
    EXPECT_NE(r.out.find("importance: reused"), std::string::npos) << r.out;
    r = runCubist({"info", d / "sq.vdb"});
    EXPECT_NE(r.out.find("derived (cached in"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("[current]"), std::string::npos) << r.out;
    // The importance of the moving square slices like any field.
    r = runCubist({"slice", importance, "--time", "5", "-o", d / "imp.exr"});
    EXPECT_EQ(r.status, 0) << r.err;
}

TEST(Cli, GrowWormsToSolidsAndVtp)
{
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    auto r = runCubist({"grow", d / "sq.vdb", "-o", d / "w.cbs", "--separation", "6", "--vtp", d / "w.vtp"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("worms"), std::string::npos) << r.out;
    r = runCubist({"info", d / "w.cbs"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("kind        worm"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("x, y, r, g, b"), std::string::npos) << r.out;
    EXPECT_GT(fs::file_size(d / "w.vtp"), 1000u);
    // A constant field needs no flow; bad options fail cleanly.
    EXPECT_EQ(runCubist({"grow", d / "sq.vdb", "-o", d / "c.cbs", "--field", "constant:1,0"}).status, 0);
    expectCleanFailure(runCubist({"grow", d / "sq.vdb", "-o", d / "bad/x.cbs", "--separation", "0"}), "separation", d / "bad");
    expectCleanFailure(runCubist({"grow", d / "sq.vdb", "-o", d / "bad/x.cbs", "--field", "nope"}), "no field 'nope'", d / "bad");
    r = runCubist({"grow", d / "sq.vdb", "--kind", "kdtree", "--depth", "4", "-o", d / "k.cbs"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("30 kd-tree cells"), std::string::npos) << r.out;
    EXPECT_NE(runCubist({"info", d / "k.cbs"}).out.find("kd-cell"), std::string::npos);
    { std::ofstream(d / "lines.json") << R"({"lines": [{"keys": [{"frame": 0, "center": [10, 24], "direction": [0, 1]},
        {"frame": 15, "center": [54, 24], "direction": [1, 1]}]}, {"keys": [{"frame": 0, "center": [32, 20], "direction": [1, 0]}]}]})"; }
    r = runCubist({"grow", d / "sq.vdb", "--kind", "shards", "--lines", d / "lines.json", "-o", d / "s.cbs"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("shards from 2 cutting lines"), std::string::npos) << r.out;
    EXPECT_NE(runCubist({"info", d / "s.cbs"}).out.find("kind        shard"), std::string::npos);
    r = runCubist({"grow", d / "sq.vdb", "--field", "shards:" + d / "lines.json", "-o", d / "ws.cbs", "--separation", "6"});
    ASSERT_EQ(r.status, 0) << r.err;
    { std::ofstream(d / "nolines.json") << R"({"lines": []})"; }
    expectCleanFailure(runCubist({"grow", d / "sq.vdb", "--kind", "shards", "--lines", d / "nolines.json", "-o", d / "bad/s.cbs"}),
                       "at least one line", d / "bad");
    { std::ofstream(d / "bad.cbs") << "nonsense"; }
    expectCleanFailure(runCubist({"info", d / "bad.cbs"}), "not a cubist solids file", d / "bad");
}

TEST(Cli, InfoOfASolidsFileNamesTheFormatVersionItIsIn)
{
    // A version 1 .cbs (tracks without their lo/hi range, as cubist wrote before issue 10) is
    // read, and info says version 1, not this build's 2. The bytes are built here: one worm,
    // tracks x and y of 4 control points each.
    using test::put;
    const auto file = [](std::uint32_t version) {
        std::string p;
        put<std::uint32_t>(p, 2);
        p += "{}";
        put<std::uint64_t>(p, 1); // solids
        put<std::uint8_t>(p, 0);  // worm
        put<std::uint64_t>(p, 7);
        put<double>(p, 0);
        put<double>(p, 10);
        put<std::uint32_t>(p, 2); // tracks
        for (const char* name : {"x", "y"}) {
            put<std::uint16_t>(p, 1);
            p += name;
            put<double>(p, 0);
            put<double>(p, 10);
            put<std::uint32_t>(p, 4);
            for (int i = 0; i < 4; ++i) put<double>(p, i);
            if (version >= 2) {
                put<double>(p, -1e300);
                put<double>(p, 1e300);
            }
        }
        std::string f = "CBSOLIDS";
        put<std::uint32_t>(f, version);
        put<std::uint32_t>(f, 0);
        put<std::uint64_t>(f, p.size());
        put<std::uint64_t>(f, fnv1a64(p));
        return f + p;
    };
    test::TempDir d;
    test::spit(d / "v1.cbs", file(1));
    test::spit(d / "v2.cbs", file(2));
    for (const auto& [name, line] : std::vector<std::pair<std::string, std::string>>{
             {"v1.cbs", "solids      1 (format version 1)\n"}, {"v2.cbs", "solids      1 (format version 2)\n"}}) {
        const auto r = runCubist({"info", d / name});
        ASSERT_EQ(r.status, 0) << name << ": " << r.err;
        EXPECT_NE(r.out.find(line), std::string::npos) << name << ":\n" << r.out;
        EXPECT_NE(r.out.find("tracks      2 (x, y per solid)"), std::string::npos) << name << ":\n" << r.out;
    }
}

TEST(Cli, BadInputsFailCleanly)
{
    test::TempDir d;
    const std::string out = d / "out";
    expectCleanFailure(runCubist({"ingest", "/no/such/clip.mp4", "-o", out + "/c.vdb"}), "/no/such/clip.mp4", out);
    { std::ofstream(d / "junk.mp4") << std::string(4000, 'j'); }
    expectCleanFailure(runCubist({"ingest", d / "junk.mp4", "-o", out + "/c.vdb"}), "junk.mp4", out);
    { std::ofstream(d / "junk.vdb") << std::string(4000, 'j'); }
    expectCleanFailure(runCubist({"slice", d / "junk.vdb", "--time", "0", "-o", out + "/s.exr"}), "junk.vdb", out);
    expectCleanFailure(runCubist({"ingest", kSquare, "--frames", "3:99", "-o", out + "/c.vdb"}), "out of range", out);
    expectCleanFailure(runCubist({"slice", kSquare, "--time", "40", "-o", out + "/s.exr"}), "--time 40", out);
    expectCleanFailure(runCubist({"slice", kSquare, "--center", "500,500,500", "--normal", "0,0,1", "-o", out + "/s.exr"}),
                       "misses the volume", out);
    expectCleanFailure(runCubist({"slice", kSquare, "--time", "0:3", "-o", out + "/single.exr"}), "counter", out);
    expectCleanFailure(runCubist({"ingest", kSquare, "-o", out + "/c.txt"}), ".vdb or .vti", out);
    expectCleanFailure(runCubist({"slice", kSquare, "--xt", "-3", "-o", out + "/s.png"}), "--xt/--yt", out);
    expectCleanFailure(runCubist({"slice", kSquare, "--yt", "64", "-o", out + "/s.png"}), "--xt/--yt", out);
    expectCleanFailure(runCubist({"slice", kSquare, "--time", "0", "--range", "a:b", "-o", out + "/s.png"}), "--range a:b", out);
    expectCleanFailure(runCubist({"analyze", kSquare, "--fields", "colour", "-o", out + "/d.vdb"}), "colour", out);
    { std::ofstream(d / "file") << "x"; }
    expectCleanFailure(runCubist({"ingest", kSquare, "-o", d / "file/c.vdb"}), "file/c.vdb", out);
    // An input is never overwritten.
    fs::create_directories(d / "seq");
    fs::copy_file(kSquare + "/frame_0001.png", d / "seq/a.png");
    const auto before = fs::file_size(d / "seq/a.png");
    const auto r = runCubist({"slice", d / "seq/a.png", "--time", "0", "-o", d / "seq/a.png"});
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.err.find("overwrite the input"), std::string::npos) << r.err;
    EXPECT_EQ(fs::file_size(d / "seq/a.png"), before);
}

namespace {

std::vector<std::string> exrChannels(const std::string& file)
{
    Imf::InputFile in(file.c_str());
    std::vector<std::string> names;
    for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it) names.push_back(it.name());
    return names;
}

} // namespace

TEST(Cli, RenderEveryStyle)
{
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    { std::ofstream(d / "lines.json") << R"({"lines": [{"keys": [{"frame": 0, "center": [10, 24], "direction": [0, 1]},
        {"frame": 15, "center": [54, 24], "direction": [1, 1]}]}, {"keys": [{"frame": 0, "center": [32, 20], "direction": [1, 0]}]}]})"; }
    for (const std::string style : {"paint", "voronoi", "shards", "mosaic", "tiles", "slice"}) {
        std::vector<std::string> args = {"render", "--style", style, d / "sq.vdb", "-o", d / style, "--frames", "2:5", "--png"};
        if (style == "shards") args.insert(args.end(), {"--lines", d / "lines.json", "--params", d / "ring.json"});
        if (style == "mosaic") args.insert(args.end(), {"--params", d / "ring.json"});
        if (style == "tiles") args.insert(args.end(), {"--params", d / "tiles.json"});
        { std::ofstream(d / "ring.json") << R"({"shards": {"ring": 3}, "mosaic": {"ring": 3, "cols": 4, "rows": 3}})"; }
        { std::ofstream(d / "tiles.json") << R"({"tiles": {"depth": 4.5}})"; }
        const auto r = runCubist(args);
        ASSERT_EQ(r.status, 0) << style << ": " << r.err;
        const auto files = test::listFiles(d / style);
        ASSERT_EQ(files.size(), 8u) << style; // 4 EXR + 4 PNG, numbered from the output frame
        EXPECT_TRUE(fs::exists(d / style + "/" + style + ".0003.exr")) << style;
        EXPECT_TRUE(fs::exists(d / style + "/" + style + ".0006.png")) << style;
        EXPECT_EQ(exrChannels(d / style + "/" + style + ".0003.exr"), (std::vector<std::string>{"A", "B", "G", "R"}));
    }
    // extra layers for compositing, and an MP4 preview
    auto r = runCubist({"render", "--style", "tiles", d / "sq.vdb", "-o", d / "layers", "--layers", "id,importance",
                        "--params", d / "tiles.json", "--mp4", "--frames", "0:3", "--start", "1001"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(exrChannels(d / "layers/tiles.1001.exr"), (std::vector<std::string>{"A", "B", "G", "R", "id", "importance"}));
    EXPECT_GT(fs::file_size(d / "layers/tiles.mp4"), 1000u);
    // the style file in effect, written back, reads again and renders the same frames
    r = runCubist({"render", "--style", "voronoi", "--params", d / "ring.json", "--save-params", d / "saved.json"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"render", d / "sq.vdb", "--params", d / "saved.json", "-o", d / "again", "--frames", "2:5", "--png"});
    ASSERT_EQ(r.status, 0) << r.err;
    std::ifstream a(d / "voronoi/voronoi.0004.exr", std::ios::binary), b(d / "again/voronoi.0004.exr", std::ios::binary);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}), std::string(std::istreambuf_iterator<char>(b), {}));
    // precomputed solids
    ASSERT_EQ(runCubist({"grow", d / "sq.vdb", "-o", d / "w.cbs", "--separation", "5", "--orientation", "--density", "importance"}).status, 0);
    r = runCubist({"render", "--style", "paint", d / "sq.vdb", "--solids", d / "w.cbs", "-o", d / "pre", "--frames", "0:1"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(test::listFiles(d / "pre").size(), 2u);
}

TEST(Cli, RenderBadInputsFailCleanly)
{
    test::TempDir d;
    const std::string out = d / "out";
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    auto style = [&](const std::string& json) {
        std::ofstream(d / "s.json") << json;
        return d / "s.json";
    };
    expectCleanFailure(runCubist({"render", "--style", "oil", d / "sq.vdb", "-o", out}), "--style oil", out);
    expectCleanFailure(runCubist({"render", d / "sq.vdb", "--params", style(R"({"paint": {"lenght": 3}})"), "-o", out}),
                       "paint.lenght", out);
    expectCleanFailure(runCubist({"render", d / "sq.vdb", "--params", style(R"({"voronoi": {"radius": -1}})"), "-o", out}),
                       "voronoi.radius = -1: expected a number in [0, 1e+06]", out);
    expectCleanFailure(runCubist({"render", d / "sq.vdb", "--params", "/no/style.json", "-o", out}), "/no/style.json", out);
    expectCleanFailure(runCubist({"render", d / "sq.vdb", "--params", style(R"({"paint": {"atlas": ["/no/brush.png"]}})"), "-o", out}),
                       "/no/brush.png", out);
    expectCleanFailure(runCubist({"render", "--style", "shards", d / "sq.vdb", "-o", out}), "no cutting lines", out);
    // a ring longer than the clip (17 frames > 16) shrinks to fit, saying so (issue 12; it was
    // refused before); a ring out of range is still refused
    {
        const auto r = runCubist({"render", "--style", "mosaic", d / "sq.vdb", "--params", style(R"({"mosaic": {"ring": 8}})"),
                                  "--frames", "0:0", "-o", d / "ring"});
        EXPECT_EQ(r.status, 0) << r.err;
        EXPECT_NE(r.err.find("mosaic.ring 8 shrank to 7: the clip has 16 frames"), std::string::npos) << r.err;
    }
    expectCleanFailure(runCubist({"render", "--style", "mosaic", d / "sq.vdb", "--params", style(R"({"mosaic": {"ring": -1}})"), "-o", out}),
                       "mosaic.ring = -1", out);
    ASSERT_EQ(runCubist({"grow", d / "sq.vdb", "--kind", "kdtree", "--depth", "3", "-o", d / "k.cbs"}).status, 0);
    expectCleanFailure(runCubist({"render", "--style", "paint", d / "sq.vdb", "--solids", d / "k.cbs", "-o", out}),
                       "k.cbs: paint style needs worm solids", out);
    expectCleanFailure(runCubist({"render", "--style", "tiles", d / "sq.vdb", "--solids", d / "k.cbs", "-o", out}),
                       "k.cbs: tiles.depth = 6", out);
    expectCleanFailure(runCubist({"render", "--style", "tiles", d / "sq.vdb", "-o", out, "--layers", "normals"}), "normals", out);
    expectCleanFailure(runCubist({"render", "--style", "tiles", d / "sq.vdb", "-o", out, "--frames", "5:2"}), "--frames", out);
    expectCleanFailure(runCubist({"render", "--style", "tiles", d / "sq.vdb", "-o", d / "sq.vdb"}), "sq.vdb", out);
    // a scientific volume has no colour to grow worms or a kd-tree from (slices work)
    const std::string mri = test::sourcePath("data-samples/mri_head/HeadMRVolume.mhd");
    expectCleanFailure(runCubist({"render", "--style", "voronoi", mri, "-o", out}), "grows its solids from colour video", out);
    const auto ok = runCubist({"render", "--style", "slice", mri, "-o", d / "mri", "--frames", "0:1"});
    EXPECT_EQ(ok.status, 0) << ok.err;
}

TEST(Cli, RenderCachesTheSolidsItMakes)
{
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    auto cached = [&](const std::string& prefix) {
        std::vector<std::string> out;
        for (const auto& f : test::listFiles(d / "sq.vdb.cubist-cache"))
            if (fs::path(f).filename().string().rfind(prefix, 0) == 0) out.push_back(f);
        return out;
    };
    auto r = runCubist({"render", "--style", "voronoi", d / "sq.vdb", "-o", d / "a", "--frames", "3:3"});
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_EQ(cached("worms-").size(), 1u);
    const auto file = cached("worms-")[0];
    const auto stamp = fs::last_write_time(file);
    r = runCubist({"render", "--style", "voronoi", d / "sq.vdb", "-o", d / "b", "--frames", "3:3"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(fs::last_write_time(file), stamp); // read, not remade
    std::ifstream fa(d / "a/voronoi.0004.exr", std::ios::binary), fb(d / "b/voronoi.0004.exr", std::ios::binary);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(fa), {}), std::string(std::istreambuf_iterator<char>(fb), {}));
    // other parameters: another file; a corrupt cache file is remade with a note, never used
    ASSERT_EQ(runCubist({"render", "--style", "voronoi", d / "sq.vdb", "-o", d / "c", "--frames", "3:3", "--separation", "9"}).status, 0);
    EXPECT_EQ(cached("worms-").size(), 2u);
    { std::ofstream(file, std::ios::trunc) << "garbage"; }
    r = runCubist({"render", "--style", "voronoi", d / "sq.vdb", "-o", d / "e", "--frames", "3:3"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("remade"), std::string::npos) << r.err;
    std::ifstream fe(d / "e/voronoi.0004.exr", std::ios::binary), fa2(d / "a/voronoi.0004.exr", std::ios::binary);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(fe), {}), std::string(std::istreambuf_iterator<char>(fa2), {}));
    // tiles cache their kd-tree the same way
    { std::ofstream(d / "t.json") << R"({"tiles": {"depth": 3}})"; }
    ASSERT_EQ(runCubist({"render", "--style", "tiles", d / "sq.vdb", "-o", d / "t", "--frames", "0:0", "--params", d / "t.json"}).status, 0);
    EXPECT_EQ(cached("kdtree-").size(), 1u);
    const auto info = runCubist({"info", d / "sq.vdb"});
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_NE(info.out.find("solids (cached in"), std::string::npos) << info.out;
    EXPECT_NE(info.out.find(fs::path(cached("kdtree-")[0]).filename().string()), std::string::npos) << info.out;
}
