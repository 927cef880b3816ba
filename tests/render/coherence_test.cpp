// The paint style's temporal coherence on the real clip, against strokes re-seeded on every
// frame (issue 5: at most a third of the flickering baseline's warping error).
#include "style_fixtures.h"

#include <cubist/analysis/cache.h>
#include <cubist/analysis/coherence.h>
#include <cubist/analysis/fields.h>
#include <cubist/core/error.h>
#include <cubist/growth/grower.h>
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

} // namespace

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
