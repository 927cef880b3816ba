// Extreme values through the CLI (the home of the CLI's extremes tests): an HDR cube whose
// values half float cannot hold is refused when written as half, and written with --float.
#include <cubist/output/writers.h>

#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <filesystem>
#include <gtest/gtest.h>

using namespace cubist;
using test::runCubist;
namespace fs = std::filesystem;

TEST(ExtremesCli, HalfOutputBeyondItsRangeIsRefusedAndFloatWritesIt)
{
    test::TempDir d;
    fs::create_directories(d / "hdr");
    for (int f = 0; f < 3; ++f) { // a 32x24 gradient from 5e28 to 9.5e29, as float EXR
        Image img(32, 24, {"R", "G", "B"});
        for (int y = 0; y < 24; ++y)
            for (int x = 0; x < 32; ++x)
                for (int c = 0; c < 3; ++c) img.at(x, y, c) = float(5e28 + 9e29 * x / 31.0);
        output::writeExr(img, d / ("hdr/f." + std::to_string(1000 + f) + ".exr"), false);
    }
    auto r = runCubist({"slice", d / "hdr", "--time", "1", "-o", d / "out/half.exr"});
    test::expectErrorLine(r, {"half.exr", "beyond half float's range", "--float"});
    EXPECT_FALSE(fs::exists(d / "out"));
    r = runCubist({"slice", d / "hdr", "--time", "1", "--float", "-o", d / "out/float.exr"});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(d / "out/float.exr"));
}

TEST(ExtremesCli, FrameRatesMustBeFrameRates)
{
    // NaN and 0 once became 24 without a word.
    test::TempDir d;
    const std::string sq = test::sourcePath("data-samples/moving_square");
    for (const std::string v : {"nan", "0", "-3", "inf", "1e9"}) {
        test::expectErrorLine(runCubist({"slice", sq, "--time", "0:1", "--fps", v, "-o", d / "v.mp4"}),
                              {"--fps " + v, "expected a frame rate in (0, 1000000]"});
        test::expectErrorLine(runCubist({"ingest", sq, "--fps", v, "-o", d / "c.vdb"}), {"--fps " + v});
    }
    EXPECT_TRUE(test::listFiles(d.path()).empty());
    const auto r = runCubist({"ingest", sq, "--fps", "12.5", "-o", d / "c.vdb"});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_NE(runCubist({"info", d / "c.vdb"}).out.find("12.5"), std::string::npos);
}

namespace {
/// Three 32x24 float EXR frames: black on the left half, `value` on the right.
fs::path exrFrames(const test::TempDir& d, const std::string& name, float value)
{
    fs::create_directories(d / name);
    for (int f = 0; f < 3; ++f) {
        Image img(32, 24, {"R", "G", "B"});
        for (int y = 0; y < 24; ++y)
            for (int x = 0; x < 32; ++x)
                for (int c = 0; c < 3; ++c) img.at(x, y, c) = x < 16 ? 0.0f : value;
        output::writeExr(img, d / (name + "/f." + std::to_string(1000 + f) + ".exr"), false);
    }
    return d / name;
}
} // namespace

TEST(ExtremesCli, IngestHalfRefusesWhatHalfCannotHoldAndRecordsWhatItStored)
{
    // Before issue 10, 1e30 became Inf in storage (every later command then failed on the
    // cube) and 1e-30 became 0 while `info` reported the float range.
    test::TempDir d;
    for (const auto& [value, becomes] : std::vector<std::pair<float, std::string>>{
             {65600.0f, "Inf"}, {1e30f, "Inf"}, {-1e30f, "Inf"}, {1e-30f, "0"}}) {
        const auto src = exrFrames(d, "v", value);
        const auto r = runCubist({"ingest", src, "--half", "-o", d / "out/c.vdb"});
        test::expectErrorLine(r, {"c.vdb", "--half cannot store field 'color'", "would become " + becomes,
                                  "no --half"});
        EXPECT_FALSE(fs::exists(d / "out")) << value;
        // Without --half the same frames are stored as float.
        const auto ok = runCubist({"ingest", src, "-o", d / "float.vdb"});
        EXPECT_EQ(ok.status, 0) << ok.err;
        fs::remove_all(d / "v");
        fs::remove(d / "float.vdb");
    }
    // Just under the limit: stored, and the range `info` reports is the half value stored
    // (65000 rounds to 64992 in half), which slice then reproduces.
    const auto src = exrFrames(d, "under", 65000.0f);
    auto r = runCubist({"ingest", src, "--half", "-o", d / "h.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"info", d / "h.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("range [0, 64992]"), std::string::npos) << r.out;
    r = runCubist({"slice", d / "h.vdb", "--time", "1", "--float", "-o", d / "s.exr"});
    ASSERT_EQ(r.status, 0) << r.err;
    int w = 0, h = 0;
    const auto red = test::readExrChannel(d / "s.exr", "R", w, h);
    ASSERT_EQ(w * h, 32 * 24);
    EXPECT_FLOAT_EQ(red[31], 64992.0f);
    EXPECT_FLOAT_EQ(red[0], 0.0f);
}

namespace {
/// 40x30 float EXR frames 0..29 of `value(x, y, t)`; returns the folder.
fs::path exrClip(const test::TempDir& d, const std::string& name, const std::function<float(int, int, int)>& value)
{
    fs::create_directories(d / name);
    for (int f = 0; f < 30; ++f) {
        Image img(40, 30, {"R", "G", "B"});
        for (int y = 0; y < 30; ++y)
            for (int x = 0; x < 40; ++x)
                for (int c = 0; c < 3; ++c) img.at(x, y, c) = value(x, y, f) * (c == 1 ? 0.8f : 1.0f);
        output::writeExr(img, d / (name + "/f." + std::to_string(1000 + f) + ".exr"), false);
    }
    return d / name;
}

/// [min, max] of R, G, B over every EXR file in `dir`.
std::pair<double, double> rgbRange(const fs::path& dir)
{
    double lo = 1e300, hi = -1e300;
    int files = 0;
    for (const auto& f : test::listFiles(dir)) {
        if (fs::path(f).extension() != ".exr") continue;
        ++files;
        for (const char* c : {"R", "G", "B"}) {
            int w = 0, h = 0;
            for (float v : test::readExrChannel(f, c, w, h)) lo = std::min(lo, double(v)), hi = std::max(hi, double(v));
        }
    }
    EXPECT_GT(files, 0) << dir;
    return {lo, hi};
}
} // namespace

namespace {
/// [min, max] of one channel of an EXR file.
std::pair<double, double> channelRange(const fs::path& file, const char* channel)
{
    int w = 0, h = 0;
    const auto px = test::readExrChannel(file, channel, w, h);
    const auto [lo, hi] = std::minmax_element(px.begin(), px.end());
    return {*lo, *hi};
}
} // namespace

TEST(ExtremesCli, RenderedColourStaysInsideTheSourcesRange)
{
    // Before issue 10, colour tracks overshot: voronoi gave -0.0123 in frame 1 of a clip black
    // for 15 frames, paint -0.161, and a 0/65504 edge gave 165 to 2925 Inf values in half EXR.
    // Now every rendered value lies within the source's range (backgrounds set inside it).
    test::TempDir d;
    const auto step = exrClip(d, "step", [](int x, int y, int t) {
        return t < 15 ? 0.0f : float(0.5 + 0.45 * std::sin(0.7 * x + 0.3 * t) * std::cos(0.5 * y - 0.2 * t));
    });
    const auto edge = exrClip(d, "edge", [](int x, int, int t) { return x < 14 + t / 3 ? 0.0f : 65504.0f; });
    test::spit(d / "inside.json",
               R"({"paint": {"background": [0, 0, 0], "texture": "none"}, "tiles": {"depth": 3}})");
    const auto [stepLo, stepHi] = rgbRange(step);
    ASSERT_EQ(stepLo, 0.0);
    for (const std::string style : {"paint", "voronoi", "tiles"}) {
        // Float output: the step, to float rounding of the compositing (a stated 1e-6).
        auto r = runCubist({"render", "--style", style, step, "--params", d / "inside.json", "--float", "-o", d / ("s-" + style)});
        ASSERT_EQ(r.status, 0) << style << ": " << r.err;
        const auto [lo, hi] = rgbRange(d / ("s-" + style));
        EXPECT_GE(lo, stepLo - 1e-6) << style;
        EXPECT_LE(hi, stepHi + 1e-6) << style;
        // Half output (the default) of the 0/65504 edge: written, and nothing beyond 65504.
        r = runCubist({"render", "--style", style, edge, "--params", d / "inside.json", "-o", d / ("e-" + style)});
        ASSERT_EQ(r.status, 0) << style << ": " << r.err;
        const auto [elo, ehi] = rgbRange(d / ("e-" + style));
        EXPECT_GE(elo, 0.0) << style;
        EXPECT_LE(ehi, 65504.0) << style;
        EXPECT_GT(ehi, 30000.0) << style; // the bright side is drawn
    }
}

TEST(ExtremesCli, GrowthFloorsAreNamedAsFlags)
{
    // The library names GrowOptions::separation; the command line says --separation.
    test::TempDir d;
    const std::string sq = test::sourcePath("data-samples/moving_square");
    auto r = runCubist({"grow", sq, "--separation", "1e-15", "-o", d / "w.cbs"});
    test::expectErrorLine(r, {"--separation 1e-15", "outside [0.5, "});
    r = runCubist({"grow", sq, "--step", "1e-9", "-o", d / "w.cbs"});
    test::expectErrorLine(r, {"--step 1e-09", "outside [0.01, 1] frames"});
    EXPECT_FALSE(fs::exists(d / "w.cbs"));
}

class ExtremesCliScale : public ::testing::TestWithParam<double> {};

TEST_P(ExtremesCliScale, EveryCommandIsFiniteOrRefusesByName)
{
    // Issue 10's sweep through the command line: a moving texture scaled by 1e-30 .. 1e30,
    // as float EXR. Ingest, analyze, slice and every worm and kd-tree style either write
    // finite outputs (as float: half holds only +-65504) or refuse with the documented line.
    const double scale = GetParam();
    test::TempDir d;
    const auto src = exrClip(d, "src", [&](int x, int y, int t) {
        return float(scale * (0.5 + 0.4 * std::sin(0.6 * (x - 1.5 * t)) * std::cos(0.4 * y + 0.2 * t)));
    });
    auto r = runCubist({"ingest", src, "-o", d / "c.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"analyze", d / "c.vdb", "--fields", "importance,orientation", "-o", d / "fields.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"slice", d / "fields.vdb", "--time", "12", "--field", "importance", "--float", "-o", d / "imp.exr"});
    ASSERT_EQ(r.status, 0) << r.err;
    const auto [ilo, ihi] = channelRange(d / "imp.exr", "importance");
    EXPECT_TRUE(std::isfinite(ilo) && std::isfinite(ihi));
    EXPECT_GT(ihi, 0.0) << "importance vanished at scale " << scale;
    test::spit(d / "black.json", R"({"paint": {"background": [0, 0, 0], "texture": "none"}})");
    for (const std::string style : {"paint", "voronoi", "tiles"}) {
        // The paint canvas (0.8 grey by default) is a parameter, not the source: black here.
        r = runCubist({"render", "--style", style, d / "c.vdb", "--params", d / "black.json", "--float", "--frames", "10:13",
                       "-o", d / style});
        ASSERT_EQ(r.status, 0) << style << " at scale " << scale << ": " << r.err;
        const auto [lo, hi] = rgbRange(d / style);
        EXPECT_TRUE(std::isfinite(lo) && std::isfinite(hi)) << style << " at scale " << scale;
        EXPECT_GE(lo, 0.0) << style;
        EXPECT_LE(hi, 0.9 * scale * (1 + 1e-5)) << style << ": the texture's maximum is 0.9 scale";
    }
    // Half output: written where the values fit, else the documented refusal.
    r = runCubist({"slice", d / "c.vdb", "--time", "3", "-o", d / "half.exr"});
    if (0.9 * scale < 65520) {
        EXPECT_EQ(r.status, 0) << r.err;
    } else {
        test::expectErrorLine(r, {"half.exr", "beyond half float's range", "--float"});
        EXPECT_FALSE(fs::exists(d / "half.exr"));
    }
}

INSTANTIATE_TEST_SUITE_P(Sweep, ExtremesCliScale, ::testing::Values(1e-30, 1e-12, 1e-5, 1.0, 1e5, 1e19, 1e30));
