// Several cubes at once through the CLI (issue 14, item 5): `render A --with B --compose ...`
// draws both with one style and composes each output frame; each half is exactly the frame
// the input renders alone, a blend's ends are each input, two fields of one volume keep their
// data layers apart, and what cannot be composed is refused in one line with no output.
#include "test_support.h"

#include <cmath>
#include <filesystem>
#include <gtest/gtest.h>

using namespace cubist;
namespace fs = std::filesystem;
using test::runCubist;

namespace {

const std::string kSquare = test::sourcePath("data-samples/moving_square");

struct Frame {
    int w = 0, h = 0;
    std::vector<float> r, a;
};
Frame readFrame(const std::string& path, const std::string& red = "R")
{
    Frame f;
    f.r = test::readExrChannel(path, red, f.w, f.h);
    f.a = test::readExrChannel(path, "A", f.w, f.h);
    return f;
}

class ComposeCli : public ::testing::Test {
protected:
    void SetUp() override
    {
        ASSERT_EQ(runCubist({"ingest", kSquare, "-o", d / "a.vdb"}).status, 0);
        // the same clip from its fifth frame on: another "time step", the same size
        ASSERT_EQ(runCubist({"ingest", kSquare, "--frames", "4:", "-o", d / "b.vdb"}).status, 0);
    }
    test::TempDir d;
};

} // namespace

TEST_F(ComposeCli, EachHalfIsTheFrameItsInputRendersAlone)
{
    for (const char* style : {"paint", "tiles"}) {
        SCOPED_TRACE(style);
        const std::string s(style);
        ASSERT_EQ(runCubist({"render", d / "a.vdb", "--style", s, "-o", d / (s + "-a"), "--frames", "2:3"}).status, 0);
        ASSERT_EQ(runCubist({"render", d / "b.vdb", "--style", s, "-o", d / (s + "-b"), "--frames", "2:3"}).status, 0);
        const auto r = runCubist({"render", d / "a.vdb", "--with", d / "b.vdb", "--style", s, "-o", d / (s + "-ab"), "--frames", "2:3"});
        ASSERT_EQ(r.status, 0) << r.err;
        const auto blend = runCubist(
            {"render", d / "a.vdb", "--with", d / "b.vdb", "--style", s, "--compose", "blend:1", "-o", d / (s + "-blend1"), "--frames", "2:3"});
        ASSERT_EQ(blend.status, 0) << blend.err;
        for (const char* n : {"0003", "0004"}) {
            const std::string f = s + "." + n + ".exr";
            const Frame A = readFrame(d / (s + "-a/") + f), B = readFrame(d / (s + "-b/") + f), AB = readFrame(d / (s + "-ab/") + f);
            ASSERT_EQ(AB.w, A.w + B.w);
            ASSERT_EQ(AB.h, A.h);
            for (int y = 0; y < A.h; ++y) {
                for (int x = 0; x < A.w; ++x) {
                    ASSERT_EQ(AB.r[std::size_t(y * AB.w + x)], A.r[std::size_t(y * A.w + x)]) << f << " " << x << "," << y;
                    ASSERT_EQ(AB.a[std::size_t(y * AB.w + x)], A.a[std::size_t(y * A.w + x)]);
                }
                for (int x = 0; x < B.w; ++x)
                    ASSERT_EQ(AB.r[std::size_t(y * AB.w + A.w + x)], B.r[std::size_t(y * B.w + x)]) << f << " " << x << "," << y;
            }
            // blend:1 is the second input exactly; the frames differ from the first's (another time step)
            const Frame B1 = readFrame(d / (s + "-blend1/") + f);
            ASSERT_EQ(B1.w, B.w);
            EXPECT_EQ(B1.r, B.r) << f;
            EXPECT_NE(A.r, B.r) << f;
        }
    }
}

TEST_F(ComposeCli, TwoFieldsOfOneVolumeSideBySideKeepTheirDataLayersApart)
{
    const std::string vol = d / "fin.vdb";
    ASSERT_EQ(runCubist({"ingest", test::sourcePath("data-samples/bluntfin/bluntfinxyz.bin"), "--resample", "40x32x8", "-o", vol}).status, 0);
    test::spit(d / "recipe.json", R"({"field": "isodensity:Density", "colour": "Density", "separation": 4})");
    test::spit(d / "t.json", R"({"data": {"colour": {"field": "Temperature", "map": "cool_to_warm"}}})");
    test::spit(d / "p.json", R"({"data": {"colour": {"field": "Pressure"}}})");
    const auto r = runCubist({"render", vol, "--style", "paint", "--recipe", d / "recipe.json", "--params", d / "t.json", "--with", vol,
                              "--with-params", d / "p.json", "-o", d / "out", "--frames", "3:3"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::is_regular_file(d / "out/paint.legend.png"));
    EXPECT_TRUE(fs::is_regular_file(d / "out/paint.b.legend.png")); // Pressure's own legend
    int w = 0, h = 0;
    const auto T = test::readExrChannel(d / "out/paint.0004.exr", "data.Temperature", w, h);
    const auto P = test::readExrChannel(d / "out/paint.0004.exr", "data.Pressure", w, h);
    ASSERT_EQ(w, 80);
    ASSERT_EQ(h, 32);
    std::size_t leftT = 0, rightP = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float t = T[std::size_t(y * w + x)], p = P[std::size_t(y * w + x)];
            if (x < 40) {
                EXPECT_TRUE(std::isnan(p)) << x << "," << y; // no pressure on the temperature half
                leftT += std::isfinite(t);
            } else {
                EXPECT_TRUE(std::isnan(t)) << x << "," << y;
                rightP += std::isfinite(p);
            }
        }
    EXPECT_EQ(leftT, 40u * 32u);
    EXPECT_EQ(rightP, 40u * 32u);
}

TEST_F(ComposeCli, WhatCannotBeComposedIsOneLineAndNoOutput)
{
    const std::string out = d / "never";
    test::expectErrorLine(runCubist({"render", d / "a.vdb", "--compose", "blend", "-o", out}), {"--compose blend", "without --with"});
    test::expectErrorLine(runCubist({"render", d / "a.vdb", "--with", d / "b.vdb", "--compose", "blend:1.5", "-o", out}),
                          {"--compose blend:1.5", "[0, 1]"});
    test::expectErrorLine(runCubist({"render", d / "a.vdb", "--with", d / "b.vdb", "--compose", "sideways", "-o", out}),
                          {"--compose sideways", "expected beside, above, blend"});
    test::spit(d / "p.json", R"({"style": "paint"})");
    test::spit(d / "v.json", R"({"style": "voronoi"})");
    test::expectErrorLine(runCubist({"render", d / "a.vdb", "--params", d / "p.json", "--with", d / "b.vdb", "--with-params",
                                     d / "v.json", "-o", out}),
                          {"--with-params", "v.json", "style voronoi", "the first input's is paint"});
    test::expectErrorLine(runCubist({"render", d / "a.vdb", "--with", d / "b.vdb", "--with-params", d / "v.json", "--solids",
                                     d / "none.cbs", "-o", out}),
                          {"--with", "--solids", "each input grows its own solids"});
    // every output frame must sample the second input too: b.vdb has 12 frames
    test::expectErrorLine(runCubist({"render", d / "a.vdb", "--with", d / "b.vdb", "--style", "tiles", "-o", out, "--frames", "0:15"}),
                          {"--frames 0:15", "b.vdb", "outside the frames 0..11"});
    // a second input of another size cannot be blended, nor cut by one plane
    ASSERT_EQ(runCubist({"ingest", kSquare, "--scale", "0.5", "-o", d / "half.vdb"}).status, 0);
    test::expectErrorLine(runCubist({"render", d / "a.vdb", "--with", d / "half.vdb", "--style", "tiles", "--compose", "blend",
                                     "-o", out, "--frames", "0:1"}),
                          {"half.vdb", "64x48 and 32x24 blended", "expected the same size"});
    test::expectErrorLine(runCubist({"render", d / "a.vdb", "--with", d / "half.vdb", "--style", "tiles", "--xt", "10", "-o", out}),
                          {"--with", "half.vdb", "expected the same size to cut both by one plane"});
    EXPECT_FALSE(fs::exists(out));
}
