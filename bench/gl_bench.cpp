// The OpenGL back end against the CPU rasteriser (issue 13, item 2): the same 640x480 draw
// lists of every style, drawn by both back ends side by side in one run. Each benchmark cycles
// through the lists of kDrawLists frames made before timing (draw only: the style's frame()
// is the same for both back ends and is timed in render_bench's FrameOnly). Back ends: 0 the
// CPU rasteriser into a reused image, 1 OpenGL with the read-back into the same image (what
// `cubist render --backend gl` does), 2 OpenGL without the read-back (what a viewer showing
// the framebuffer as a texture pays). The inputs are built as render_bench builds its own
// (the same sizes and counts; that program's are private to it). Counters of the GL runs: the
// mean CPU time preparing and issuing the layers (upload_ms), waiting for the GL (finish_ms)
// and reading back (read_ms) per frame.
#include "common/bench_env.h"
#include "common/synthetic_video.h"

#include <cubist/analysis/sat.h>
#include <cubist/core/image.h>
#include <cubist/gl/renderer.h>
#include <cubist/pipeline/frame_sources.h>
#include <cubist/render/rasteriser.h>
#include <cubist/solids/bspline.h>
#include <cubist/solids/kdtree.h>
#include <cubist/solids/shards.h>
#include <cubist/solids/solid.h>
#include <cubist/style/styles.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/plane.h>

#include <benchmark/benchmark.h>
#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace cubist::bench {
namespace {

constexpr int kW = kFrameWidth, kH = kFrameHeight;
constexpr int kFrames = 64, kKdFrames = 32;
constexpr int kStrokes = 20000, kVoronoiWorms = 2000, kLines = 32, kKdDepth = 8;
constexpr int kDrawLists = 8;

/// kStrokes worms over t 0..63 (render_bench's motion and colours: drifting at 0.1-0.5 px per
/// frame with a wobble, the synthetic clip's colour under each, a slowly turning orientation).
const std::vector<solids::Solid>& worms()
{
    static const std::vector<solids::Solid> out = [] {
        constexpr int n = kFrames, kTracks = 6;
        struct Motion {
            double x0, y0, vx, vy, amp, omega, phase, theta0, turn;
        };
        std::mt19937 rng(5);
        std::uniform_real_distribution<double> u01(0, 1);
        std::vector<Motion> m(kStrokes);
        for (auto& w : m) {
            const double speed = 0.1 + 0.4 * u01(rng), dir = 2 * M_PI * u01(rng);
            w = {kW * u01(rng), kH * u01(rng), speed * std::cos(dir), speed * std::sin(dir), 2 * u01(rng),
                 2 * M_PI / (32 + 32 * u01(rng)), 2 * M_PI * u01(rng), M_PI * u01(rng), 0.02 * (u01(rng) - 0.5)};
        }
        std::vector<double> samples(std::size_t(kStrokes) * kTracks * n);
        std::vector<float> rgb;
        for (int t = 0; t < n; ++t) {
            syntheticFrameLinear(kW, kH, t, rgb);
            for (int i = 0; i < kStrokes; ++i) {
                const double s = m[i].amp * std::sin(m[i].omega * t + m[i].phase);
                const double x = m[i].x0 + m[i].vx * t - m[i].vy * s, y = m[i].y0 + m[i].vy * t + m[i].vx * s;
                const int px = std::clamp(int(x), 0, kW - 1), py = std::clamp(int(y), 0, kH - 1);
                const float* c = &rgb[(std::size_t(py) * kW + px) * 3];
                double* o = &samples[std::size_t(i) * kTracks * n + t];
                o[0] = x;
                o[n] = y;
                o[2 * n] = c[0];
                o[3 * n] = c[1];
                o[4 * n] = c[2];
                o[5 * n] = m[i].theta0 + m[i].turn * t;
            }
        }
        const solids::BSplineLayout layout = solids::fitFrames(0, std::vector<double>(n, 0.0)).layout;
        std::vector<double> times(n);
        for (int t = 0; t < n; ++t) times[t] = t;
        const solids::TrackFitter fitter(layout, times);
        std::vector<double> control(std::size_t(kStrokes) * kTracks * layout.count());
        fitter.fitMany(samples.data(), std::int64_t(kStrokes) * kTracks, control.data());
        std::vector<solids::Solid> ws(kStrokes);
        const char* names[kTracks] = {"x", "y", "r", "g", "b", "orientation"};
        for (int i = 0; i < kStrokes; ++i) {
            ws[i].kind = solids::SolidKind::Worm;
            ws[i].id = std::uint64_t(i) + 1;
            ws[i].t0 = 0;
            ws[i].t1 = n - 1;
            for (int k = 0; k < kTracks; ++k) {
                const double* c = &control[(std::size_t(i) * kTracks + k) * layout.count()];
                ws[i].tracks.emplace_back(names[k], solids::Track{layout, std::vector<double>(c, c + layout.count())});
            }
        }
        return ws;
    }();
    return out;
}

const volume::Cube& videoCube()
{
    static const volume::Cube cube = syntheticColorCube(kW, kH, kFrames);
    return cube;
}

std::vector<solids::CuttingSurface> cuttingLines()
{
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u01(0, 1);
    std::vector<solids::CuttingSurface> ls(kLines);
    for (auto& l : ls) {
        const double cx = kW * (0.05 + 0.9 * u01(rng)), cy = kH * (0.05 + 0.9 * u01(rng));
        const double a = M_PI * u01(rng), da = 0.6 * (u01(rng) - 0.5);
        const double mx = 60 * (u01(rng) - 0.5), my = 60 * (u01(rng) - 0.5);
        l.keys.push_back({0, {cx, cy}, {std::cos(a), std::sin(a)}});
        l.keys.push_back({double(kFrames - 1), {std::clamp(cx + mx, 1.0, kW - 1.0), std::clamp(cy + my, 1.0, kH - 1.0)},
                          {std::cos(a + da), std::sin(a + da)}});
    }
    return ls;
}

/// Kd-tree solids of depth 8 over 640x480x32 of the clip, importance the luma gradient.
const std::vector<solids::Solid>& kdCells()
{
    static const std::vector<solids::Solid> cells = [] {
        const volume::Cube cube = syntheticColorCube(kW, kH, kKdFrames);
        const auto sat = analysis::SummedAreaTable::build(kW, kH, kKdFrames, [](int t, float* out) {
            std::vector<float> rgb;
            syntheticFrameLinear(kW, kH, t, rgb);
            auto luma = [&](int x, int y) {
                x = std::clamp(x, 0, kW - 1);
                y = std::clamp(y, 0, kH - 1);
                const float* p = &rgb[(std::size_t(y) * kW + x) * 3];
                return 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2];
            };
            for (int y = 0; y < kH; ++y)
                for (int x = 0; x < kW; ++x) {
                    const float gx = luma(x + 1, y) - luma(x - 1, y), gy = luma(x, y + 1) - luma(x, y - 1);
                    out[std::size_t(y) * kW + x] = 0.02f + std::sqrt(gx * gx + gy * gy);
                }
        });
        solids::KdTreeOptions o;
        o.depth = kKdDepth;
        return solids::buildKdTree(sat, &cube, cube.info.fps, o);
    }();
    return cells;
}

/// The draw lists of one configuration: kDrawLists frames spread over the scene.
struct Lists {
    std::string name;
    std::vector<draw::DrawList> lists;
};

Lists makeLists(const std::string& name, style::StyleKind kind, bool oblique)
{
    static std::vector<std::unique_ptr<style::FrameSource>> sources; // kept: the lists hold their frames
    static std::vector<solids::Solid> fewWorms(worms().begin(), worms().begin() + kVoronoiWorms);
    static const std::vector<solids::CuttingSurface> lines = cuttingLines();
    style::StyleParams p;
    p.style = kind;
    style::Scene sc;
    sc.width = kW;
    sc.height = kH;
    sc.depth = kFrames;
    sc.fps = 24;
    switch (kind) {
    case style::StyleKind::Paint:
        p.paint.importanceScale = 1;
        p.paint.length = 12;
        p.paint.width = 5;
        sc.solids = &worms();
        break;
    case style::StyleKind::Voronoi: sc.solids = &fewWorms; break;
    case style::StyleKind::Shards:
        p.shards.ring = 8;
        sources.push_back(pipeline::cubeFrames(videoCube()));
        sc.video = sources.back().get();
        sc.lines = lines;
        break;
    case style::StyleKind::Mosaic:
        sources.push_back(pipeline::cubeFrames(videoCube()));
        sc.video = sources.back().get();
        break;
    case style::StyleKind::Tiles:
        p.tiles.depth = kKdDepth;
        sc.solids = &kdCells();
        sc.depth = kKdFrames;
        break;
    default: fail("gl_bench: no lists for this style");
    }
    auto st = style::makeStyle(p, sc);
    Lists out;
    out.name = name;
    volume::CubeInfo dims;
    dims.width = kW;
    dims.height = kH;
    dims.depth = sc.depth;
    for (int k = 0; k < kDrawLists; ++k) {
        const double T = double(k * (sc.depth - 1) / kDrawLists);
        draw::DrawList d;
        if (oblique)
            st->frame(volume::resolvePlane(volume::PlaneSpec::pointNormal({kW / 2.0, kH / 2.0, T + 1}, {0.3, 0.2, 1}), dims,
                                           kW, kH),
                      T, d);
        else
            d = st->frame(T);
        out.lists.push_back(std::move(d));
    }
    return out;
}

std::vector<Lists>& allLists()
{
    static std::vector<Lists> all = [] {
        std::vector<Lists> v;
        v.push_back(makeLists("paint_20000", style::StyleKind::Paint, false));
        v.push_back(makeLists("voronoi_2000", style::StyleKind::Voronoi, false));
        v.push_back(makeLists("shards_ring8", style::StyleKind::Shards, false));
        v.push_back(makeLists("mosaic", style::StyleKind::Mosaic, false));
        v.push_back(makeLists("tiles_depth8", style::StyleKind::Tiles, false));
        v.push_back(makeLists("tiles_oblique", style::StyleKind::Tiles, true)); // a pixel layer
        return v;
    }();
    return all;
}

gl::Renderer& renderer()
{
    static gl::Renderer r;
    return r;
}

/// Draw only, cycling through the lists: backend 0 CPU, 1 GL with read-back, 2 GL without.
void BM_Draw(benchmark::State& state)
{
    const Lists& l = allLists()[std::size_t(state.range(0))];
    const int backend = int(state.range(1));
    render::Rasteriser cpu;
    Image img;
    gl::DrawStats st, sum;
    std::size_t i = 0;
    // one untimed frame: shaders warm, textures and atlases uploaded, buffers sized
    if (backend == 0) cpu.draw(l.lists[0], img);
    else renderer().draw(l.lists[0], img);
    for (auto _ : state) {
        const draw::DrawList& d = l.lists[i++ % l.lists.size()];
        if (backend == 0) cpu.draw(d, img);
        else if (backend == 1) renderer().draw(d, img, {}, &st);
        else renderer().render(d, {}, &st);
        sum.uploadMs += st.uploadMs;
        sum.drawMs += st.drawMs;
        sum.readMs += st.readMs;
        benchmark::DoNotOptimize(img.data.data());
        benchmark::ClobberMemory();
    }
    const double n = double(std::max<std::int64_t>(1, state.iterations()));
    state.counters["backend"] = backend;
    if (backend > 0) {
        state.counters["upload_ms"] = sum.uploadMs / n;
        state.counters["finish_ms"] = sum.drawMs / n;
        state.counters["read_ms"] = sum.readMs / n;
    }
    state.counters["primitives"] = double(l.lists[0].primitiveCount());
    state.SetLabel(l.name + (backend == 0 ? " cpu" : backend == 1 ? " gl" : " gl-no-readback"));
}

void registerAll()
{
    // The context is made (and its description printed) before timing; a machine without
    // OpenGL fails here with the context's one-line error.
    try {
        std::cerr << "bench: gl: " << renderer().description() << "\n";
    } catch (const std::exception& e) {
        fail(e.what());
    }
    benchmark::AddCustomContext("gl_renderer", renderer().description());
    const char* names[] = {"paint_20000", "voronoi_2000", "shards_ring8", "mosaic", "tiles_depth8", "tiles_oblique"};
    for (int s = 0; s < 6; ++s)
        for (int b = 0; b < 3; ++b)
            benchmark::RegisterBenchmark((std::string("GlDraw/") + names[s]).c_str(), BM_Draw)
                ->Args({s, b})
                ->UseRealTime()
                ->Unit(benchmark::kMillisecond);
}

} // namespace
} // namespace cubist::bench

int main(int argc, char** argv)
{
    benchmark::Initialize(&argc, argv);
    cubist::bench::registerAll();
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
