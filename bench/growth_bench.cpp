// The time-sweeping grower (issue 4): growing worms along a flow field through a 640x480x300
// cube (target: at most 5 s; the paper took about 2 minutes), and the trade tables: step and
// integrator against time and trajectory error in an analytic rotating field, and separation
// against curve count and time.
#include "common/bench_env.h"
#include "detail/grid_builder.h"

#include <cubist/growth/grower.h>
#include <cubist/volume/vdb.h>

#include <benchmark/benchmark.h>
#include <cmath>
#include <memory>
#include <vector>

namespace cubist::bench {
namespace {

/// A smooth, time-varying flow (dx, dy, 1) stored as a Vec3 grid, like the analysis flow.
volume::Cube flowCube(int W, int H, int D)
{
    volume::Cube c;
    c.info.width = W;
    c.info.height = H;
    c.info.depth = c.info.sourceFrames = D;
    c.info.source = "analytic flow";
    volume::detail::SlabBuilder b(W, H, 3, "flow", c.info.source);
    std::vector<float> s(std::size_t(W) * H * 3);
    for (int t = 0; t < D; ++t) {
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                float* p = &s[(std::size_t(y) * W + x) * 3];
                p[0] = float(1.5 * std::sin(2 * M_PI * y / 211.0 + t / 50.0));
                p[1] = float(0.8 * std::cos(2 * M_PI * x / 173.0));
                p[2] = 1.0f;
            }
        b.addSlice(s.data());
    }
    auto g = b.finish();
    g->setTransform(volume::cubeTransform(c.info));
    volume::setGrid(c, g);
    return c;
}

volume::Cube* gFlow = nullptr;

void GrowAlongFlow(benchmark::State& state)
{
    if (!gFlow) gFlow = new volume::Cube(flowCube(kFrameWidth, kFrameHeight, benchFrames()));
    growth::GrowOptions o;
    o.separation = double(state.range(0));
    std::size_t curves = 0;
    growth::GrowStats st;
    for (auto _ : state) {
        auto f = growth::gridField(*gFlow, "flow");
        const auto cs = growth::growCurves(*f, o, &st);
        curves = cs.size();
        benchmark::DoNotOptimize(cs.data());
    }
    state.counters["separation"] = o.separation;
    state.counters["curves"] = double(curves);
    state.counters["frames"] = benchFrames();
    state.counters["born"] = double(st.born);
}

/// Rigid rotation about (cx, cy): the exact path of every curve is a circle.
void RotationTrade(benchmark::State& state)
{
    const auto method = growth::Integrator(state.range(0));
    const double step = 1.0 / double(state.range(1));
    const double cx = 320, cy = 240, w = 0.02;
    double worst = 0;
    std::size_t curves = 0;
    for (auto _ : state) {
        auto f = growth::functionField([&](const Vec3& p) { return Vec3{-w * (p.y - cy), w * (p.x - cx), 1.0}; },
                                       kFrameWidth, kFrameHeight, 100);
        growth::GrowOptions o;
        o.separation = 16;
        o.integrator = method;
        o.step = step;
        const auto cs = growth::growCurves(*f, o);
        state.PauseTiming();
        worst = 0;
        for (const auto& c : cs) {
            const double r0x = c.xy[0][0] - cx, r0y = c.xy[0][1] - cy;
            for (std::size_t i = 0; i < c.xy.size(); ++i) {
                const double a = w * double(i);
                const double ex = cx + r0x * std::cos(a) - r0y * std::sin(a), ey = cy + r0x * std::sin(a) + r0y * std::cos(a);
                worst = std::max(worst, std::hypot(c.xy[i][0] - ex, c.xy[i][1] - ey));
            }
        }
        curves = cs.size();
        state.ResumeTiming();
    }
    state.counters["method"] = double(state.range(0));
    state.counters["step"] = step;
    state.counters["max_error"] = worst;
    state.counters["curves"] = double(curves);
}

BENCHMARK(GrowAlongFlow)->Arg(8)->Arg(4)->Arg(16)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(RotationTrade)
    ->Args({0, 1})->Args({0, 4})->Args({1, 1})->Args({1, 4})->Args({2, 1})->Args({2, 4})
    ->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

} // namespace
} // namespace cubist::bench

BENCHMARK_MAIN();
