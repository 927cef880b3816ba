// No input is ever overwritten: every output path is checked against every file a command
// reads (each frame of an input sequence, style, lines, atlas, solids, cache), and the style
// file of --save-params is written only after the render it describes has succeeded.
#include "test_support.h"

#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <sstream>

using namespace cubist;
using cubist::test::slurp;
using test::runCubist;
namespace fs = std::filesystem;

namespace {
const std::string kSquare = test::sourcePath("data-samples/moving_square");

/// A copy of the moving-square sequence, and a snapshot of every file in it.
struct Seq {
    test::TempDir dir;
    std::map<std::string, std::string> before;
    Seq()
    {
        fs::copy(kSquare, dir / "seq");
        for (const auto& f : test::listFiles(dir / "seq")) before[f] = slurp(f);
    }
    void expectUntouched() const
    {
        const auto now = test::listFiles(dir / "seq");
        EXPECT_EQ(now.size(), before.size());
        for (const auto& [f, bytes] : before) EXPECT_EQ(slurp(f), bytes) << f << " was changed";
    }
};
} // namespace

TEST(OutputSafety, SliceIntoItsOwnSequencePatternIsRefused)
{
    Seq s;
    const auto r = runCubist({"slice", s.dir / "seq/frame_%04d.png", "--time", "0:1", "-o", s.dir / "seq/frame_%04d.png"});
    test::expectErrorLine(r, {"frame_0001.png", "would overwrite the input"});
    s.expectUntouched();
}

TEST(OutputSafety, SliceOfAFolderIntoThatFolderIsRefused)
{
    Seq s;
    const auto r = runCubist({"slice", s.dir / "seq", "--time", "0:1", "-o", s.dir / "seq/frame_####.png"});
    test::expectErrorLine(r, {"would overwrite the input"});
    s.expectUntouched();
    // Writing new names beside the inputs is fine.
    const auto ok = runCubist({"slice", s.dir / "seq", "--time", "0:1", "-o", s.dir / "seq/out_####.png"});
    EXPECT_EQ(ok.status, 0) << ok.err;
}

TEST(OutputSafety, ExrSequenceOntoItselfIsRefused)
{
    test::TempDir d;
    ASSERT_EQ(runCubist({"slice", kSquare, "--time", "0:2", "-o", d / "f.####.exr"}).status, 0);
    const std::string before = slurp(d / "f.0002.exr");
    const auto r = runCubist({"slice", d / "f.####.exr", "--time", "0:2", "-o", d / "f.####.exr"});
    test::expectErrorLine(r, {"f.0001.exr", "would overwrite the input"});
    EXPECT_EQ(slurp(d / "f.0002.exr"), before);
}

TEST(OutputSafety, RenderPngFramesOntoTheInputSequenceAreRefused)
{
    test::TempDir d;
    // An input sequence named like render's own PNG frames: slice.0001.png ..
    ASSERT_EQ(runCubist({"slice", kSquare, "--time", "0:3", "-o", d / "seq/slice.%04d.png"}).status, 0);
    const std::string before = slurp(d / "seq/slice.0001.png");
    const auto r = runCubist({"render", "--style", "slice", d / "seq/slice.%04d.png", "-o", d / "seq", "--png"});
    test::expectErrorLine(r, {"slice.0001.png", "would overwrite the input"});
    EXPECT_EQ(slurp(d / "seq/slice.0001.png"), before);
    EXPECT_EQ(test::listFiles(d / "seq").size(), 4u); // no EXR frames either
}

TEST(OutputSafety, SaveParamsOntoTheLinesFileIsRefused)
{
    test::TempDir d;
    fs::copy(test::sourcePath("data-samples/box_lines.json"), d / "L.json");
    const std::string before = slurp(d / "L.json");
    const auto r = runCubist({"render", kSquare, "--style", "shards", "--lines", d / "L.json", "--save-params",
                              d / "L.json", "-o", d / "out"});
    test::expectErrorLine(r, {"L.json", "would overwrite the input"});
    EXPECT_EQ(slurp(d / "L.json"), before);
    EXPECT_FALSE(fs::exists(d / "out"));
}

TEST(OutputSafety, SaveParamsOntoTheAtlasImageIsRefused)
{
    test::TempDir d;
    fs::copy(test::sourcePath("data-samples/brushes/dry.png"), d / "dry.png");
    { std::ofstream(d / "s.json") << "{\"paint\": {\"atlas\": [\"" + (d / "dry.png") + "\"]}}"; }
    const std::string before = slurp(d / "dry.png");
    const auto r = runCubist({"render", kSquare, "--params", d / "s.json", "--save-params", d / "dry.png", "-o", d / "out"});
    test::expectErrorLine(r, {"dry.png", "would overwrite the input"});
    EXPECT_EQ(slurp(d / "dry.png"), before);
}

TEST(OutputSafety, GrowVtpOntoTheLinesFileIsRefused)
{
    test::TempDir d;
    fs::copy(test::sourcePath("data-samples/box_lines.json"), d / "L2.json");
    const std::string before = slurp(d / "L2.json");
    for (const std::string vtp : {"L2.json", "L2.vtp"}) {
        if (vtp == "L2.vtp") fs::create_symlink(d / "L2.json", d / "L2.vtp"); // another spelling
        const auto r = runCubist({"grow", kSquare, "--kind", "shards", "--lines", d / "L2.json", "-o", d / "s.cbs",
                                  "--vtp", d / vtp});
        test::expectErrorLine(r, {"L2"});
        EXPECT_EQ(slurp(d / "L2.json"), before);
        EXPECT_FALSE(fs::exists(d / "s.cbs"));
    }
}

TEST(OutputSafety, SaveParamsIsWrittenOnlyWhenTheRenderSucceeds)
{
    test::TempDir d;
    // With an input but no output folder: refused before anything is written.
    auto r = runCubist({"render", kSquare, "--save-params", d / "s.json"});
    test::expectErrorLine(r, {"no output folder"});
    EXPECT_FALSE(fs::exists(d / "s.json"));
    // A render that fails after the scene is built (frames past the end) leaves no style file.
    r = runCubist({"render", kSquare, "--style", "tiles", "--save-params", d / "s.json", "-o", d / "out", "--frames", "0:999999"});
    test::expectErrorLine(r, {"--frames 0:999999", "outside the frames 0..15"});
    EXPECT_FALSE(fs::exists(d / "s.json"));
    EXPECT_FALSE(fs::exists(d / "out"));
    // Only a style file (no input, no output): still allowed.
    r = runCubist({"render", "--style", "tiles", "--save-params", d / "s.json"});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(d / "s.json"));
    // A successful render writes it after its frames.
    r = runCubist({"render", kSquare, "--style", "tiles", "--save-params", d / "t.json", "-o", d / "ok", "--frames", "0:1"});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(d / "t.json"));
    EXPECT_EQ(test::listFiles(d / "ok").size(), 2u);
}

TEST(OutputSafety, FrameCountersWiderThanTwelveDigitsAreRefused)
{
    test::TempDir d;
    auto r = runCubist({"slice", kSquare, "--time", "0:3", "-o", d / "f.%040d.png"});
    test::expectErrorLine(r, {"wider than 12 digits"});
    r = runCubist({"slice", kSquare, "--time", "0:3", "-o", d / "f.%099999999999d.png"});
    test::expectErrorLine(r, {"wider than 12 digits"});
    EXPECT_TRUE(test::listFiles(d.path()).empty());
    r = runCubist({"slice", kSquare, "--time", "0:3", "-o", d / "f.%012d.png"});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(test::listFiles(d.path()).size(), 4u);
}

TEST(OutputSafety, FramesBeyondTheCapNameIt)
{
    test::TempDir d;
    const auto r = runCubist({"render", kSquare, "--style", "tiles", "-o", d / "out", "--frames", "0:1000001"});
    test::expectErrorLine(r, {"at most 1000000"});
}
