// `cubist render` on cutting planes (issue 11): the plane options of `cubist slice`, for every
// style; without them, one time plane per output frame as before.
#include "test_support.h"

#include <filesystem>
#include <gtest/gtest.h>

using namespace cubist;
using test::runCubist;
namespace fs = std::filesystem;

namespace {
std::vector<float> channel(const fs::path& f, const char* c, int& w, int& h) { return test::readExrChannel(f, c, w, h); }
const std::string kSquare = test::sourcePath("data-samples/moving_square");
} // namespace

TEST(RenderPlanes, TheSliceStyleOnAnyPlaneIsCubistSlice)
{
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    const std::vector<std::vector<std::string>> planes = {
        {"--xt", "20"}, {"--yt", "13"}, {"--center", "31.5,23.5,7.5", "--normal", "1,0,1"}, {"--time", "4"}};
    int k = 0;
    for (const auto& plane : planes) {
        const std::string dir = d / ("r" + std::to_string(k)), cut = d / ("c" + std::to_string(k) + ".exr");
        ++k;
        std::vector<std::string> ra = {"render", "--style", "slice", d / "sq.vdb", "--float", "-o", dir};
        std::vector<std::string> sa = {"slice", d / "sq.vdb", "--float", "-o", cut};
        ra.insert(ra.end(), plane.begin(), plane.end());
        sa.insert(sa.end(), plane.begin(), plane.end());
        auto r = runCubist(ra);
        ASSERT_EQ(r.status, 0) << plane[0] << ": " << r.err;
        r = runCubist(sa);
        ASSERT_EQ(r.status, 0) << plane[0] << ": " << r.err;
        const auto files = test::listFiles(dir);
        ASSERT_EQ(files.size(), 1u) << plane[0];
        for (const char* c : {"R", "G", "B"}) {
            int w1, h1, w2, h2;
            const auto a = channel(files[0], c, w1, h1), b = channel(cut, c, w2, h2);
            ASSERT_EQ(w1, w2) << plane[0];
            ASSERT_EQ(h1, h2) << plane[0];
            int differ = 0;
            for (std::size_t i = 0; i < a.size(); ++i) differ += a[i] != b[i];
            EXPECT_EQ(differ, 0) << plane[0] << " channel " << c;
        }
    }
}

TEST(RenderPlanes, EveryFrameOfASliceStyleRenderIsCubistSlice)
{
    // The style slices its first frame through sliceCube and the later ones through a
    // CubeSlicer kept between frames: every frame must still be `cubist slice`'s.
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    auto r = runCubist({"render", "--style", "slice", d / "sq.vdb", "--float", "--time", "2:5", "-o", d / "r"});
    ASSERT_EQ(r.status, 0) << r.err;
    const auto files = test::listFiles(d / "r");
    ASSERT_EQ(files.size(), 4u);
    for (int t = 2; t <= 5; ++t) {
        const std::string cut = d / ("c" + std::to_string(t) + ".exr");
        r = runCubist({"slice", d / "sq.vdb", "--float", "--time", std::to_string(t), "-o", cut});
        ASSERT_EQ(r.status, 0) << r.err;
        for (const char* c : {"R", "G", "B"}) {
            int w1, h1, w2, h2;
            const auto a = channel(files[std::size_t(t - 2)], c, w1, h1), b = channel(cut, c, w2, h2);
            ASSERT_EQ(w1, w2);
            ASSERT_EQ(h1, h2);
            ASSERT_EQ(a.size(), b.size());
            int differ = 0;
            for (std::size_t i = 0; i < a.size(); ++i) differ += a[i] != b[i];
            EXPECT_EQ(differ, 0) << "time " << t << " channel " << c;
        }
    }
}

TEST(RenderPlanes, PlaneOptionsChooseTheFramesAndKeysAreInputs)
{
    test::TempDir d;
    ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    // A --time range gives one output frame a time.
    auto r = runCubist({"render", "--style", "slice", d / "sq.vdb", "--time", "2:5", "-o", d / "range"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(test::listFiles(d / "range").size(), 4u);
    // --frames with a plane: refused, nothing written.
    r = runCubist({"render", "--style", "slice", d / "sq.vdb", "--xt", "3", "--frames", "0:2", "-o", d / "both"});
    test::expectErrorLine(r, {"--frames 0:2 with a plane option"});
    EXPECT_FALSE(fs::exists(d / "both"));
    // Two plane options at once: a command-line error (exit 2).
    r = runCubist({"render", "--style", "slice", d / "sq.vdb", "--xt", "3", "--yt", "4", "-o", d / "two"});
    EXPECT_EQ(r.status, 2) << r.err;
    // A keys file is an input: the output folder may not replace it.
    test::spit(d / "keys.json", R"({"frames": 3, "keys": [{"frame": 0, "time": 1}, {"frame": 2, "time": 9}]})");
    r = runCubist({"render", "--style", "slice", d / "sq.vdb", "--keys", d / "keys.json", "-o", d / "keyed"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(test::listFiles(d / "keyed").size(), 3u);
}
