// --sweep on render, slice and view (issue 14, item 1): a render or slice of a volume with
// --sweep x|y equals, bit for bit, the same command on the cube turned beforehand by
// `ingest --sweep`; a video refuses another axis.
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "cube_fixtures.h"
#include "test_support.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <gtest/gtest.h>

using namespace cubist;
namespace fs = std::filesystem;

namespace {

/// Every channel of an EXR, for bitwise comparison.
std::vector<std::vector<float>> channels(const std::string& path, const std::vector<std::string>& names)
{
    std::vector<std::vector<float>> out;
    for (const auto& n : names) {
        int w = 0, h = 0;
        out.push_back(test::readExrChannel(path, n, w, h));
    }
    return out;
}

void expectSameFrames(const std::string& a, const std::string& b, const std::vector<std::string>& names, const std::string& what)
{
    ASSERT_TRUE(fs::exists(a)) << a;
    ASSERT_TRUE(fs::exists(b)) << b;
    const auto ca = channels(a, names), cb = channels(b, names);
    for (std::size_t c = 0; c < names.size(); ++c) {
        ASSERT_EQ(ca[c].size(), cb[c].size()) << what << " " << names[c];
        ASSERT_FALSE(ca[c].empty()) << what << " " << names[c];
        std::size_t diff = 0;
        for (std::size_t k = 0; k < ca[c].size(); ++k) diff += std::memcmp(&ca[c][k], &cb[c][k], sizeof(float)) != 0;
        EXPECT_EQ(diff, 0u) << what << " channel " << names[c] << ": " << diff << " of " << ca[c].size() << " values differ";
    }
}

} // namespace

TEST(SweepCli, RenderAndSliceWithSweepEqualTheCubeTurnedBeforehand)
{
    test::TempDir d;
    // density: nested ellipsoids, not symmetric under any turn of the axes
    volume::Cube cube = test::analyticCube(20, 16, 12, [](double x, double y, double z) {
        return std::sqrt((x - 9.3) * (x - 9.3) + 1.7 * (y - 7.1) * (y - 7.1) + 0.6 * (z - 5.2) * (z - 5.2)) + 0.05 * x * z;
    }, "density");
    volume::saveVdb(cube, d / "v.vdb");
    test::spit(d / "recipe.json", R"({"colour": "density", "field": "isodensity:density", "separation": 4})");
    for (const std::string axis : {"x", "y"}) {
        const std::string turned = d / ("t" + axis + ".vdb");
        auto r = test::runCubist({"ingest", d / "v.vdb", "--sweep", axis, "-o", turned});
        ASSERT_EQ(r.status, 0) << r.err;
        // slice: a time plane and an x-t plane of the turned cube
        for (const std::vector<std::string>& plane : {std::vector<std::string>{"--time", "3"}, {"--xt", "4"}}) {
            std::vector<std::string> a = {"slice", d / "v.vdb", "--sweep", axis, "--float", "-o", d / ("sa" + axis + plane[0] + ".exr")};
            std::vector<std::string> b = {"slice", turned, "--float", "-o", d / ("sb" + axis + plane[0] + ".exr")};
            a.insert(a.end(), plane.begin(), plane.end());
            b.insert(b.end(), plane.begin(), plane.end());
            r = test::runCubist(a);
            ASSERT_EQ(r.status, 0) << r.err;
            r = test::runCubist(b);
            ASSERT_EQ(r.status, 0) << r.err;
            expectSameFrames(a[6], b[4], {"density"}, "slice --sweep " + axis + " " + plane[0]);
        }
        // render: the slice style on its time planes, and voronoi grown along constant density
        for (const std::string style : {"slice", "voronoi"}) {
            std::vector<std::string> a = {"render", d / "v.vdb", "--sweep", axis, "--style", style, "--frames", "1:2", "--float",
                                          "--layers", "id", "-o", d / ("ra" + axis + style)};
            std::vector<std::string> b = {"render", turned, "--style", style, "--frames", "1:2", "--float",
                                          "--layers", "id", "-o", d / ("rb" + axis + style)};
            if (style == "voronoi")
                for (auto* v : {&a, &b}) v->insert(v->end(), {"--recipe", d / "recipe.json"});
            r = test::runCubist(a);
            ASSERT_EQ(r.status, 0) << r.err;
            r = test::runCubist(b);
            ASSERT_EQ(r.status, 0) << r.err;
            for (const char* f : {"0002", "0003"})
                expectSameFrames(d / ("ra" + axis + style + "/" + style + "." + f + ".exr"), d / ("rb" + axis + style + "/" + style + "." + f + ".exr"),
                                 {"R", "G", "B", "A", "id"}, "render --sweep " + axis + " " + style + " " + f);
        }
        // the turned render's frames are not the untouched cube's
        r = test::runCubist({"render", d / "v.vdb", "--style", "slice", "--frames", "1:1", "--float", "-o", d / ("rz" + axis)});
        ASSERT_EQ(r.status, 0) << r.err;
        int w = 0, h = 0, wz = 0, hz = 0;
        test::readExrChannel(d / ("ra" + axis + "slice/slice.0002.exr"), "R", w, h);
        test::readExrChannel(d / ("rz" + axis + "/slice.0002.exr"), "R", wz, hz);
        EXPECT_NE(std::make_pair(w, h), std::make_pair(wz, hz)) << axis;
        // nothing of a turned cube is cached beside the input: no worms were written there
        std::error_code ec;
        for (const auto& e : fs::recursive_directory_iterator(d / "v.vdb.cubist-cache", ec))
            EXPECT_EQ(e.path().filename().string().rfind("worms-", 0), std::string::npos) << e.path();
    }
    // a video sweeps along t only
    volume::saveVdb(test::greyVideo(8, 6, 4, [](double x, double, double) { return x / 8; }), d / "video.vdb");
    auto vid = test::runCubist({"render", d / "video.vdb", "--sweep", "x", "--style", "slice", "-o", d / "badv"});
    test::expectErrorLine(vid, {"sweep x", "a video sweeps along t only"});
    auto bad = test::runCubist({"slice", d / "v.vdb", "--sweep", "w", "--time", "0", "-o", d / "bad.exr"});
    test::expectErrorLine(bad, {"--sweep", "'w'", "expected x, y or z"});
    bad = test::runCubist({"render", d / "v.vdb", "--sweep", "q", "--style", "slice", "-o", d / "bad"});
    test::expectErrorLine(bad, {"--sweep", "'q'", "expected x, y or z"});
}

TEST(SweepCli, AVolumeRendersToAnMp4)
{
    // A volume has no frame rate (0): render's MP4 takes 24 frames a second, as slice's does;
    // it once failed with "cannot open a video writer".
    test::TempDir d;
    volume::saveVdb(test::analyticCube(20, 16, 6, [](double x, double y, double z) { return 0.1 * x + 0.05 * y + 0.02 * z; }, "density"),
                    d / "v.vdb");
    const auto r = test::runCubist({"render", d / "v.vdb", "--style", "slice", "-o", d / "out", "--mp4"});
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string mp4 = test::slurp(d / "out/slice.mp4");
    ASSERT_GT(mp4.size(), 8u);
    EXPECT_EQ(mp4.substr(4, 4), "ftyp"); // an ISO media file
}
