// Extreme values through the CLI (the home of the CLI's extremes tests): an HDR cube whose
// values half float cannot hold is refused when written as half, and written with --float.
#include <cubist/output/writers.h>

#include "test_support.h"

#include <ImfFrameBuffer.h>
#include <ImfInputFile.h>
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
    Imf::InputFile in((d / "s.exr").c_str());
    std::vector<float> red(32 * 24);
    Imf::FrameBuffer fb;
    fb.insert("R", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(red.data()), 4, 4 * 32));
    in.setFrameBuffer(fb);
    in.readPixels(0, 23);
    EXPECT_FLOAT_EQ(red[31], 64992.0f);
    EXPECT_FLOAT_EQ(red[0], 0.0f);
}
