// Rendering-solid tracks: fitting 10,000 tracks of 300 samples to one shared B-spline layout
// (one factorisation, many right-hand sides), and evaluating 50,000 solids with six
// parameter tracks each at one time t (four basis weights per solid, reused by its six
// tracks). Targets of issue 4: fit at most 0.2 s, evaluation at most 2 ms.
#include <cubist/analysis/sat.h>
#include <cubist/solids/bspline.h>
#include <cubist/solids/kdtree.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <benchmark/benchmark.h>
#include <random>
#include <vector>

namespace cubist::bench {
namespace {

constexpr int kTracks = 10000, kSamples = 300, kSolids = 50000, kParams = 6;

void FitTracks(benchmark::State& state)
{
    const solids::BSplineLayout layout(0, kSamples - 1, (kSamples - 1) / 4 + 3);
    std::vector<double> times(kSamples);
    for (int i = 0; i < kSamples; ++i) times[i] = i;
    std::mt19937 rng(1);
    std::normal_distribution<double> g;
    std::vector<double> samples(std::size_t(kTracks) * kSamples), control(std::size_t(kTracks) * layout.count());
    for (double& s : samples) s = g(rng);
    for (auto _ : state) {
        // The factorisation is part of the cost: it is done once per layout.
        const solids::TrackFitter fitter(layout, times);
        fitter.fitMany(samples.data(), kTracks, control.data());
        benchmark::DoNotOptimize(control.data());
    }
    state.counters["tracks"] = kTracks;
    state.counters["samples"] = kSamples;
    state.counters["control_points"] = layout.count();
}

struct Solid {
    solids::BSplineLayout layout;
    std::vector<double> control; ///< kParams tracks of layout.count() points, one after another
};

void EvaluateSolids(benchmark::State& state)
{
    // Solids of 30..300 frames starting anywhere in a 600-frame video, as grown worms are.
    std::mt19937 rng(2);
    std::uniform_int_distribution<int> len(30, 300), start(0, 300);
    std::normal_distribution<double> g;
    std::vector<Solid> solids;
    solids.reserve(kSolids);
    for (int s = 0; s < kSolids; ++s) {
        const int t0 = start(rng), n = len(rng);
        solids::BSplineLayout l(t0, t0 + n - 1, (n - 1) / 4 + 3);
        std::vector<double> c(std::size_t(l.count()) * kParams);
        for (double& v : c) v = g(rng);
        solids.push_back({l, std::move(c)});
    }
    std::vector<double> out(std::size_t(kSolids) * kParams);
    const double t = 250.5;
    std::int64_t live = 0;
    for (auto _ : state) {
        // Parallel over solids (each writes its own slots: the result is the same at any
        // thread count).
        live = tbb::parallel_reduce(tbb::blocked_range<int>(0, kSolids, 2048), std::int64_t(0),
            [&](const tbb::blocked_range<int>& r, std::int64_t n) {
                for (int s = r.begin(); s != r.end(); ++s) {
                    const Solid& so = solids[s];
                    if (t < so.layout.t0() || t > so.layout.t1()) continue; // not present at t
                    const solids::BasisWeights w = so.layout.weights(t);
                    const int m = so.layout.count();
                    double* o = &out[std::size_t(s) * kParams];
                    for (int p = 0; p < kParams; ++p) o[p] = w.apply(so.control.data() + std::size_t(p) * m);
                    ++n;
                }
                return n;
            },
            std::plus<std::int64_t>());
        benchmark::DoNotOptimize(out.data());
    }
    state.counters["solids"] = kSolids;
    state.counters["present"] = double(live);
    state.counters["params"] = kParams;
}

/// A 6-level kd-tree over 640x480x300 from a summed-area table of a moving importance blob
/// (the table is built once, untimed; colour means are left out, as the target is the tree).
void KdTree6(benchmark::State& state)
{
    const int W = 640, H = 480, D = 300;
    static const analysis::SummedAreaTable sat = analysis::SummedAreaTable::build(W, H, D, [&](int t, float* out) {
        const double cx = 100 + 1.2 * t, cy = 200 + 0.3 * t;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                out[std::size_t(y) * W + x] = float(0.05 + std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / 2000.0));
    });
    std::size_t cells = 0;
    for (auto _ : state) {
        solids::KdTreeOptions o;
        o.depth = 6;
        const auto cs = solids::buildKdTree(sat, nullptr, 30, o);
        cells = cs.size();
        benchmark::DoNotOptimize(cs.data());
    }
    state.counters["cells"] = double(cells);
    state.counters["depth"] = 6;
}

/// Colour tracks as worms see them: a smooth texture in [0.05, 0.95] (random frequency and
/// phase) with noise of +-0.01, and in half of them a cut to or from black (0) at a random
/// frame, 60 frames each. The quality knob: the fit's bound (0 none, 1 clamp control points,
/// 2 bound control points, 3 clamp values: FitBound's order) at
/// control-point spacing 2, 4 and 8; counters give the fit error and how far the curve leaves
/// the samples' range (sampled 8 times per frame), relative to that range.
void ColourFit(benchmark::State& state)
{
    const auto bound = solids::FitBound(state.range(0));
    const double spacing = double(state.range(1));
    constexpr int kColourTracks = 2000, kFrames = 60;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<std::vector<double>> tracks(kColourTracks, std::vector<double>(kFrames));
    for (auto& tr : tracks) {
        const double f = 0.05 + 0.4 * u(rng), ph = 6.3 * u(rng);
        const bool cut = u(rng) < 0.5, toBlack = u(rng) < 0.5;
        const int at = 5 + int(50 * u(rng));
        for (int i = 0; i < kFrames; ++i) {
            double v = 0.5 + 0.45 * std::sin(f * i + ph) + 0.01 * (2 * u(rng) - 1);
            if (cut && (toBlack ? i >= at : i < at)) v = 0;
            tr[i] = std::clamp(v, 0.0, 1.0);
        }
    }
    std::vector<solids::Track> fitted(tracks.size());
    for (auto _ : state) {
        for (std::size_t k = 0; k < tracks.size(); ++k) fitted[k] = solids::fitFrames(0, tracks[k], spacing, bound);
        benchmark::DoNotOptimize(fitted.data());
    }
    double rms = 0, worst = 0;
    int leaving = 0;
    for (std::size_t k = 0; k < tracks.size(); ++k) {
        const auto [lo, hi] = std::minmax_element(tracks[k].begin(), tracks[k].end());
        const double range = std::max(*hi - *lo, 1e-12);
        double e2 = 0, out = 0;
        for (int i = 0; i < kFrames; ++i) e2 += std::pow(fitted[k].at(i) - tracks[k][i], 2);
        for (int j = 0; j <= 8 * (kFrames - 1); ++j) {
            const double v = fitted[k].at(j / 8.0);
            out = std::max({out, *lo - v, v - *hi});
        }
        rms += std::sqrt(e2 / kFrames);
        worst = std::max(worst, out / range);
        leaving += out > 1e-9 * range;
    }
    state.counters["rms"] = rms / double(tracks.size());
    state.counters["overshoot_max"] = worst;
    state.counters["tracks_leaving"] = double(leaving) / double(tracks.size());
    state.counters["tracks"] = kColourTracks;
    state.counters["bound"] = double(state.range(0));
    state.counters["spacing"] = spacing;
}

BENCHMARK(KdTree6)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(FitTracks)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(EvaluateSolids)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(ColourFit)->ArgsProduct({{0, 1, 2, 3}, {2, 4, 8}})->Unit(benchmark::kMillisecond)->UseRealTime();

} // namespace
} // namespace cubist::bench

BENCHMARK_MAIN();
