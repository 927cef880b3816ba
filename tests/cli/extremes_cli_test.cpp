// Extreme values through the CLI (the home of the CLI's extremes tests): an HDR cube whose
// values half float cannot hold is refused when written as half, and written with --float.
#include <cubist/output/writers.h>

#include "test_support.h"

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
