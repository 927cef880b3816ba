// The coherence measures on hand-computed 3-frame examples (issue 12), and the paint style's
// temporal coherence on the real clip against strokes re-seeded on every frame (issue 5: at
// most a third of the flickering baseline's warping error).
#include "static_clip.h"
#include "style_fixtures.h"

#include <cubist/analysis/cache.h>
#include <cubist/analysis/coherence.h>
#include <cubist/analysis/fields.h>
#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/growth/grower.h>
#include <cubist/growth/still.h>
#include <cubist/pipeline/recipes.h>
#include <cubist/render/rasteriser.h>
#include <cubist/style/styles.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>

#include <gtest/gtest.h>

#include <random>

using namespace cubist;

namespace {

std::vector<Image> sourceFrames(const volume::Cube& cube)
{
    std::vector<Image> out;
    std::vector<float> f;
    for (int t = 0; t < cube.info.depth; ++t) {
        volume::readFrame(cube, cube.defaultField(), t, f);
        Image im(cube.info.width, cube.info.height, {"R", "G", "B"});
        im.data = f;
        out.push_back(im);
    }
    return out;
}

std::vector<Image> renderAll(const std::vector<solids::Solid>& s, const style::StyleParams& p, const volume::Cube& cube)
{
    style::Scene sc;
    sc.width = cube.info.width;
    sc.height = cube.info.height;
    sc.depth = cube.info.depth;
    sc.solids = &s;
    auto st = style::makeStyle(p, sc);
    render::Rasteriser r;
    std::vector<Image> out;
    for (int t = 0; t < cube.info.depth; ++t) out.push_back(r.draw(st->frame(t)));
    return out;
}

/// A W x H grey frame of 8-bit sRGB code `code`, as linear light.
Image flat(int W, int H, int code)
{
    Image im(W, H, {"R", "G", "B"});
    std::fill(im.data.begin(), im.data.end(), float(srgbToLinear(code / 255.0)));
    return im;
}

void setCode(Image& im, int x, int y, int c, int code) { im.at(x, y, c) = float(srgbToLinear(code / 255.0)); }
void setCode(Image& im, int x, int y, int code)
{
    for (int c = 0; c < 3; ++c) setCode(im, x, y, c, code);
}

/// Outputs for both hand-computed examples: o0 flat code 50; o1 = o0 but pixel (20, 0) R 80
/// (a change of 30 in one channel: 10 levels as the mean of three) and (5, 2) 140 (90 levels);
/// o2 = o1 but (20, 0) back to 50 and (x2, y2) 62 (12 levels).
std::vector<Image> handOutputs(int W, int H, int x2, int y2)
{
    Image o0 = flat(W, H, 50), o1 = o0, o2;
    setCode(o1, 20, 0, 0, 80);
    setCode(o1, 5, 2, 140);
    o2 = o1;
    setCode(o2, 20, 0, 0, 50);
    setCode(o2, x2, y2, 62);
    return {o0, o1, o2};
}

} // namespace

TEST(Coherence, StaticBackgroundChangeReproducesAHandComputedValue)
{
    // Sources, 40 x 4, grey codes: frame 0 all 100; frame 1 columns 0..9 at 160 (a moving
    // region, 60 levels) and pixel (30, 1) at 120 (a 20-level blip); frame 2 columns 0..14 at
    // 160 and (30, 1) back to 100. The 15 x 15 box covers all 4 rows; clipped to the frame it
    // holds 4 x (columns of [x - 7, x + 7] inside 0..39) pixels.
    const int W = 40, H = 4;
    Image s0 = flat(W, H, 100), s1 = s0, s2 = s0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < 15; ++x) {
            if (x < 10) setCode(s1, x, y, 160);
            setCode(s2, x, y, 160);
        }
    setCode(s1, 30, 1, 120);
    const std::vector<Image> src = {s0, s1, s2};
    // Pair 0: a box reaching column 9 (x <= 16) holds at least 4 x 60 over 60 pixels = 4 levels:
    // moving. For x >= 17 only the blip remains, at most 20 / 40 = 0.5: static, the blip's own
    // pixel too. Static: columns 17..39, 23 x 4 = 92 pixels.
    // Pair 1: D = 60 on columns 10..14 only (0..9 stay at 160) and 20 at (30, 1); static
    // where the box misses columns 10..14: x >= 22 (x - 7 > 14) and x <= 2 (x + 7 < 10), 21
    // columns, 84 pixels. At x = 21 the box [14, 28] has 4 x 60 / 60 = 4 levels: moving; at
    // x = 3 the box [0, 10] has 4 x 60 / 44 = 5.5.
    // Outputs: pair 0 changes (20, 0) by 10 (static) and (5, 2) by 90 (moving): 10 / 92; pair
    // 1 changes (20, 0) by 10 (moving in pair 1) and (39, 3) by 12 (static): 12 / 84.
    const auto out = handOutputs(W, H, 39, 3);
    const auto r = analysis::staticBackgroundChange(out, src);
    ASSERT_EQ(r.perPair.size(), 2u);
    EXPECT_NEAR(r.perPair[0], 10.0 / 92, 1e-12);
    EXPECT_NEAR(r.perPair[1], 12.0 / 84, 1e-12);
    EXPECT_NEAR(r.mean, 22.0 / 176, 1e-12); // pooled over both pairs' static pixels
    EXPECT_NEAR(r.staticShare[0], 92.0 / 160, 1e-12);
    EXPECT_NEAR(r.staticShare[1], 84.0 / 160, 1e-12);
    EXPECT_NEAR(r.staticFraction, 176.0 / 320, 1e-12);
    // The masks themselves, at the edges worked out above.
    analysis::CoherenceReference ref(src, false);
    for (int y = 0; y < H; ++y) {
        EXPECT_EQ(ref.staticMask(0)[std::size_t(y) * W + 16], 0) << y;
        EXPECT_EQ(ref.staticMask(0)[std::size_t(y) * W + 17], 1) << y;
        EXPECT_EQ(ref.staticMask(1)[std::size_t(y) * W + 21], 0) << y;
        EXPECT_EQ(ref.staticMask(1)[std::size_t(y) * W + 22], 1) << y;
        EXPECT_EQ(ref.staticMask(1)[std::size_t(y) * W + 2], 1) << y;
        EXPECT_EQ(ref.staticMask(1)[std::size_t(y) * W + 3], 0) << y;
    }
    EXPECT_EQ(ref.staticMask(0)[1 * W + 30], 1); // the blip's own pixel: its box averages it away
    // The source's own figure: the blip, 20 levels, on both pairs' static pixels.
    const auto own = ref.staticChange(src);
    EXPECT_NEAR(own.perPair[0], 20.0 / 92, 1e-12);
    EXPECT_NEAR(own.perPair[1], 20.0 / 84, 1e-12);
    EXPECT_NEAR(own.mean, 40.0 / 176, 1e-12);
    EXPECT_THROW(ref.warpingError(out), ValueError); // built without the flow
    EXPECT_THROW(analysis::staticBackgroundChange({out[0], out[1]}, src), ValueError);
    EXPECT_THROW(analysis::staticBackgroundChange({s0}, {s0}), ValueError);
}

TEST(Coherence, WarpingErrorReproducesAHandComputedValueOnAStillSource)
{
    // A textured source that does not move: the flow is zero, nothing is occluded, and the
    // error of a pair is the mean over all pixels of sum_c (o_{t+1} - o_t)^2 in sRGB [0, 1].
    const int W = 32, H = 24;
    Image s(W, H, {"R", "G", "B"});
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) setCode(s, x, y, (x * 37 + y * 101 + (x * y) % 7 * 23) % 200 + 30);
    const std::vector<Image> src = {s, s, s};
    const auto out = handOutputs(W, H, 31, 23);
    const double l30 = 30.0 / 255, l90 = 90.0 / 255, l12 = 12.0 / 255;
    const double pair0 = (l30 * l30 + 3 * l90 * l90) / (W * H); // (20, 0) R by 30, (5, 2) by 90
    const double pair1 = (l30 * l30 + 3 * l12 * l12) / (W * H); // (20, 0) R back, (31, 23) by 12
    analysis::CoherenceReference ref(src);
    const auto r = ref.warpingError(out);
    ASSERT_EQ(r.perPair.size(), 2u);
    EXPECT_NEAR(r.perPair[0], pair0, 1e-6 * pair0);
    EXPECT_NEAR(r.perPair[1], pair1, 1e-6 * pair1);
    EXPECT_NEAR(r.mean, (pair0 + pair1) / 2, 1e-6 * pair0);
    EXPECT_DOUBLE_EQ(r.validFraction, 1.0);
    EXPECT_NEAR(analysis::warpingError(out, src).mean, r.mean, 1e-15);
    // Everything is static here: the change is the outputs' whole change over all pixels,
    // (10 + 90) levels in pair 0 and (10 + 12) in pair 1.
    const auto c = ref.staticChange(out);
    EXPECT_NEAR(c.mean, 122.0 / (2 * W * H), 1e-12);
    EXPECT_DOUBLE_EQ(c.staticFraction, 1.0);
    EXPECT_NEAR(ref.staticChange(src).mean, 0, 1e-15);
}

TEST(Coherence, WarpingErrorIsZeroForAStillSequenceAndGrowsWithFlicker)
{
    Image a(32, 24, {"R", "G", "B"}), b = a;
    for (std::size_t i = 0; i < a.data.size(); ++i) a.data[i] = float(i % 17) / 17;
    std::vector<Image> still = {a, a, a};
    EXPECT_NEAR(analysis::warpingError(still, still).mean, 0, 1e-12);
    for (std::size_t i = 0; i < b.data.size(); ++i) b.data[i] = 1 - a.data[i];
    std::vector<Image> flicker = {a, b, a};
    EXPECT_GT(analysis::warpingError(flicker, still).mean, 0.05);
    EXPECT_THROW(analysis::warpingError({a}, {a}), ValueError);
    Image small(8, 8, {"R", "G", "B"});
    EXPECT_THROW(analysis::warpingError({a, small}, {a, a}), ValueError);
}

TEST(Coherence, PaintIsSteadierThanReseededStrokesOnTheRealClip)
{
    volume::LoadOptions lo;
    lo.frames = {30, 53}; // 24 frames with the box moving
    volume::Cube cube = volume::loadCube(std::string(CUBIST_SOURCE_DIR) + "/data-samples/box_320x240_150f.mp4", lo);
    analysis::AnalysisRequest req;
    req.flow = req.importance = req.orientation = true;
    analysis::ensureFields(cube, "", req);
    growth::GrowOptions go;
    go.separation = 6;
    go.importance = &cube;
    go.minSeparation = 3;
    auto field = growth::gridField(cube, "flow");
    const auto worms = growth::makeWorms(growth::growCurves(*field, go), &cube);
    ASSERT_GT(worms.size(), 500u);
    style::StyleParams p; // the defaults: orientation and importance from the tracks
    const auto painted = renderAll(worms, p, cube);

    // The baseline: as many strokes on every frame, placed afresh at random, coloured and
    // oriented from the video at that frame, alive for that frame only.
    std::vector<solids::Solid> reseeded;
    volume::FieldSampler col(cube, cube.defaultField(), volume::Interp::Linear);
    volume::FieldSampler ori(cube, analysis::kOrientationField, volume::Interp::Nearest);
    volume::FieldSampler imp(cube, analysis::kImportanceField, volume::Interp::Linear);
    double impMax = 0;
    for (const auto& f : cube.fields())
        if (f.name == analysis::kImportanceField) impMax = f.max;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> ux(0, cube.info.width), uy(0, cube.info.height);
    std::uint64_t id = 1;
    for (int t = 0; t < cube.info.depth; ++t) {
        int alive = 0;
        for (const auto& w : worms) alive += w.contains(t);
        for (int i = 0; i < alive; ++i) {
            const double x = ux(rng), y = uy(rng);
            const auto c = col.at({x, y, double(t)});
            reseeded.push_back(test::worm(id++, t, t, [&](double) { return std::array<double, 2>{x, y}; },
                                          {c[0], c[1], c[2]}, ori.at({x, y, double(t)})[0],
                                          std::clamp(imp.at({x, y, double(t)})[0] / impMax, 0.0, 1.0)));
        }
    }
    style::StyleParams q = p;
    q.paint.fadeFrames = 0; // one-frame strokes would otherwise never show
    const auto baseline = renderAll(reseeded, q, cube);
    const auto src = sourceFrames(cube);
    const double ours = analysis::warpingError(painted, src).mean;
    const double flicker = analysis::warpingError(baseline, src).mean;
    std::cout << "warping error: paint " << ours << ", re-seeded " << flicker << ", ratio " << ours / flicker << "\n";
    EXPECT_GT(flicker, 0);
    EXPECT_LE(ours, flicker / 3);
}

TEST(Coherence, WormsOnTheStaticBackgroundOfTheGeneratedClipHoldStill)
{
    // Issue 12: on the generated clip (a flat, noisy, static background; a textured disc
    // moving at 1.37, 0.61 px a frame), the paint style's default worms (the pipeline's
    // recipe, along the default optical flow) that stay on the truly static background for
    // their whole life move by no more than 0.05 px over it, and none is born or ends there.
    test::StaticClipOptions so;
    so.width = 320;
    so.height = 240;
    so.frames = 20;
    volume::Cube cube = test::staticClipCube(so);
    style::StyleParams p; // paint
    const auto worms = pipeline::buildWorms(cube, "", pipeline::defaultRecipe(p).worms);
    ASSERT_GT(worms.size(), 1000u);
    const int D = so.frames;
    double cx[64], cy[64];
    for (int t = 0; t < D; ++t) test::staticClipCentre(so, t, cx[t], cy[t]);
    const double margin = test::staticClipRadius(so) + 2 + 15; // past the disc's edge and the 15x15 box
    auto onStatic = [&](double x, double y, int t) { return std::hypot(x - cx[t], y - cy[t]) > margin; };
    std::size_t still = 0, bornOrEnded = 0;
    double worst = 0, flowSum = 0, flowMax = 0;
    std::array<double, 2> worstAt{0, 0};
    std::size_t flowCount = 0, movers = 0;
    volume::FieldSampler flow(cube, "flow", volume::Interp::Linear);
    for (const auto& w : worms) {
        const auto &X = w.track("x"), &Y = w.track("y");
        bool all = true;
        for (int t = w.t0; t <= w.t1 && all; ++t) all = onStatic(X.at(t), Y.at(t), t);
        if (!all) continue;
        ++still;
        bornOrEnded += (w.t0 > 0) + (w.t1 < D - 1);
        for (int t = w.t0; t <= w.t1; ++t) {
            const double moved = std::hypot(X.at(t) - X.at(w.t0), Y.at(t) - Y.at(w.t0));
            if (moved > worst) {
                worst = moved;
                worstAt = {X.at(w.t0), Y.at(w.t0)};
            }
            movers += moved > 0.05 && t == w.t1;
            const auto f = flow.at({X.at(t), Y.at(t), double(t)});
            const double m = std::hypot(double(f[0]), double(f[1]));
            flowSum += m;
            flowMax = std::max(flowMax, m);
            ++flowCount;
        }
    }
    // The worms follow the flow: its size where they are says whether a failure is the flow's.
    std::cout << still << " of " << worms.size() << " worms on the static background; the farthest moved " << worst
              << " px (from " << worstAt[0] << ", " << worstAt[1] << "); " << movers
              << " ended more than 0.05 px from where they began; " << bornOrEnded << " births and ends there; |flow| at them: mean "
              << flowSum / std::max<std::size_t>(1, flowCount) << ", max " << flowMax << " px/frame\n";
    EXPECT_GT(still, worms.size() / 2);
    EXPECT_LE(worst, 0.05);
    EXPECT_EQ(bornOrEnded, 0u);
}

TEST(Coherence, TheGrowersStillMaskIsTheMeasuresStaticBackground)
{
    // growth::StillMask (what the grower and makeWorms hold on) and the static background of
    // analysis::staticBackgroundChange are one definition, computed twice: equal bit for bit.
    test::StaticClipOptions so;
    so.width = 160;
    so.height = 120;
    so.frames = 6;
    const volume::Cube cube = test::staticClipCube(so);
    const auto src = sourceFrames(cube);
    const analysis::CoherenceReference ref(src, false);
    const growth::StillMask still(cube);
    std::size_t on = 0;
    for (int t = 1; t < so.frames; ++t)
        for (int y = 0; y < so.height; ++y)
            for (int x = 0; x < so.width; ++x) {
                const bool a = still.at(x, y, t), b = ref.staticMask(std::size_t(t - 1))[std::size_t(y) * so.width + x] != 0;
                ASSERT_EQ(a, b) << x << "," << y << " frame " << t;
                on += a;
            }
    EXPECT_GT(on, std::size_t(so.width * so.height)); // both parts occur
    EXPECT_LT(on, std::size_t(so.width * so.height * (so.frames - 1)));
}
