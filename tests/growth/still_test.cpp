// Holding still where the video does (issue 12, item 2): the still mask, no births or ends on
// a static background, and worms that keep their look there.
#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/growth/grower.h>
#include <cubist/growth/still.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "cube_fixtures.h"

#include <cmath>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::growth;

namespace {

double lin(int code) { return srgbToLinear(code / 255.0); }

/// Adds the float field f(x, y, t) named `name` to `cube`.
void addField(volume::Cube& cube, const std::string& name, const std::function<double(double, double, double)>& f)
{
    const volume::Cube other = test::analyticCube(cube.info.width, cube.info.height, cube.info.depth, f, name);
    volume::setGrid(cube, volume::findGrid(other, name));
}

} // namespace

TEST(StillMask, ReproducesAHandComputedMask)
{
    // The coherence test's example (tests/render/coherence_test.cpp), 40 x 4 grey codes: frame 0
    // all 100; frame 1 columns 0..9 at 160 and (30, 1) at 120; frame 2 columns 0..14 at 160.
    // Frame 1 (the pair 0 -> 1) is still from column 17 on; frame 2 on columns 0..2 and 22..39.
    const volume::Cube v = test::greyVideo(40, 4, 3, [](double x, double y, double t) {
        if (t == 1 && x < 10) return lin(160);
        if (t == 2 && x < 15) return lin(160);
        if (t == 1 && x == 30 && y == 1) return lin(120);
        return lin(100);
    });
    const StillMask m(v);
    ASSERT_EQ(m.width(), 40);
    ASSERT_EQ(m.depth(), 3);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 40; ++x) {
            EXPECT_FALSE(m.at(x, y, 0)) << x << "," << y; // frame 0 has no predecessor
            EXPECT_EQ(m.at(x, y, 1), x >= 17) << x << "," << y;
            EXPECT_EQ(m.at(x, y, 2), x <= 2 || x >= 22) << x << "," << y;
        }
    EXPECT_NEAR(m.stillFraction(), (23 + 21) * 4 / 320.0, 1e-12);
    EXPECT_TRUE(m.at(16.6, 0.4, 1));   // nearest pixel (17, 0)
    EXPECT_FALSE(m.at(16.4, 0, 1));    // (16, 0)
    EXPECT_FALSE(m.at(-0.6, 0, 2));    // outside the frame
    EXPECT_FALSE(m.at(20, 0, 3));      // past the last frame
    EXPECT_THROW(StillMask(v, 0), ValueError);
    EXPECT_THROW(StillMask(v, 15, 0), ValueError);
}

TEST(Grower, NoCurveIsBornOrEndsWhereTheVideoHoldsStill)
{
    // Zero flow; importance (the density) swings between 0 (d_sep 8) and 1 (d_sep 3) at
    // frames 4 and 8, so curves are seeded into the gaps and end as too close. The video's left
    // half is static (noise of a level), its right half flickers by 40 levels every frame.
    const int W = 96, H = 48, D = 12;
    volume::Cube video = test::greyVideo(W, H, D, [](double x, double y, double t) {
        const int base = x < 48 ? 120 : (int(t) % 2 ? 160 : 120);
        return lin(base + (test::hash01(int(x), int(y), int(t)) < 0.5 ? 0 : 1));
    });
    const StillMask still(video), none;
    auto field = constantField({0, 0, 1}, W, H, D);
    for (const bool denseFirst : {false, true}) {
        SCOPED_TRACE(denseFirst ? "dense, sparse, dense" : "sparse, dense, sparse");
        addField(video, "importance", [&](double, double, double t) { return (t >= 4 && t < 8) != denseFirst ? 1.0 : 0.0; });
        GrowOptions o;
        o.separation = 8;
        o.minSeparation = 3;
        o.importance = &video;
        o.importanceRef = 1;
        auto count = [&](const StillMask* m, int& bornLeft, int& endedLeft, int& bornRight, int& endedRight) {
            o.still = m;
            GrowStats st;
            bornLeft = endedLeft = bornRight = endedRight = 0;
            for (const auto& c : growCurves(*field, o, &st)) {
                if (c.xy[0][0] < 40) { // clear of the 15x15 box reaching the flicker
                    bornLeft += c.t0 > 0;
                    endedLeft += c.t1() < D - 1;
                } else if (c.xy[0][0] > 56) {
                    bornRight += c.t0 > 0;
                    endedRight += c.t1() < D - 1;
                }
            }
            return st;
        };
        int bl, el, br, er;
        count(&none, bl, el, br, er);
        EXPECT_GT(bl, 20); // without the mask the density swing seeds and ends curves everywhere
        EXPECT_GT(el, 20);
        EXPECT_GT(br, 20);
        EXPECT_GT(er, 20);
        const GrowStats st = count(&still, bl, el, br, er);
        EXPECT_EQ(bl, 0); // with it: none on the static half
        EXPECT_EQ(el, 0);
        EXPECT_GT(br, 20); // and still where the video changes
        EXPECT_GT(er, 20);
        // sparse first: the seeds of the dense frames are refused; dense first: the curves
        // too close in the sparse frames are kept
        EXPECT_GT(denseFirst ? st.keptStill : st.seedsStill, 0);
        // By default (no mask given) a grid field of the video holds as the video's own mask
        // does; a field that is no grid of a video (constant, function, shards) holds nothing.
        o.still = nullptr;
        GrowStats sd, sc;
        {
            // a vec3 grid (0, 0, 1) in the video's cube, named "flow"
            volume::Cube ones = test::greyVideo(W, H, D, [](double, double, double) { return 1.0; });
            auto g = volume::findGrid(ones, volume::kColorField)->deepCopyGrid();
            auto vg = openvdb::gridPtrCast<openvdb::Vec3fGrid>(g);
            for (auto it = vg->beginValueOn(); it; ++it) it.setValue({0, 0, 1});
            vg->setName("flow");
            volume::setGrid(video, vg);
        }
        auto grid = gridField(video, "flow");
        const auto viaGrid = growCurves(*grid, o, &sd);
        o.still = &still;
        const auto viaMask = growCurves(*field, o, &sc);
        EXPECT_EQ(sd.seedsStill, sc.seedsStill);
        EXPECT_EQ(sd.keptStill, sc.keptStill);
        ASSERT_EQ(viaGrid.size(), viaMask.size());
        for (std::size_t i = 0; i < viaGrid.size(); ++i) EXPECT_EQ(viaGrid[i].xy, viaMask[i].xy) << i;
        o.still = nullptr;
        GrowStats sn;
        growCurves(*field, o, &sn); // constant field: no mask
        EXPECT_EQ(sn.seedsStill + sn.keptStill, 0);
    }
    // A mask of another size is refused, naming the option.
    const StillMask small(test::greyVideo(8, 8, 2, [](double, double, double) { return 0.5; }));
    GrowOptions o;
    o.still = &small;
    try {
        growCurves(*field, o);
        ADD_FAILURE() << "no error";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("GrowOptions::still"), std::string::npos) << e.what();
    }
}

TEST(MakeWorms, WormsKeepTheirLookWhereTheVideoHoldsStill)
{
    // A static grey video with a level of noise and a noisy orientation field: a worm that
    // stays put keeps its first frame's colour and orientation; one that moves samples anew.
    const int W = 64, H = 32, D = 10;
    volume::Cube video = test::greyVideo(W, H, D, [](double x, double y, double t) {
        return lin(100 + (test::hash01(int(x), int(y), int(t)) < 0.5 ? 0 : 1) + (x > 40 ? 60 : 0));
    });
    addField(video, "orientation", [](double x, double y, double t) { return 0.3 * (test::hash01(int(x), int(y), int(t), 1) - 0.5); });
    const StillMask still(video);
    const Curve held = constantCurve(10, 10, 0, D - 1, 1);
    Curve moving; // 20 -> 56 across the edge at x = 40 (moving, so sampled every frame)
    moving.id = 2;
    for (int t = 0; t < D; ++t) moving.xy.push_back({20.0 + 4 * t, 20.0});
    const auto worms = makeWorms({held, moving}, &video, 1.0); // a control point a frame: the fit follows the samples
    ASSERT_EQ(worms.size(), 2u);
    const auto& w = worms[0];
    for (int t = 1; t < D; ++t) {
        EXPECT_NEAR(w.track("r").at(t), w.track("r").at(0), 1e-12) << t; // a constant fit, to rounding
        EXPECT_NEAR(w.track("orientation").at(t), w.track("orientation").at(0), 1e-12) << t;
    }
    EXPECT_NEAR(worms[1].track("r").at(0), lin(100), lin(101) - lin(100) + 1e-6);
    EXPECT_NEAR(worms[1].track("r").at(D - 1), lin(160), lin(161) - lin(160) + 1e-6); // at x = 56: sampled anew
    // The same through the default (the mask computed from the colour) and with none.
    const auto byDefault = makeWorms({held}, &video, 1.0);
    for (int t = 0; t < D; ++t) EXPECT_DOUBLE_EQ(byDefault[0].track("orientation").at(t), w.track("orientation").at(t));
    const StillMask none;
    const auto unheld = makeWorms({held}, &video, 1.0, &none);
    double spread = 0;
    for (int t = 1; t < D; ++t)
        spread = std::max(spread, std::abs(unheld[0].track("orientation").at(t) - unheld[0].track("orientation").at(0)));
    EXPECT_GT(spread, 0.01); // without the mask the orientation wanders with the noise
    // Passing the mask explicitly equals computing it.
    const auto explicitMask = makeWorms({held}, &video, 1.0, &still);
    for (int t = 0; t < D; ++t) EXPECT_DOUBLE_EQ(explicitMask[0].track("r").at(t), byDefault[0].track("r").at(t));
}
