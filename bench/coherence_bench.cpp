// Temporal coherence of the styles (issues 5 and 12): for paint, voronoi and tiles, each with
// its defaults (pipeline::defaultRecipe), the warping error (Lai et al. 2018) and the change
// on the static background (analysis::staticBackgroundChange) of the output, beside the
// source's own figures and a same-look baseline re-seeded on every frame:
// - paint, voronoi: as many one-frame worms on every frame as the style has alive, placed
//   afresh at random, coloured, oriented and weighted from the video at that frame;
// - tiles: a kd-tree of the same depth whose cuts are drawn afresh at random on every frame
//   (within the cells' balance range), each cell its mean colour at that frame.
// Goals: warping error at most a tenth of the baseline's (issue 5); static-background change
// of paint at most 1.5x the source's own (issue 12). Paint also with fade_frames 0 and with
// worms not held still (growth::StillMask empty: the growth before issue 12, item 2), with the
// births and ends that fall on the static background; and what holding still costs the growth
// (GrowStillCost, timed).
// The flow trade (issue 12, FlowCoherence): paint with its defaults on vtest and the generated
// clip along the flow of each method and confidence setting (the clip's importance and
// orientation kept): the flow's time per pair and its mean |flow| on the static background
// beside paint's warping error, static-background change, births and ends.
// Clips (bounded, so that the suite stays short): ../shared/data's box.mp4 (first 40 frames,
// 640x480) and vtest_first12s_streamcopy.avi (first 60 frames, 768x576), each skipped with a
// message when absent, and the generated clip of tests/support/static_clip.h (a flat, noisy,
// static background before a moving textured disc; 640x480, 30 frames).
#include "common/bench_env.h"
#include "static_clip.h"

#include <cubist/analysis/cache.h>
#include <cubist/analysis/coherence.h>
#include <cubist/analysis/fields.h>
#include <cubist/analysis/flow.h>
#include <cubist/growth/grower.h>
#include <cubist/growth/still.h>
#include <cubist/pipeline/recipes.h>
#include <cubist/render/rasteriser.h>
#include <cubist/solids/bspline.h>
#include <cubist/style/styles.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include <benchmark/benchmark.h>
#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <malloc.h>
#include <map>
#include <memory>
#include <random>

namespace cubist::bench {
namespace {

struct ClipSpec {
    const char* name;
    std::string path; ///< empty: generated
    int frames;
};

ClipSpec clipSpec(int which)
{
    const std::string shared = std::string(CUBIST_SOURCE_DIR) + "/../shared/data/videos/";
    switch (which) {
    case 0: return {"box.mp4", shared + "box.mp4", 40};
    case 1: return {"vtest", shared + "vtest_first12s_streamcopy.avi", 60};
    default: return {"generated", "", 30};
    }
}

struct Clip {
    std::unique_ptr<volume::Cube> cube;
    std::vector<Image> sources;
    std::unique_ptr<analysis::CoherenceReference> ref;
    double warpSource = 0, staticSource = 0, staticFraction = 0;
    double seconds = 0; ///< load, analysis and the reference
};

Clip* loadClip(int which)
{
    static std::map<int, std::unique_ptr<Clip>> clips;
    auto& slot = clips[which];
    if (slot) return slot.get();
    const ClipSpec spec = clipSpec(which);
    const auto start = std::chrono::steady_clock::now();
    slot = std::make_unique<Clip>();
    Clip& c = *slot;
    if (spec.path.empty()) {
        test::StaticClipOptions so;
        so.frames = spec.frames;
        c.cube = std::make_unique<volume::Cube>(test::staticClipCube(so));
    } else {
        volume::LoadOptions lo;
        lo.frames = {0, spec.frames - 1};
        c.cube = std::make_unique<volume::Cube>(volume::loadCube(spec.path, lo));
    }
    analysis::AnalysisRequest req;
    req.flow = req.importance = req.orientation = true;
    analysis::ensureFields(*c.cube, "", req);
    std::vector<float> f;
    for (int t = 0; t < c.cube->info.depth; ++t) {
        volume::readFrame(*c.cube, c.cube->defaultField(), t, f);
        Image im(c.cube->info.width, c.cube->info.height, {"R", "G", "B"});
        im.data = f;
        c.sources.push_back(std::move(im));
    }
    c.ref = std::make_unique<analysis::CoherenceReference>(c.sources);
    c.warpSource = c.ref->warpingError(c.sources).mean;
    const auto own = c.ref->staticChange(c.sources);
    c.staticSource = own.mean;
    c.staticFraction = own.staticFraction;
    c.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return slot.get();
}

/// A one-frame worm at (x, y) with the video's colour, orientation and importance there:
/// constant tracks (every control point the value; a B-spline's weights sum to 1) on the
/// layout that fitFrames gives one sample at t, `layout`.
solids::Solid still(std::uint64_t id, int t, double x, double y, const solids::BSplineLayout& layout,
                    volume::FieldSampler& col, volume::FieldSampler& ori, volume::FieldSampler& imp, double impMax)
{
    solids::Solid s;
    s.kind = solids::SolidKind::Worm;
    s.id = id;
    s.t0 = s.t1 = t;
    const auto c = col.at({x, y, double(t)});
    const double v[7] = {x, y, c[0], c[1], c[2], ori.at({x, y, double(t)})[0],
                         std::clamp(imp.at({x, y, double(t)})[0] / impMax, 0.0, 1.0)};
    const char* names[7] = {"x", "y", "r", "g", "b", "orientation", "importance"};
    for (int k = 0; k < 7; ++k) {
        solids::Track tr;
        tr.layout = layout;
        tr.control.assign(std::size_t(layout.count()), v[k]);
        s.tracks.emplace_back(names[k], std::move(tr));
    }
    return s;
}

/// As many one-frame worms on every frame as `worms` has alive there, at random.
std::vector<solids::Solid> reseededWorms(const volume::Cube& cube, const std::vector<solids::Solid>& worms)
{
    volume::FieldSampler col(cube, cube.defaultField(), volume::Interp::Linear);
    volume::FieldSampler ori(cube, analysis::kOrientationField, volume::Interp::Nearest);
    volume::FieldSampler imp(cube, analysis::kImportanceField, volume::Interp::Linear);
    double impMax = 1;
    for (const auto& f : cube.fields())
        if (f.name == analysis::kImportanceField && f.max > 0) impMax = f.max;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> ux(-0.5, cube.info.width - 0.5), uy(-0.5, cube.info.height - 0.5);
    std::vector<solids::Solid> out;
    std::uint64_t id = 1;
    for (int t = 0; t < cube.info.depth; ++t) {
        int alive = 0;
        for (const auto& w : worms) alive += w.contains(t);
        const solids::BSplineLayout layout = solids::fitFrames(t, {0.0}).layout;
        for (int i = 0; i < alive; ++i) {
            const double x = ux(rng), y = uy(rng);
            out.push_back(still(id++, t, x, y, layout, col, ori, imp, impMax));
        }
    }
    return out;
}

/// A kd-tree of `depth` whose cuts are drawn at random on every frame, within the cells'
/// [balance, 1 - balance] range as buildKdTree keeps them; each cell its mean linear colour
/// at that frame. Tracks fitted with a control point per frame (spacing 1).
std::vector<solids::Solid> reseededKdTree(const volume::Cube& cube, int depth, double balance)
{
    using Rect = std::array<double, 4>;
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    const int nodes = 1 << (depth + 1);
    std::vector<std::vector<Rect>> bounds(nodes, std::vector<Rect>(D));
    std::vector<std::vector<double>> cuts(nodes, std::vector<double>(D, 0));
    std::vector<std::array<std::vector<double>, 3>> mean(nodes);
    for (auto& m : mean)
        for (auto& c : m) c.resize(D);
    std::mt19937 rng(13);
    std::uniform_real_distribution<double> u(balance, 1 - balance);
    std::vector<float> frame;
    std::vector<double> pre(std::size_t(W + 1) * (H + 1) * 3);
    for (int t = 0; t < D; ++t) {
        bounds[1][t] = {0, 0, double(W), double(H)};
        for (int n = 1; n < (1 << depth); ++n) {
            const int axis = int(std::log2(n)) % 2;
            const Rect r = bounds[n][t];
            const double c = r[axis] + u(rng) * (r[axis + 2] - r[axis]);
            cuts[n][t] = c;
            Rect a = r, b = r;
            a[axis + 2] = c;
            b[axis] = c;
            bounds[2 * n][t] = a;
            bounds[2 * n + 1][t] = b;
        }
        volume::readFrame(cube, cube.defaultField(), t, frame);
        std::fill(pre.begin(), pre.end(), 0.0);
        auto P = [&](int x, int y, int c) -> double& { return pre[(std::size_t(y) * (W + 1) + x) * 3 + c]; };
        for (int y = 1; y <= H; ++y)
            for (int x = 1; x <= W; ++x)
                for (int c = 0; c < 3; ++c)
                    P(x, y, c) = frame[(std::size_t(y - 1) * W + (x - 1)) * 3 + c] + P(x - 1, y, c) + P(x, y - 1, c) -
                                 P(x - 1, y - 1, c);
        for (int n = 2; n < nodes; ++n) {
            const Rect& r = bounds[n][t];
            const int x0 = std::clamp(int(std::lround(r[0])), 0, W - 1), y0 = std::clamp(int(std::lround(r[1])), 0, H - 1);
            const int x1 = std::clamp(int(std::lround(r[2])), x0 + 1, W), y1 = std::clamp(int(std::lround(r[3])), y0 + 1, H);
            const double area = double(x1 - x0) * (y1 - y0);
            for (int c = 0; c < 3; ++c) mean[n][c][t] = (P(x1, y1, c) - P(x0, y1, c) - P(x1, y0, c) + P(x0, y0, c)) / area;
        }
    }
    std::vector<solids::Solid> out;
    std::vector<double> samples(D);
    for (int n = 2; n < nodes; ++n) {
        solids::Solid so;
        so.kind = solids::SolidKind::KdCell;
        so.id = std::uint64_t(n);
        so.t0 = 0;
        so.t1 = D - 1;
        const char* names[4] = {"x0", "y0", "x1", "y1"};
        for (int k = 0; k < 4; ++k) {
            for (int t = 0; t < D; ++t) samples[t] = bounds[n][t][k];
            so.tracks.emplace_back(names[k], solids::fitFrames(0, samples, 1));
        }
        if (n < (1 << depth)) so.tracks.emplace_back("cut", solids::fitFrames(0, cuts[n], 1));
        const char* cn[3] = {"r", "g", "b"};
        for (int c = 0; c < 3; ++c) so.tracks.emplace_back(cn[c], solids::fitFrames(0, mean[n][c], 1, solids::kColourFit));
        out.push_back(std::move(so));
    }
    return out;
}

/// Worms born after frame 0 (ending before the last frame) and, of them, those whose first
/// (last) position lies on the static background of the pair that leads into (out of) it.
struct Events {
    double births = 0, deaths = 0, birthsStatic = 0, deathsStatic = 0;
    double shortLived = 0; ///< born after frame 0 and ended before the last within 8 frames
};

Events events(const Clip& c, const std::vector<solids::Solid>& worms)
{
    Events e;
    const int W = c.cube->info.width, H = c.cube->info.height, D = c.cube->info.depth;
    auto onStatic = [&](const solids::Solid& w, int t, std::size_t pair) {
        const int x = std::clamp(int(std::lround(w.track("x").at(t))), 0, W - 1);
        const int y = std::clamp(int(std::lround(w.track("y").at(t))), 0, H - 1);
        return c.ref->staticMask(pair)[std::size_t(y) * W + x] != 0;
    };
    for (const auto& w : worms) {
        if (w.t0 > 0) {
            ++e.births;
            e.birthsStatic += onStatic(w, w.t0, std::size_t(w.t0 - 1));
        }
        if (w.t1 < D - 1) {
            ++e.deaths;
            e.deathsStatic += onStatic(w, w.t1, std::size_t(w.t1));
        }
        e.shortLived += w.t0 > 0 && w.t1 < D - 1 && w.t1 - w.t0 < 8;
    }
    return e;
}

std::vector<Image> render(const Clip& c, const std::vector<solids::Solid>& s, const style::StyleParams& p)
{
    style::Scene sc;
    sc.width = c.cube->info.width;
    sc.height = c.cube->info.height;
    sc.depth = c.cube->info.depth;
    sc.fps = c.cube->info.fps;
    sc.solids = &s;
    auto st = style::makeStyle(p, sc);
    render::Rasteriser r;
    std::vector<Image> out;
    for (int t = 0; t < sc.depth; ++t) out.push_back(r.draw(st->frame(t)));
    return out;
}

constexpr const char* kStyles[] = {"paint", "voronoi", "tiles"};

/// The worms of buildWorms (the fields are in the cube already) grown and fitted without
/// holding still (GrowOptions::still and makeWorms' mask empty): the growth before issue 12.
std::vector<solids::Solid> wormsNotHeld(volume::Cube& cube, const pipeline::WormRecipe& r)
{
    growth::GrowOptions o;
    o.separation = r.separation;
    o.testRatio = r.testRatio;
    o.step = r.step;
    o.integrator = growth::parseIntegrator(r.integrator);
    o.minFrames = std::min(r.minFrames, cube.info.depth);
    if (r.density) {
        o.importance = &cube;
        o.minSeparation = r.minSeparation;
        o.importanceRef = r.importanceRef;
    }
    const growth::StillMask none;
    o.still = &none;
    auto field = growth::gridField(cube, r.field);
    return growth::makeWorms(growth::growCurves(*field, o), &cube, r.spacing, &none);
}

/// Variants of a row: the style's defaults, paint with fade_frames 0, worms not held still.
enum Variant { kDefaults = 0, kNoFade = 1, kNotHeld = 2 };

/// range(0): clip (0 box.mp4, 1 vtest, 2 generated); range(1): style (0 paint, 1 voronoi,
/// 2 tiles); range(2): Variant.
void StyleCoherence(benchmark::State& state)
{
    const ClipSpec spec = clipSpec(int(state.range(0)));
    if (!spec.path.empty() && !std::filesystem::exists(spec.path)) {
        state.SkipWithError(("skipped: " + spec.path + " is absent").c_str());
        return;
    }
    Clip* c = loadClip(int(state.range(0)));
    const int styleIndex = int(state.range(1));
    const int variant = int(state.range(2));
    style::StyleParams p;
    p.style = styleIndex == 0 ? style::StyleKind::Paint : styleIndex == 1 ? style::StyleKind::Voronoi : style::StyleKind::Tiles;
    if (variant == kNoFade) p.paint.fadeFrames = 0;
    const pipeline::StyleRecipe recipe = pipeline::defaultRecipe(p);
    std::vector<solids::Solid> solids, baseline;
    style::StyleParams q = p;
    auto clock = [] { return std::chrono::steady_clock::now(); };
    auto since = [&](auto t0) { return std::chrono::duration<double>(clock() - t0).count(); };
    auto t0 = clock();
    if (recipe.kind == pipeline::StyleRecipe::Kind::Worms)
        solids = variant == kNotHeld ? wormsNotHeld(*c->cube, recipe.worms) : pipeline::buildWorms(*c->cube, "", recipe.worms);
    else
        solids = pipeline::buildKdTree(*c->cube, "", recipe.kdTree);
    const double buildSeconds = since(t0);
    t0 = clock();
    if (recipe.kind == pipeline::StyleRecipe::Kind::Worms) {
        baseline = reseededWorms(*c->cube, solids);
        q.paint.fadeFrames = 0; // one-frame strokes would otherwise never show
    } else {
        baseline = reseededKdTree(*c->cube, recipe.kdTree.depth, recipe.kdTree.balance);
    }
    const double baselineSeconds = since(t0);
    const Events ev = recipe.kind == pipeline::StyleRecipe::Kind::Worms ? events(*c, solids) : Events{};
    analysis::WarpingError ws, wb;
    analysis::StaticChange ss, sb;
    for (auto _ : state) {
        const auto out = render(*c, solids, p);
        ws = c->ref->warpingError(out);
        ss = c->ref->staticChange(out);
        const auto base = render(*c, baseline, q);
        wb = c->ref->warpingError(base);
        sb = c->ref->staticChange(base);
    }
    state.SetLabel(std::string(spec.name) + " " + kStyles[styleIndex]);
    state.counters["clip"] = double(state.range(0));
    state.counters["style"] = styleIndex;
    state.counters["width"] = c->cube->info.width;
    state.counters["height"] = c->cube->info.height;
    state.counters["frames"] = c->cube->info.depth;
    state.counters["fade_frames"] = p.paint.fadeFrames;
    state.counters["variant"] = variant;
    state.counters["solids"] = double(solids.size());
    state.counters["warp_style"] = ws.mean;
    state.counters["warp_reseeded"] = wb.mean;
    state.counters["warp_source"] = c->warpSource;
    state.counters["static_style"] = ss.mean;
    state.counters["static_reseeded"] = sb.mean;
    state.counters["static_source"] = c->staticSource;
    state.counters["static_fraction"] = c->staticFraction;
    state.counters["clip_setup_s"] = c->seconds;
    state.counters["build_s"] = buildSeconds;
    state.counters["births"] = ev.births;
    state.counters["deaths"] = ev.deaths;
    state.counters["births_static"] = ev.birthsStatic;
    state.counters["deaths_static"] = ev.deathsStatic;
    state.counters["short_lived"] = ev.shortLived;
    state.counters["baseline_s"] = baselineSeconds;
}
// The figures are deterministic: one run each, whatever --benchmark_repetitions says.
BENCHMARK(StyleCoherence)
    ->ArgsProduct({{0, 1, 2}, {0, 1, 2}, {kDefaults}})
    ->ArgsProduct({{0, 1, 2}, {0}, {kNoFade, kNotHeld}})
    ->Iterations(1)
    ->Repetitions(1)
    ->Unit(benchmark::kSecond);

/// The flow methods and confidence settings of the trade rows (FlowOptions otherwise the
/// defaults; index 1 is the default flow).
struct FlowSetting {
    analysis::FlowMethod method;
    int preset;
    analysis::FlowConfidence confidence;
};
constexpr int kFlowRuns = 3;
constexpr FlowSetting kFlowSettings[] = {
    {analysis::FlowMethod::Dis, 1, analysis::FlowConfidence::None},
    {analysis::FlowMethod::Dis, 1, analysis::FlowConfidence::Change},
    {analysis::FlowMethod::Dis, 1, analysis::FlowConfidence::ChangeAndStructure},
    {analysis::FlowMethod::Dis, 0, analysis::FlowConfidence::Change},
    {analysis::FlowMethod::Dis, 2, analysis::FlowConfidence::Change},
    {analysis::FlowMethod::Farneback, 0, analysis::FlowConfidence::None},
    {analysis::FlowMethod::Farneback, 0, analysis::FlowConfidence::Change},
};

/// range(0): clip (1 vtest, 2 generated); range(1): index into kFlowSettings. Paint with its
/// defaults along that flow: the clip's cube with its colour, importance and orientation and
/// the flow computed afresh (timed: the median of 3 runs).
void FlowCoherence(benchmark::State& state)
{
    const ClipSpec spec = clipSpec(int(state.range(0)));
    if (!spec.path.empty() && !std::filesystem::exists(spec.path)) {
        state.SkipWithError(("skipped: " + spec.path + " is absent").c_str());
        return;
    }
    Clip* c = loadClip(int(state.range(0)));
    const FlowSetting& f = kFlowSettings[state.range(1)];
    analysis::FlowOptions fo;
    fo.method = f.method;
    fo.disPreset = f.preset;
    fo.confidence = f.confidence;
    volume::Cube cube;
    cube.info = c->cube->info;
    for (const char* g : {volume::kColorField, analysis::kImportanceField, analysis::kOrientationField})
        volume::setGrid(cube, volume::findGrid(*c->cube, c->cube->hasField(g) ? g : c->cube->defaultField()));
    // The flow's time: the median of 3 runs, real and process CPU (all threads).
    auto cpuNow = [] {
        timespec ts{};
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
        return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
    };
    std::vector<double> real, cpu;
    for (int run = 0; run < kFlowRuns; ++run) {
        if (run > 0) { // the previous run's flow freed and the heap trimmed, as for a fresh process
            auto& grids = cube.grids()->grids;
            grids.erase(std::remove_if(grids.begin(), grids.end(),
                                       [](const auto& g) { return g->getName() == analysis::kFlowField; }),
                        grids.end());
            malloc_trim(0);
        }
        const auto t0 = std::chrono::steady_clock::now();
        const double c0 = cpuNow();
        analysis::computeFlow(cube, fo);
        cpu.push_back(cpuNow() - c0);
        real.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(real.begin(), real.end());
    std::sort(cpu.begin(), cpu.end());
    // Mean |flow| on the issue's static background (the reference's mask of each pair).
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    double still = 0;
    std::int64_t nStill = 0;
    std::vector<float> fl;
    for (int t = 0; t + 1 < D; ++t) {
        volume::readFrame(cube, analysis::kFlowField, t, fl);
        const auto& m = c->ref->staticMask(std::size_t(t));
        for (std::size_t i = 0; i < std::size_t(W) * H; ++i)
            if (m[i]) still += std::hypot(fl[i * 3], fl[i * 3 + 1]), ++nStill;
    }
    style::StyleParams p;
    p.style = style::StyleKind::Paint;
    const pipeline::StyleRecipe recipe = pipeline::defaultRecipe(p);
    const auto worms = pipeline::buildWorms(cube, "", recipe.worms);
    const auto baseline = reseededWorms(cube, worms);
    style::StyleParams q = p;
    q.paint.fadeFrames = 0; // one-frame strokes would otherwise never show
    const Events ev = events(*c, worms);
    analysis::WarpingError ws, wb;
    analysis::StaticChange ss;
    for (auto _ : state) {
        const auto out = render(*c, worms, p);
        ws = c->ref->warpingError(out);
        ss = c->ref->staticChange(out);
        wb = c->ref->warpingError(render(*c, baseline, q));
    }
    state.SetLabel(std::string(spec.name) + " paint, flow " + analysis::toString(f.method) +
                   (f.method == analysis::FlowMethod::Dis ? std::to_string(f.preset) : "") + " " +
                   analysis::toString(f.confidence));
    state.counters["clip"] = double(state.range(0));
    state.counters["method"] = f.method == analysis::FlowMethod::Dis ? 0 : 1;
    state.counters["preset"] = f.preset;
    state.counters["confidence"] = double(int(f.confidence));
    state.counters["width"] = W;
    state.counters["height"] = H;
    state.counters["frames"] = D;
    state.counters["flow_pair_s"] = real[kFlowRuns / 2] / std::max(1, D - 1);
    state.counters["flow_pair_cpu_s"] = cpu[kFlowRuns / 2] / std::max(1, D - 1);
    state.counters["static_flow"] = nStill ? still / double(nStill) : 0.0;
    state.counters["solids"] = double(worms.size());
    state.counters["warp_style"] = ws.mean;
    state.counters["warp_reseeded"] = wb.mean;
    state.counters["warp_source"] = c->warpSource;
    state.counters["static_style"] = ss.mean;
    state.counters["static_source"] = c->staticSource;
    state.counters["births"] = ev.births;
    state.counters["deaths"] = ev.deaths;
    state.counters["births_static"] = ev.birthsStatic;
    state.counters["deaths_static"] = ev.deathsStatic;
}
// Deterministic figures but the flow's time: one run each.
BENCHMARK(FlowCoherence)
    ->ArgsProduct({{1, 2}, {0, 1, 2, 3, 4, 5, 6}})
    ->Iterations(1)
    ->Repetitions(1)
    ->Unit(benchmark::kSecond);

/// What holding still costs the growth: range(0) 0: growCurves and makeWorms without a mask
/// (wormsNotHeld), 1: buildWorms with the defaults (both compute the still mask, growCurves
/// from the flow grid's cube and makeWorms from the colour), 2: one StillMask alone;
/// range(1): the clip. Timed.
void GrowStillCost(benchmark::State& state)
{
    const ClipSpec spec = clipSpec(int(state.range(1)));
    if (!spec.path.empty() && !std::filesystem::exists(spec.path)) {
        state.SkipWithError(("skipped: " + spec.path + " is absent").c_str());
        return;
    }
    Clip* c = loadClip(int(state.range(1)));
    style::StyleParams p;
    const auto recipe = pipeline::defaultRecipe(p).worms;
    std::size_t n = 0;
    for (auto _ : state) {
        if (state.range(0) == 2) {
            const growth::StillMask m(*c->cube);
            benchmark::DoNotOptimize(m.stillFraction());
            continue;
        }
        const auto w = state.range(0) == 0 ? wormsNotHeld(*c->cube, recipe) : pipeline::buildWorms(*c->cube, "", recipe);
        n = w.size();
    }
    state.counters["held"] = double(state.range(0));
    state.counters["clip"] = double(state.range(1));
    state.counters["worms"] = double(n);
    state.counters["width"] = c->cube->info.width;
    state.counters["height"] = c->cube->info.height;
    state.counters["frames"] = c->cube->info.depth;
}
BENCHMARK(GrowStillCost)->ArgsProduct({{0, 1, 2}, {1}})->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(3);

} // namespace
} // namespace cubist::bench

BENCHMARK_MAIN();
