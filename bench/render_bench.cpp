// The styles and the CPU rasteriser (issue 5): one full 640x480 frame, style.frame(T) plus
// Rasteriser::draw into a reused image, from solids and cubes built once before timing, with
// T advancing by one frame every iteration (so the tracks are evaluated at a new t and the
// ring buffers load a new frame). Targets: paint 20,000 strokes >= 60 frames/s and 60,000
// >= 30; Voronoi of 2,000 worms, shards of 32 lines (ring 8) and depth-8 tiles >= 60 each.
// Trade tables: stroke count, the Voronoi cone radius (time against the share of pixels that
// differ from the exact unbounded diagram), the ring size N, and the tile depth. FrameOnly /
// DrawOnly time the two halves of a frame apart, to tell where a frame's time goes.
#include "common/bench_env.h"
#include "common/synthetic_video.h"

#include <cubist/analysis/sat.h>
#include <cubist/core/hash.h>
#include <cubist/core/image.h>
#include <cubist/render/rasteriser.h>
#include <cubist/solids/bspline.h>
#include <cubist/solids/kdtree.h>
#include <cubist/solids/shards.h>
#include <cubist/solids/solid.h>
#include <cubist/draw/brushes.h>
#include <cubist/pipeline/assets.h>
#include <cubist/pipeline/frame_sources.h>
#include <cubist/style/ring.h>
#include <cubist/style/styles.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/plane.h>

#include <benchmark/benchmark.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <tbb/info.h>
#include <vector>

namespace cubist::bench {
namespace {

using Clock = std::chrono::steady_clock;

constexpr int kW = kFrameWidth, kH = kFrameHeight;
/// Worm solids and the video cube span frames 0..kFrames-1; T plays them back and forth.
constexpr int kFrames = 64;
/// The kd-tree's cube is shorter, to keep its setup (table, tree, colour means) short.
constexpr int kKdFrames = 32;
constexpr int kMaxWorms = 60000;
constexpr int kVoronoiWorms = 2000;
constexpr int kLines = 32;
constexpr int kKdDepth = 8;
/// Stroke size for every stroke count: 20,000 footprints of 12 x 5 cover the frame about 3.9
/// times, and the built-in brushes' mean opacity (about 0.5, printed in the context) brings
/// the paint laid down to about twice the frame.
constexpr double kStrokeLength = 12, kStrokeWidth = 5;
/// The Voronoi difference against the exact diagram is measured on this frame.
constexpr double kVoronoiCheckT = 32;
/// DrawOnly cycles through the lists of this many frames, computed before timing.
constexpr int kDrawLists = 8;

// --- Inputs, built once (function-local statics) --------------------------------------------

/// kMaxWorms worm solids over t 0..63: positions uniform over the frame drifting at 0.1-0.5
/// px per frame with a small wobble, a slowly turning orientation, and the colour of the
/// synthetic clip under the worm at each frame. Tracks x, y, r, g, b, orientation, fitted with
/// fitFrames' layout (control points every 4 frames) through one TrackFitter for all of them.
const std::vector<solids::Solid>& allWorms()
{
    static const std::vector<solids::Solid> worms = [] {
        constexpr int n = kFrames, kTracks = 6;
        struct Motion {
            double x0, y0, vx, vy, amp, omega, phase, theta0, turn;
        };
        std::mt19937 rng(5);
        std::uniform_real_distribution<double> u01(0, 1);
        std::vector<Motion> m(kMaxWorms);
        for (auto& w : m) {
            const double speed = 0.1 + 0.4 * u01(rng), dir = 2 * M_PI * u01(rng);
            w = {kW * u01(rng), kH * u01(rng), speed * std::cos(dir), speed * std::sin(dir), 2 * u01(rng),
                 2 * M_PI / (32 + 32 * u01(rng)), 2 * M_PI * u01(rng), M_PI * u01(rng), 0.02 * (u01(rng) - 0.5)};
        }
        auto pos = [&](const Motion& w, int t, double& x, double& y) {
            const double s = w.amp * std::sin(w.omega * t + w.phase);
            x = w.x0 + w.vx * t - w.vy * s;
            y = w.y0 + w.vy * t + w.vx * s;
        };
        // samples[(worm * kTracks + track) * n + t]: one track after another, as fitMany wants
        std::vector<double> samples(std::size_t(kMaxWorms) * kTracks * n);
        std::vector<float> rgb;
        for (int t = 0; t < n; ++t) {
            syntheticFrameLinear(kW, kH, t, rgb);
            for (int i = 0; i < kMaxWorms; ++i) {
                double x, y;
                pos(m[i], t, x, y);
                const int px = std::clamp(int(x), 0, kW - 1), py = std::clamp(int(y), 0, kH - 1);
                const float* c = &rgb[(std::size_t(py) * kW + px) * 3];
                double* s = &samples[std::size_t(i) * kTracks * n + t];
                s[0 * n] = x;
                s[1 * n] = y;
                s[2 * n] = c[0];
                s[3 * n] = c[1];
                s[4 * n] = c[2];
                s[5 * n] = m[i].theta0 + m[i].turn * t;
            }
        }
        // fitFrames(0, samples of 64 frames) lays out the same points; one factorisation here
        const solids::BSplineLayout layout = solids::fitFrames(0, std::vector<double>(n, 0.0)).layout;
        std::vector<double> times(n);
        for (int t = 0; t < n; ++t) times[t] = t;
        const solids::TrackFitter fitter(layout, times);
        std::vector<double> control(std::size_t(kMaxWorms) * kTracks * layout.count());
        fitter.fitMany(samples.data(), std::int64_t(kMaxWorms) * kTracks, control.data());
        std::vector<solids::Solid> out(kMaxWorms);
        const char* names[kTracks] = {"x", "y", "r", "g", "b", "orientation"};
        for (int i = 0; i < kMaxWorms; ++i) {
            solids::Solid& s = out[i];
            s.kind = solids::SolidKind::Worm;
            s.id = std::uint64_t(i) + 1;
            s.t0 = 0;
            s.t1 = n - 1;
            for (int k = 0; k < kTracks; ++k) {
                const double* c = &control[(std::size_t(i) * kTracks + k) * layout.count()];
                s.tracks.emplace_back(names[k], solids::Track{layout, std::vector<double>(c, c + layout.count())});
            }
        }
        // fitted, not just stored: the tracks reproduce their samples
        for (int i : {0, kMaxWorms / 2, kMaxWorms - 1})
            for (int t : {0, 17, 63}) {
                double x, y;
                pos(m[i], t, x, y);
                if (std::abs(out[i].track("x").at(t) - x) > 0.05 || std::abs(out[i].track("y").at(t) - y) > 0.05)
                    fail("worm " + std::to_string(i) + " at t " + std::to_string(t) + ": the fitted track misses its samples");
            }
        return out;
    }();
    return worms;
}

/// The first n worms of allWorms() (the same solids for every count), kept per count.
const std::vector<solids::Solid>& worms(int n)
{
    static std::map<int, std::vector<solids::Solid>> byCount;
    if (n == kMaxWorms) return allWorms();
    auto it = byCount.find(n);
    if (it == byCount.end())
        it = byCount.emplace(n, std::vector<solids::Solid>(allWorms().begin(), allWorms().begin() + n)).first;
    return it->second;
}

/// The synthetic clip as a 640x480x64 colour cube, for shards and mosaics.
const volume::Cube& videoCube()
{
    static const volume::Cube cube = [] {
        volume::Cube c = syntheticColorCube(kW, kH, kFrames);
        if (c.info.voxelCount() != std::int64_t(kW) * kH * kFrames) fail("the video cube is not 640x480x64");
        return c;
    }();
    return cube;
}

/// kLines cutting lines, keyed at frames 0 and 63: centres uniform inside the frame (kept
/// inside it), moving up to 60 px and turning up to 0.6 rad between the keys.
const std::vector<solids::CuttingSurface>& cuttingLines()
{
    static const std::vector<solids::CuttingSurface> lines = [] {
        std::mt19937 rng(9);
        std::uniform_real_distribution<double> u01(0, 1);
        std::vector<solids::CuttingSurface> ls(kLines);
        for (auto& l : ls) {
            const double cx = kW * (0.05 + 0.9 * u01(rng)), cy = kH * (0.05 + 0.9 * u01(rng));
            const double a = M_PI * u01(rng), da = 0.6 * (u01(rng) - 0.5);
            const double mx = 60 * (u01(rng) - 0.5), my = 60 * (u01(rng) - 0.5);
            l.keys.push_back({0, {cx, cy}, {std::cos(a), std::sin(a)}});
            l.keys.push_back({double(kFrames - 1),
                              {std::clamp(cx + mx, 1.0, kW - 1.0), std::clamp(cy + my, 1.0, kH - 1.0)},
                              {std::cos(a + da), std::sin(a + da)}});
        }
        return ls;
    }();
    return lines;
}

/// Kd-tree solids of depth 8 over a 640x480x32 cube of the clip: the importance is the luma
/// gradient magnitude of each frame plus a floor of 0.02 (edges and the moving shapes weigh
/// most), its summed-area table built from the frames, the cells' colour from the cube.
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
        auto cs = solids::buildKdTree(sat, &cube, cube.info.fps, o);
        const std::size_t expected = (std::size_t(1) << (kKdDepth + 1)) - 2; // depths 1..8
        if (cs.size() != expected)
            fail("kd-tree of depth 8: " + std::to_string(cs.size()) + " cells, expected " + std::to_string(expected));
        return cs;
    }();
    return cells;
}

// --- What is drawn: a style over its scene, kept per configuration ---------------------------

/// A frame source that counts its reads and their time: what the ring buffer loads.
class CountingSource final : public style::FrameSource {
public:
    explicit CountingSource(std::unique_ptr<style::FrameSource> s) : mInner(std::move(s)) {}
    int width() const override { return mInner->width(); }
    int height() const override { return mInner->height(); }
    int frameCount() const override { return mInner->frameCount(); }
    std::string name() const override { return mInner->name(); }
    draw::TexturePtr read(int t) override
    {
        const auto start = Clock::now();
        auto tex = mInner->read(t);
        seconds += std::chrono::duration<double>(Clock::now() - start).count();
        ++loads;
        return tex;
    }
    void readRegion(int t, int x0, int y0, int x1, int y1, std::vector<float>& out) override
    {
        const auto start = Clock::now();
        mInner->readRegion(t, x0, y0, x1, y1, out);
        seconds += std::chrono::duration<double>(Clock::now() - start).count();
        ++loads;
    }
    std::int64_t loads = 0;
    double seconds = 0;

private:
    std::unique_ptr<style::FrameSource> mInner;
};

struct Subject {
    std::unique_ptr<CountingSource> video; ///< shards, mosaic: the cube's frames
    std::unique_ptr<style::Style> style;
    int depth = kFrames;                   ///< frames of the scene
    long step = 0;                         ///< frames drawn so far, across runs
    /// T of a step: 0, 1, ..., depth - 1, depth - 2, ..., 1, 0, 1, ... (playback back and
    /// forth, so that the ring always moves by one frame and never jumps back to the start).
    double at(long k) const
    {
        const long period = 2L * (depth - 1), r = k % period;
        return double(r < depth ? r : period - r);
    }
    draw::DrawList next() { return style->frame(at(++step)); }
    /// The next frame into `d`, reusing its storage (as a player or `cubist render` does).
    void next(draw::DrawList& d) { style->frame(at(++step), d); }
};

/// The subject called `key`, made by `make` the first time.
Subject& subject(const std::string& key, const std::function<void(Subject&)>& make)
{
    static std::map<std::string, std::unique_ptr<Subject>> subjects;
    auto& s = subjects[key];
    if (!s) {
        s = std::make_unique<Subject>();
        make(*s);
    }
    return *s;
}

style::Scene frameScene(int depth)
{
    style::Scene sc;
    sc.width = kW;
    sc.height = kH;
    sc.depth = depth;
    sc.fps = 24;
    return sc;
}

Subject& paint(int strokes)
{
    return subject("paint/" + std::to_string(strokes), [strokes](Subject& s) {
        style::StyleParams p;
        p.style = style::StyleKind::Paint;
        p.paint.importanceScale = 1; // no importance track
        p.paint.length = kStrokeLength;
        p.paint.width = kStrokeWidth;
        style::Scene sc = frameScene(kFrames);
        sc.solids = &worms(strokes);
        s.style = style::makeStyle(p, sc);
    });
}

Subject& voronoi(double radius)
{
    return subject("voronoi/" + std::to_string(radius), [radius](Subject& s) {
        style::StyleParams p;
        p.style = style::StyleKind::Voronoi;
        p.voronoi.radius = radius;
        style::Scene sc = frameScene(kFrames);
        sc.solids = &worms(kVoronoiWorms);
        s.style = style::makeStyle(p, sc);
    });
}

/// Shards of the cutting lines with ring N; `spread`: each shard takes its frame from up to
/// N frames either side (shards.time_jitter = N), so that the whole ring is in use.
Subject& shards(int ring, bool spread)
{
    return subject("shards/" + std::to_string(ring) + "/" + std::to_string(spread), [ring, spread](Subject& s) {
        style::StyleParams p;
        p.style = style::StyleKind::Shards;
        p.shards.ring = ring;
        if (spread) p.shards.timeJitter = ring;
        s.video = std::make_unique<CountingSource>(pipeline::cubeFrames(videoCube()));
        style::Scene sc = frameScene(kFrames);
        sc.lines = cuttingLines();
        sc.video = s.video.get();
        s.style = style::makeStyle(p, sc);
    });
}

Subject& mosaic()
{
    return subject("mosaic", [](Subject& s) {
        style::StyleParams p;
        p.style = style::StyleKind::Mosaic;
        s.video = std::make_unique<CountingSource>(pipeline::cubeFrames(videoCube()));
        style::Scene sc = frameScene(kFrames);
        sc.video = s.video.get();
        s.style = style::makeStyle(p, sc);
    });
}

Subject& tiles(double depth)
{
    return subject("tiles/" + std::to_string(depth), [depth](Subject& s) {
        style::StyleParams p;
        p.style = style::StyleKind::Tiles;
        p.tiles.depth = depth;
        style::Scene sc = frameScene(kKdFrames);
        sc.solids = &kdCells();
        s.style = style::makeStyle(p, sc);
        s.depth = kKdFrames;
    });
}

// --- Timing -------------------------------------------------------------------------------

/// CUBIST_BENCH_HASH=1: prints the FNV-1a hash of the last image a benchmark drew, so that two
/// builds can be shown to draw the same bits (with CUBIST_BENCH_ITERATIONS, the same frame).
void printImageHash(const std::string& what, const Image& img)
{
    if (!std::getenv("CUBIST_BENCH_HASH")) return;
    const std::uint64_t h =
        fnv1a64(std::string(reinterpret_cast<const char*>(img.data.data()), img.data.size() * sizeof(float)));
    std::fprintf(stderr, "image %s: %016llx\n", what.c_str(), static_cast<unsigned long long>(h));
}

/// Full frames: frame(T) + draw, T advancing by one frame per iteration (Subject::at), after
/// one untimed frame at the current T (so that a ring buffer holds its window, as it does
/// during playback). Counters: fps (iterations over the loop's wall time), the primitives of
/// the last list and, with a video, the frames the ring loaded and their time, per frame.
void fullFrames(benchmark::State& state, Subject& s)
{
    render::Rasteriser r;
    Image img;
    r.draw(s.style->frame(s.at(s.step)), img);
    const std::int64_t loads0 = s.video ? s.video->loads : 0;
    const double load0 = s.video ? s.video->seconds : 0;
    std::size_t primitives = 0;
    const auto start = Clock::now();
    draw::DrawList d;
    for (auto _ : state) {
        s.next(d);
        r.draw(d, img);
        primitives = d.primitiveCount();
        benchmark::DoNotOptimize(img.data.data());
        benchmark::ClobberMemory();
    }
    const double secs = std::chrono::duration<double>(Clock::now() - start).count();
    printImageHash("frame of " + std::to_string(primitives) + " primitives", img);
    const double n = double(state.iterations());
    state.counters["fps"] = n / secs;
    state.counters["primitives"] = double(primitives);
    if (s.video) {
        state.counters["loads_per_frame"] = double(s.video->loads - loads0) / n;
        state.counters["load_ms"] = (s.video->seconds - load0) * 1e3 / n;
    }
}

/// The memory floor of a frame (issue 16): writing one 640x480 RGBA float image once, 4.9 MB
/// at this machine's 19.5 GB/s, 0.25 ms.
constexpr double kMemoryBandwidth = 19.5e9;
double floorSeconds() { return double(kW) * kH * 4 * sizeof(float) / kMemoryBandwidth; }

/// The floor over the measured time per frame (the loop's wall time over its iterations).
double floorShare(const benchmark::State& state)
{
    const double perFrame = state.counters.at("fps") > 0 ? 1 / double(state.counters.at("fps")) : 0;
    return perFrame > 0 ? floorSeconds() / perFrame : 0;
}

void BM_Paint(benchmark::State& state)
{
    const int n = int(state.range(0));
    Subject& s = paint(n);
    // every worm lives over the whole clip: each frame draws all of them
    const draw::DrawList d = s.style->frame(kFrames / 2);
    if (d.primitiveCount() != std::size_t(n))
        fail("paint of " + std::to_string(n) + " worms drew " + std::to_string(d.primitiveCount()) + " strokes");
    double footprint = 0; // the parallelograms' area, in frames
    for (const auto& sp : std::get<draw::SpriteLayer>(d.layers.at(0)).sprites)
        footprint += 4 * std::abs(double(sp.ux) * sp.vy - double(sp.vx) * sp.uy);
    fullFrames(state, s);
    state.counters["strokes"] = n;
    state.counters["footprint_frames"] = footprint / (double(kW) * kH);
    state.counters["floor_pct"] = 100 * floorShare(state);
}

/// Pixels of `img` whose RGB differ from the exact unbounded Voronoi diagram at
/// kVoronoiCheckT (nearestCellsBruteForce, computed once), as a fraction of the frame.
double voronoiDifference(const Image& img)
{
    static const std::vector<float> exact = [] {
        const draw::DrawList d = voronoi(0).style->frame(kVoronoiCheckT);
        const auto& layer = std::get<draw::CellLayer>(d.layers.at(0));
        const std::vector<int> nearest = render::nearestCellsBruteForce(layer, kW, kH);
        std::vector<float> rgb(std::size_t(kW) * kH * 3);
        for (std::size_t p = 0; p < nearest.size(); ++p) {
            if (nearest[p] < 0) fail("the unbounded Voronoi diagram leaves a pixel without a cell");
            for (int k = 0; k < 3; ++k) rgb[p * 3 + k] = layer.cells[nearest[p]].colour[k];
        }
        return rgb;
    }();
    std::int64_t differ = 0;
    const int nc = img.numChannels();
    for (std::size_t p = 0; p < std::size_t(kW) * kH; ++p)
        for (int k = 0; k < 3; ++k)
            if (img.data[p * nc + k] != exact[p * 3 + k]) {
                ++differ;
                break;
            }
    return double(differ) / (double(kW) * kH);
}

void BM_Voronoi(benchmark::State& state)
{
    const double radius = double(state.range(0));
    Subject& s = voronoi(radius);
    // untimed: the difference from the exact diagram and the distance tests per pixel
    render::Rasteriser r;
    Image img;
    render::RasterStats st;
    r.draw(s.style->frame(kVoronoiCheckT), img, {}, &st);
    const double differ = voronoiDifference(img);
    if (radius == 0 && differ != 0)
        fail("the indexed unbounded Voronoi differs from nearestCellsBruteForce at " +
             std::to_string(differ * 100) + "% of the pixels");
    fullFrames(state, s);
    state.counters["radius"] = radius;
    state.counters["cells"] = kVoronoiWorms;
    state.counters["differ"] = differ;
    state.counters["tests_per_pixel"] = double(st.tests) / (double(kW) * kH);
}

void BM_Shards(benchmark::State& state)
{
    const int ring = int(state.range(0));
    const bool spread = state.range(1) != 0;
    Subject& s = shards(ring, spread);
    fullFrames(state, s);
    state.counters["ring"] = ring;
    state.counters["spread"] = spread;
    state.counters["lines"] = kLines;
}

void BM_Mosaic(benchmark::State& state)
{
    Subject& s = mosaic();
    fullFrames(state, s);
    const draw::DrawList d = s.style->frame(s.at(s.step));
    state.counters["tiles"] = double(std::get<draw::PolygonLayer>(d.layers.at(0)).polygons.size());
}

void BM_Tiles(benchmark::State& state)
{
    const double depth = state.range(0) / 10.0;
    Subject& s = tiles(depth);
    fullFrames(state, s);
    state.counters["depth"] = depth;
}

/// Issue 11: a style on a cutting plane (0: the time plane at T, advancing as in fullFrames;
/// 1: the oblique plane of normal (1, 0, 1) through the cube's centre, fitted to the cube;
/// 2: the x-t plane at y = 240), frame(plane, T) + draw at 640x480. The still planes are
/// drawn again each iteration: the frames they read are read again (loads_per_frame).
void planeFrames(benchmark::State& state, Subject& s, int kind)
{
    volume::CubeInfo info;
    info.width = kW;
    info.height = kH;
    info.depth = s.depth;
    auto planeAt = [&](double T) {
        if (kind == 1)
            return volume::resolvePlane(volume::PlaneSpec::pointNormal({(kW - 1) / 2.0, (kH - 1) / 2.0, (s.depth - 1) / 2.0}, {1, 0, 1}),
                                        info, kW, kH);
        if (kind == 2) return volume::resolvePlane(volume::PlaneSpec::xt(kH / 2.0), info, kW, kH);
        return volume::resolvePlane(volume::PlaneSpec::time(T), info, kW, kH);
    };
    render::Rasteriser r;
    Image img;
    draw::DrawList d;
    s.style->frame(planeAt(s.at(s.step)), s.at(s.step), d);
    r.draw(d, img);
    const std::int64_t loads0 = s.video ? s.video->loads : 0;
    const auto start = Clock::now();
    for (auto _ : state) {
        const double T = s.at(++s.step);
        s.style->frame(planeAt(T), T, d);
        r.draw(d, img);
        benchmark::DoNotOptimize(img.data.data());
        benchmark::ClobberMemory();
    }
    const double secs = std::chrono::duration<double>(Clock::now() - start).count();
    const double n = double(state.iterations());
    state.counters["fps"] = n / secs;
    state.counters["plane"] = kind;
    if (s.video) state.counters["loads_per_frame"] = double(s.video->loads - loads0) / n;
}

void BM_ShardsPlane(benchmark::State& state) { planeFrames(state, shards(8, false), int(state.range(0))); }
void BM_MosaicPlane(benchmark::State& state) { planeFrames(state, mosaic(), int(state.range(0))); }
void BM_TilesPlane(benchmark::State& state) { planeFrames(state, tiles(kKdDepth), int(state.range(0))); }
void BM_PaintPlane(benchmark::State& state) { planeFrames(state, paint(20000), int(state.range(0))); }
void BM_VoronoiPlane(benchmark::State& state) { planeFrames(state, voronoi(0), int(state.range(0))); }

/// The two halves of a frame apart, for the targets' subjects.
struct Split {
    std::string name;
    std::function<Subject&()> subject;
};

const std::vector<Split>& splits()
{
    static const std::vector<Split> s = {
        {"paint_20000", []() -> Subject& { return paint(20000); }},
        {"paint_60000", []() -> Subject& { return paint(60000); }},
        {"voronoi_2000", []() -> Subject& { return voronoi(0); }},
        {"shards_ring8", []() -> Subject& { return shards(8, false); }},
        {"mosaic", []() -> Subject& { return mosaic(); }},
        {"tiles_depth8", []() -> Subject& { return tiles(kKdDepth); }},
    };
    return s;
}

/// style.frame(T, list) alone (one list reused), T advancing as in a full frame.
void BM_FrameOnly(benchmark::State& state, int which)
{
    Subject& s = splits()[which].subject();
    draw::DrawList d;
    s.style->frame(s.at(s.step), d);
    for (auto _ : state) {
        s.next(d);
        benchmark::DoNotOptimize(d.layers.data());
    }
}

/// Rasteriser::draw alone, cycling through the lists of kDrawLists frames made before timing.
void BM_DrawOnly(benchmark::State& state, int which)
{
    Subject& s = splits()[which].subject();
    std::vector<draw::DrawList> lists;
    for (int k = 0; k < kDrawLists; ++k) lists.push_back(s.style->frame(double(k * (s.depth - 1) / kDrawLists)));
    render::Rasteriser r;
    Image img;
    int i = 0;
    const auto start = Clock::now();
    for (auto _ : state) {
        r.draw(lists[i++ % kDrawLists], img);
        benchmark::DoNotOptimize(img.data.data());
        benchmark::ClobberMemory();
    }
    const double secs = std::chrono::duration<double>(Clock::now() - start).count();
    printImageHash("draw of " + splits()[which].name, img);
    state.counters["floor_pct"] = secs > 0 ? 100 * floorSeconds() * double(state.iterations()) / secs : 0;
}

/// What a stroke's pixels cost: DrawOnly of the 20,000-stroke lists as drawn (0), without the
/// modulation texture (1), and as solid rectangles, neither mask nor modulation (2).
void BM_PaintDraw(benchmark::State& state)
{
    const int variant = int(state.range(0));
    Subject& s = paint(20000);
    std::vector<draw::DrawList> lists;
    for (int k = 0; k < kDrawLists; ++k) {
        lists.push_back(s.style->frame(double(k * (s.depth - 1) / kDrawLists)));
        for (auto& sp : std::get<draw::SpriteLayer>(lists.back().layers.at(0)).sprites) {
            if (variant >= 1) sp.modulate = {};
            if (variant >= 2) sp.mask = -1;
        }
    }
    render::Rasteriser r;
    Image img;
    int i = 0;
    for (auto _ : state) {
        r.draw(lists[i++ % kDrawLists], img);
        benchmark::DoNotOptimize(img.data.data());
        benchmark::ClobberMemory();
    }
    state.counters["variant"] = variant;
}

/// The fixed cost of any frame: an empty 640x480 list (background fill, copy into the image).
void BM_DrawEmpty(benchmark::State& state)
{
    draw::DrawList d;
    d.width = kW;
    d.height = kH;
    render::Rasteriser r;
    Image img;
    for (auto _ : state) {
        r.draw(d, img);
        benchmark::DoNotOptimize(img.data.data());
        benchmark::ClobberMemory();
    }
}

/// Mean opacity of the built-in brush masks (the paint each stroke's footprint lays down).
double brushCoverage()
{
    double sum = 0;
    std::size_t n = 0;
    for (const auto& b : draw::builtinBrushes())
        for (float v : b->data) sum += v, ++n;
    return n ? sum / double(n) : 0;
}

std::string fixed(double v, int digits)
{
    char s[32];
    std::snprintf(s, sizeof s, "%.*f", digits, v);
    return s;
}

} // namespace
} // namespace cubist::bench

int main(int argc, char** argv)
{
    using namespace cubist::bench;
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;

    const std::string frame = std::to_string(kW) + "x" + std::to_string(kH);
    benchmark::AddCustomContext("frame", frame);
    benchmark::AddCustomContext("worms", std::to_string(kFrames) + " frames, tracks x, y, r, g, b, orientation");
    benchmark::AddCustomContext("stroke", fixed(kStrokeLength, 0) + "x" + fixed(kStrokeWidth, 0));
    benchmark::AddCustomContext("brush_coverage", fixed(brushCoverage(), 3));
    benchmark::AddCustomContext("video_cube", frame + "x" + std::to_string(kFrames));
    benchmark::AddCustomContext("kd_cube", frame + "x" + std::to_string(kKdFrames));
    benchmark::AddCustomContext("voronoi_check_t", fixed(kVoronoiCheckT, 0));
    benchmark::AddCustomContext("tbb_threads", std::to_string(tbb::info::default_concurrency()));

    auto reg = [](const std::string& name, auto fn) {
        return benchmark::RegisterBenchmark(name.c_str(), fn)->UseRealTime()->Unit(benchmark::kMillisecond);
    };
    // CUBIST_BENCH_ITERATIONS=n: the paint and draw benchmarks run exactly n iterations, so
    // that two instruction counts (callgrind) differ by the frames alone
    const char* iterEnv = std::getenv("CUBIST_BENCH_ITERATIONS");
    const long fixedIters = iterEnv ? std::atol(iterEnv) : 0;
    auto paintReg = [&](const std::string& name, auto fn) {
        auto* b = reg(name, fn);
        if (fixedIters > 0) b->Iterations(fixedIters);
        return b;
    };
    for (int n : {5000, 10000, 20000, 40000, 60000}) paintReg("Paint", BM_Paint)->Arg(n);
    for (int r : {4, 8, 16, 32, 0}) reg("Voronoi", BM_Voronoi)->Arg(r);
    for (int n : {0, 2, 8, 16})
        for (int spread : {0, 1})
            if (n > 0 || !spread) reg("Shards", BM_Shards)->Args({n, spread}); // N 0 has no jitter
    reg("Mosaic", BM_Mosaic);
    for (int d10 : {20, 40, 60, 75, 80}) reg("Tiles", BM_Tiles)->Arg(d10);
    for (int k : {0, 1, 2}) { // issue 11: time plane, oblique (1, 0, 1), x-t
        reg("ShardsPlane", BM_ShardsPlane)->Arg(k);
        reg("MosaicPlane", BM_MosaicPlane)->Arg(k);
        reg("TilesPlane", BM_TilesPlane)->Arg(k);
        reg("PaintPlane", BM_PaintPlane)->Arg(k);
        paintReg("VoronoiPlane", BM_VoronoiPlane)->Arg(k); // CUBIST_BENCH_ITERATIONS too (callgrind)
    }
    for (std::size_t k = 0; k < splits().size(); ++k) {
        paintReg("FrameOnly/" + splits()[k].name, [k](benchmark::State& s) { BM_FrameOnly(s, int(k)); });
        paintReg("DrawOnly/" + splits()[k].name, [k](benchmark::State& s) { BM_DrawOnly(s, int(k)); });
    }
    for (int v : {0, 1, 2}) paintReg("PaintDraw", BM_PaintDraw)->Arg(v);
    paintReg("DrawOnly/empty", BM_DrawEmpty);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
