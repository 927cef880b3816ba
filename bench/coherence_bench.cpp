// Temporal coherence of the paint style (issue 5): the warping error (Lai et al. 2018) of the
// paint style on real video against the same number of strokes re-seeded independently on
// every frame (the flickering baseline); goal: at most a tenth of the baseline's. The knob
// rows vary fade_frames (how strokes that are born or end inside the video appear).
// Inputs: the embedded clip (always), and the first 90 frames of ../shared/data's 640x480
// box.mp4 when it is present (skipped with a message otherwise).
#include "common/bench_env.h"

#include <cubist/analysis/cache.h>
#include <cubist/analysis/coherence.h>
#include <cubist/analysis/fields.h>
#include <cubist/growth/grower.h>
#include <cubist/render/rasteriser.h>
#include <cubist/solids/bspline.h>
#include <cubist/style/styles.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>

#include <benchmark/benchmark.h>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <random>

namespace cubist::bench {
namespace {

struct Clip {
    std::unique_ptr<volume::Cube> cube;
    std::vector<solids::Solid> worms, reseeded;
    std::vector<Image> sources;
};

/// A one-frame worm at (x, y) with the video's colour, orientation and importance there.
solids::Solid still(std::uint64_t id, int t, double x, double y, volume::FieldSampler& col, volume::FieldSampler& ori,
                    volume::FieldSampler& imp, double impMax)
{
    solids::Solid s;
    s.kind = solids::SolidKind::Worm;
    s.id = id;
    s.t0 = s.t1 = t;
    const auto c = col.at({x, y, double(t)});
    const double v[7] = {x, y, c[0], c[1], c[2], ori.at({x, y, double(t)})[0],
                         std::clamp(imp.at({x, y, double(t)})[0] / impMax, 0.0, 1.0)};
    const char* names[7] = {"x", "y", "r", "g", "b", "orientation", "importance"};
    for (int k = 0; k < 7; ++k) s.tracks.emplace_back(names[k], solids::fitFrames(t, {v[k]}));
    return s;
}

Clip* loadClip(const std::string& path, int frames)
{
    static std::map<std::string, std::unique_ptr<Clip>> clips;
    auto& slot = clips[path];
    if (slot) return slot.get();
    slot = std::make_unique<Clip>();
    Clip& c = *slot;
    volume::LoadOptions lo;
    lo.frames = {0, frames - 1};
    c.cube = std::make_unique<volume::Cube>(volume::loadCube(path, lo));
    analysis::AnalysisRequest req;
    req.flow = req.importance = req.orientation = true;
    analysis::ensureFields(*c.cube, "", req);
    growth::GrowOptions go;
    go.separation = 6;
    go.importance = c.cube.get();
    go.minSeparation = 3;
    auto field = growth::gridField(*c.cube, "flow");
    c.worms = growth::makeWorms(growth::growCurves(*field, go), c.cube.get());
    volume::FieldSampler col(*c.cube, c.cube->defaultField(), volume::Interp::Linear);
    volume::FieldSampler ori(*c.cube, analysis::kOrientationField, volume::Interp::Nearest);
    volume::FieldSampler imp(*c.cube, analysis::kImportanceField, volume::Interp::Linear);
    double impMax = 1;
    for (const auto& f : c.cube->fields())
        if (f.name == analysis::kImportanceField && f.max > 0) impMax = f.max;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> ux(0, c.cube->info.width), uy(0, c.cube->info.height);
    std::uint64_t id = 1;
    for (int t = 0; t < c.cube->info.depth; ++t) {
        int alive = 0;
        for (const auto& w : c.worms) alive += w.contains(t);
        for (int i = 0; i < alive; ++i) c.reseeded.push_back(still(id++, t, ux(rng), uy(rng), col, ori, imp, impMax));
    }
    std::vector<float> f;
    for (int t = 0; t < c.cube->info.depth; ++t) {
        volume::readFrame(*c.cube, c.cube->defaultField(), t, f);
        Image im(c.cube->info.width, c.cube->info.height, {"R", "G", "B"});
        im.data = f;
        c.sources.push_back(std::move(im));
    }
    return slot.get();
}

double warping(const Clip& c, const std::vector<solids::Solid>& s, const style::StyleParams& p)
{
    style::Scene sc;
    sc.width = c.cube->info.width;
    sc.height = c.cube->info.height;
    sc.depth = c.cube->info.depth;
    sc.solids = &s;
    auto st = style::makeStyle(p, sc);
    render::Rasteriser r;
    std::vector<Image> out;
    for (int t = 0; t < sc.depth; ++t) out.push_back(r.draw(st->frame(t)));
    return analysis::warpingError(out, c.sources).mean;
}

/// range(0): clip (0 embedded, 1 shared 640x480); range(1): fade_frames.
void PaintWarpingError(benchmark::State& state)
{
    const bool shared = state.range(0) == 1;
    const std::string path = shared ? std::string(CUBIST_SOURCE_DIR) + "/../shared/data/videos/box.mp4"
                                    : std::string(CUBIST_SOURCE_DIR) + "/data-samples/box_320x240_150f.mp4";
    if (!std::filesystem::exists(path)) {
        state.SkipWithError(("skipped: " + path + " is absent").c_str());
        return;
    }
    Clip* c = loadClip(path, shared ? 90 : 150);
    style::StyleParams p;
    p.paint.fadeFrames = double(state.range(1));
    style::StyleParams q = p;
    q.paint.fadeFrames = 0; // one-frame strokes would otherwise never show
    double ours = 0, flicker = 0;
    for (auto _ : state) {
        ours = warping(*c, c->worms, p);
        flicker = warping(*c, c->reseeded, q);
    }
    state.counters["width"] = c->cube->info.width;
    state.counters["frames"] = c->cube->info.depth;
    state.counters["fade_frames"] = p.paint.fadeFrames;
    state.counters["strokes_per_frame"] = double(c->reseeded.size()) / c->cube->info.depth;
    state.counters["warp_paint"] = ours;
    state.counters["warp_reseeded"] = flicker;
    state.counters["ratio"] = ours / flicker;
}
// The errors are deterministic: one run each, whatever --benchmark_repetitions says.
BENCHMARK(PaintWarpingError)
    ->ArgsProduct({{0, 1}, {0, 4}})
    ->Iterations(1)
    ->Repetitions(1)
    ->Unit(benchmark::kSecond);

} // namespace
} // namespace cubist::bench

BENCHMARK_MAIN();
