// The analysis module's costs and what its knobs buy:
//  - Fields/*: importance plus orientation in one sweep (the issue: at most 10 s for a
//    640x480x300 video; the paper needed about 20 minutes) and each alone, on the synthetic
//    colour cube. Every iteration starts from a cube holding only the colour grid (shared,
//    read-only), so the grids an earlier iteration added are neither reused nor replaced.
//  - Sat/<coarsen>: SummedAreaTable::build of that importance at coarsen 1 (the issue: at most
//    2 s), 2, 4 and 8, its memory, and what coarse cells cost: relative box-integral error
//    against the full-resolution table on random kd-tree-sized boxes, and the error in voxels
//    of the kd-tree's importance-balancing cut (bisection on boxSum).
//  - Flow/*: computeFlow per frame pair on a short cube against OpenCV's DISOpticalFlow::calc
//    (same preset) and calcOpticalFlowFarneback (same parameters as modules/analysis/src/
//    flow.cpp) on the same 8-bit grey frames; the setup checks that both see the same frames.
//  - Scale/<spatialSigma>: importance plus orientation at spatialSigma 1, 2, 4 on a shorter
//    cube, with the effect of the scale on analytic fields (a rotated grating's orientation
//    error, clean and noisy; a moving edge's importance concentration).
// Every timed run starts as a fresh process would (the previous run's results freed and the
// heap trimmed, see freshStart) and reports the minor page faults it took; the setup measures
// what one costs here, since in a virtual machine first touches can cost as much as the work.
#include "common/bench_env.h"
#include "common/synthetic_video.h"
#include "detail/grid_builder.h"

#include <cubist/analysis/fields.h>
#include <cubist/analysis/flow.h>
#include <cubist/analysis/sat.h>
#include <cubist/core/srgb.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <benchmark/benchmark.h>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <malloc.h>
#include <map>
#include <memory>
#include <opencv2/core/utility.hpp>
#include <opencv2/video/tracking.hpp>
#include <optional>
#include <random>
#include <sys/mman.h>
#include <sys/resource.h>
#include <tbb/info.h>
#include <vector>

namespace cubist::bench {
namespace {

using analysis::FieldOptions;
using analysis::SatOptions;
using analysis::SummedAreaTable;

/// Frames of the flow cube and of the smoothing-scale cube (fewer when CUBIST_BENCH_FRAMES is
/// smaller).
constexpr int kFlowFrames = 20;
constexpr int kScaleFrames = 60;
/// The kd-tree's slab: [t - 7, t + 8), +-0.25 s at 30 fps (paper section 3.2).
constexpr int kSlabBefore = 7, kSlabAfter = 8;
constexpr int kRandomBoxes = 4000;
constexpr int kCellCuts = 2000;
/// A kd-tree cell of depth 8 over a 640x480 frame (four splits each in x and y) in one slab.
constexpr int kCellW = 40, kCellH = 30;
constexpr int kCoarsenings[] = {1, 2, 4, 8};
constexpr double kScales[] = {1, 2, 4};

struct SatAccuracy {
    double medianRel = 0, maxRel = 0;       ///< random boxes
    double slabCutMean = 0, slabCutMax = 0; ///< x cut of the whole slab, voxels
    double cellCutMean = 0, cellCutMax = 0; ///< x cut of a 40x30 cell of the slab, voxels
    int slabCuts = 0;
};

struct ScaleEffect {
    double cleanMax = 0, cleanMean = 0; ///< grating orientation error, degrees
    double noisyMax = 0, noisyMean = 0;
    double edgeWithin3 = 0; ///< fraction of the moving edge's importance within 3 voxels
    double edge90 = 0;      ///< half-width (voxels) holding 90% of it
};

struct Setup {
    volume::Cube cube;       ///< the full-size colour cube
    volume::Cube importance; ///< the same colour grid plus "importance" (default options)
    SummedAreaTable fullSat; ///< the reference for the coarse tables
    volume::Cube flowCube;
    std::vector<cv::Mat> grey; ///< the flow cube's frames as computeFlow sees them
    volume::Cube scaleCube;
    std::map<double, ScaleEffect> scaleEffects;
};
Setup* gSetup = nullptr;

/// A cube holding only `src`'s colour grid (shared: the analysis only reads it) under a grid
/// list of its own, so what a computation adds goes away with it.
volume::Cube colourOnly(const volume::Cube& src)
{
    volume::Cube c;
    c.info = src.info;
    volume::setGrid(c, volume::findGrid(src, volume::kColorField));
    return c;
}

/// A grey video (all three channels f) in "color", as the tests' fixture builds one.
volume::Cube greyVideo(int W, int H, int D, const std::function<double(int, int, int)>& f)
{
    volume::Cube cube;
    auto& info = cube.info;
    info.kind = "video";
    info.width = W;
    info.height = H;
    info.depth = info.sourceFrames = D;
    info.fps = 24;
    info.colorSpace = "linear-srgb";
    info.source = "analytic";
    volume::detail::SlabBuilder b(W, H, 3, volume::kColorField, info.source);
    std::vector<float> s(std::size_t(W) * H * 3);
    for (int z = 0; z < D; ++z) {
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const float v = float(f(x, y, z));
                for (int c = 0; c < 3; ++c) s[(std::size_t(y) * W + x) * 3 + c] = v;
            }
        b.addSlice(s.data());
    }
    auto g = b.finish();
    g->setTransform(volume::cubeTransform(info));
    volume::setGrid(cube, g);
    return cube;
}

std::vector<float> frameOf(const volume::Cube& c, const std::string& field, int t)
{
    std::vector<float> v;
    volume::readFrame(c, field, t, v);
    return v;
}

/// Uniform in [-1, 1) from a pixel and frame.
double hashNoise(int x, int y, int t)
{
    std::uint32_t h = std::uint32_t(x) * 0x9e3779b1u ^ std::uint32_t(y) * 0x85ebca77u ^
                      std::uint32_t(t) * 0xc2b2ae3du;
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return double(h >> 8) * (2.0 / 16777216.0) - 1.0;
}

/// Frees what the previous iteration left and hands the heap's free pages back to the kernel
/// (malloc_trim), so that every iteration starts as a fresh process would: what it allocates
/// is first touched, and faulted in, inside the timing. (Without it an iteration that follows
/// a large one reuses the heap's pages, and the order of the interleaved runs sets the time.)
template <typename T>
void freshStart(std::optional<T>& previous)
{
    previous.reset();
    malloc_trim(0);
}

/// Minor page faults of this process so far (first touches of fresh memory: on a VM they can
/// cost as much as the work, so each timed section reports how many it took).
std::int64_t minorFaults()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_minflt;
}

/// What one first touch of a fresh 4 KiB page costs this process here: the fastest of three
/// fresh 128 MiB mappings written once. Page faults are cheap on bare metal and can be dear
/// in a virtual machine; the tables use this to say how much of a time they are.
double secondsPerFault()
{
    const std::size_t bytes = std::size_t(128) << 20;
    double best = 1e9;
    for (int i = 0; i < 3; ++i) {
        void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (p == MAP_FAILED) fail("cannot map 128 MiB to time page faults");
        const std::int64_t f0 = minorFaults();
        const auto t0 = std::chrono::steady_clock::now();
        std::memset(p, 1, bytes);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const std::int64_t faults = minorFaults() - f0;
        munmap(p, bytes);
        if (faults > 0) best = std::min(best, s / double(faults));
    }
    if (best >= 1e9) fail("writing fresh memory caused no page faults");
    return best;
}

double median(std::vector<double> v)
{
    if (v.empty()) return 0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
}

// --- Fields ----------------------------------------------------------------------------------

enum class Which { Both, Importance, Orientation };

void BM_Fields(benchmark::State& state, Which which)
{
    std::optional<volume::Cube> work;
    std::int64_t faults = 0;
    for (auto _ : state) {
        state.PauseTiming();
        freshStart(work); // outside the timing
        work.emplace(colourOnly(gSetup->cube));
        state.ResumeTiming();
        const std::int64_t f0 = minorFaults();
        switch (which) {
        case Which::Both: analysis::computeImportanceAndOrientation(*work); break;
        case Which::Importance: analysis::computeImportance(*work); break;
        case Which::Orientation: analysis::computeOrientation(*work); break;
        }
        faults += minorFaults() - f0;
    }
    const std::size_t expected = which == Which::Both ? 4 : which == Which::Importance ? 2 : 3;
    if (work->grids()->grids.size() != expected)
        fail("the fields computation added " + std::to_string(work->grids()->grids.size() - 1) +
             " grids, expected " + std::to_string(expected - 1));
    work.reset();
    state.counters["frames"] = gSetup->cube.info.depth;
    state.counters["page_faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
}

// --- Summed-area table -------------------------------------------------------------------------

/// The x in [x0, x1] where the importance of [x0, x) x [y0, y1) x [t0, t1) is half that of
/// the whole box: bisection on boxSum, to 1e-6 voxel (the prefix is monotone: importance >= 0).
double balancedCut(const SummedAreaTable& s, double x0, double x1, double y0, double y1, double t0,
                   double t1)
{
    const double half = 0.5 * s.boxSum(x0, y0, t0, x1, y1, t1);
    double lo = x0, hi = x1;
    while (hi - lo > 1e-6) {
        const double mid = 0.5 * (lo + hi);
        (s.boxSum(x0, y0, t0, mid, y1, t1) < half ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
}

SatAccuracy measureSat(const SummedAreaTable& coarse, const SummedAreaTable& full)
{
    SatAccuracy a;
    const int W = full.width(), H = full.height(), D = full.depth();
    std::mt19937_64 rng(20020721);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    // Boxes of a kd-tree over slabs: sides from 1/32 of the frame to all of it (log-uniform),
    // one slab deep, at random fractional positions.
    std::vector<double> rel;
    rel.reserve(kRandomBoxes);
    const int slab = std::min(D, kSlabBefore + kSlabAfter);
    for (int i = 0; i < kRandomBoxes; ++i) {
        const double bw = W * std::exp2(-5.0 * u(rng)), bh = H * std::exp2(-5.0 * u(rng));
        const double x0 = u(rng) * (W - bw), y0 = u(rng) * (H - bh), t0 = u(rng) * (D - slab);
        const double f = full.boxSum(x0, y0, t0, x0 + bw, y0 + bh, t0 + slab);
        const double c = coarse.boxSum(x0, y0, t0, x0 + bw, y0 + bh, t0 + slab);
        if (f > 0) rel.push_back(std::fabs(c - f) / f);
    }
    if (rel.size() < kRandomBoxes / 2) fail("the importance is zero in most random boxes");
    a.medianRel = median(rel);
    a.maxRel = *std::max_element(rel.begin(), rel.end());
    // The kd-tree's first cut: for every frame t, the slab [t-7, t+8) (clipped) over all y.
    double sum = 0;
    for (int t = 0; t < D; ++t) {
        const double t0 = std::max(0, t - kSlabBefore), t1 = std::min(D, t + kSlabAfter);
        const double d = std::fabs(balancedCut(coarse, 0, W, 0, H, t0, t1) - balancedCut(full, 0, W, 0, H, t0, t1));
        sum += d;
        a.slabCutMax = std::max(a.slabCutMax, d);
        ++a.slabCuts;
    }
    a.slabCutMean = sum / a.slabCuts;
    // A cut deep in the tree: a 40x30 cell of a slab at a random position.
    sum = 0;
    for (int i = 0; i < kCellCuts; ++i) {
        const double x0 = u(rng) * (W - kCellW), y0 = u(rng) * (H - kCellH), t0 = u(rng) * (D - slab);
        const double d = std::fabs(balancedCut(coarse, x0, x0 + kCellW, y0, y0 + kCellH, t0, t0 + slab) -
                                   balancedCut(full, x0, x0 + kCellW, y0, y0 + kCellH, t0, t0 + slab));
        sum += d;
        a.cellCutMax = std::max(a.cellCutMax, d);
    }
    a.cellCutMean = sum / kCellCuts;
    return a;
}

void BM_Sat(benchmark::State& state, int coarsen)
{
    SatOptions o;
    o.coarsen = coarsen;
    std::optional<SummedAreaTable> table;
    std::int64_t faults = 0;
    for (auto _ : state) {
        state.PauseTiming();
        freshStart(table);
        state.ResumeTiming();
        const std::int64_t f0 = minorFaults();
        table.emplace(SummedAreaTable::build(gSetup->importance, analysis::kImportanceField, o));
        faults += minorFaults() - f0;
    }
    state.counters["page_faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
    const SatAccuracy a = measureSat(*table, gSetup->fullSat);
    state.counters["coarsen"] = coarsen;
    state.counters["memory_MB"] = double(table->memoryBytes()) / 1e6;
    state.counters["rel_err_median"] = a.medianRel;
    state.counters["rel_err_max"] = a.maxRel;
    state.counters["slab_cut_mean"] = a.slabCutMean;
    state.counters["slab_cut_max"] = a.slabCutMax;
    state.counters["slab_cuts"] = a.slabCuts;
    state.counters["cell_cut_mean"] = a.cellCutMean;
    state.counters["cell_cut_max"] = a.cellCutMax;
    state.counters["frames"] = table->depth();
}

// --- Optical flow --------------------------------------------------------------------------

/// Frame k as computeFlow sees it: the sRGB-encoded Rec.709 luma of linear RGB, 8-bit.
cv::Mat greyFrame(const volume::Cube& c, int k)
{
    const auto rgb = frameOf(c, volume::kColorField, k);
    cv::Mat g(c.info.height, c.info.width, CV_8UC1);
    for (int y = 0; y < g.rows; ++y)
        for (int x = 0; x < g.cols; ++x) {
            const float* p = &rgb[(std::size_t(y) * g.cols + x) * 3];
            g.at<std::uint8_t>(y, x) = std::uint8_t(encodeSrgb(0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2], 8));
        }
    return g;
}

void opencvFlow(analysis::FlowMethod m, const cv::Mat& a, const cv::Mat& b, cv::Mat& flow,
                cv::Ptr<cv::DISOpticalFlow>& dis)
{
    if (m == analysis::FlowMethod::Dis)
        dis->calc(a, b, flow);
    else
        cv::calcOpticalFlowFarneback(a, b, flow, 0.5, 3, 15, 3, 5, 1.2, 0);
}

/// Fails unless computeFlow's flow of frame 0 is OpenCV's on our grey frames 0 and 1: the
/// peer then does the same work on the same input.
void checkSameFlow(const Setup& s)
{
    for (auto m : {analysis::FlowMethod::Dis, analysis::FlowMethod::Farneback}) {
        volume::Cube two;
        two.info = s.flowCube.info;
        two.info.depth = 2;
        volume::setGrid(two, volume::findGrid(s.flowCube, volume::kColorField));
        analysis::FlowOptions o;
        o.method = m;
        analysis::computeFlow(two, o);
        const auto mine = frameOf(two, analysis::kFlowField, 0);
        cv::Mat flow;
        auto dis = cv::DISOpticalFlow::create(o.disPreset);
        opencvFlow(m, s.grey[0], s.grey[1], flow, dis);
        double worst = 0, moving = 0;
        for (int y = 0; y < flow.rows; ++y)
            for (int x = 0; x < flow.cols; ++x) {
                const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
                const float* p = &mine[(std::size_t(y) * flow.cols + x) * 3];
                worst = std::max({worst, double(std::fabs(p[0] - f[0])), double(std::fabs(p[1] - f[1]))});
                moving += std::hypot(f[0], f[1]) > 0.5;
            }
        if (worst > 1e-3)
            fail(std::string("computeFlow (") + analysis::toString(m) + ") and OpenCV on the same grey frames differ by " +
                 std::to_string(worst) + " px: they are not given the same frames or parameters");
        if (moving < 100) fail(std::string(analysis::toString(m)) + " finds no motion between frames 0 and 1");
    }
}

void BM_FlowCubist(benchmark::State& state, analysis::FlowMethod m)
{
    analysis::FlowOptions o;
    o.method = m;
    std::optional<volume::Cube> work;
    std::int64_t faults = 0;
    for (auto _ : state) {
        state.PauseTiming();
        freshStart(work);
        work.emplace(colourOnly(gSetup->flowCube));
        state.ResumeTiming();
        const std::int64_t f0 = minorFaults();
        analysis::computeFlow(*work, o);
        faults += minorFaults() - f0;
    }
    work.reset();
    state.counters["page_faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
    state.counters["pairs"] = gSetup->flowCube.info.depth - 1;
}

void BM_FlowOpenCv(benchmark::State& state, analysis::FlowMethod m)
{
    const auto& g = gSetup->grey;
    cv::Mat flow;
    for (auto _ : state) {
        auto dis = cv::DISOpticalFlow::create(analysis::FlowOptions{}.disPreset);
        for (std::size_t k = 0; k + 1 < g.size(); ++k) {
            opencvFlow(m, g[k], g[k + 1], flow, dis);
            benchmark::DoNotOptimize(flow.data);
        }
    }
    state.counters["pairs"] = double(g.size() - 1);
}

// --- Smoothing scales ------------------------------------------------------------------------

double angleErrorDeg(double a, double b) // orientations are defined modulo 180 degrees
{
    const double d = std::fmod(std::fabs(a - b), M_PI);
    return std::min(d, M_PI - d) * 180 / M_PI;
}

FieldOptions scaleOptions(double spatialSigma)
{
    FieldOptions o;
    o.derivativeSigma = 1;
    o.spatialSigma = spatialSigma;
    o.temporalSigma = 1;
    return o;
}

constexpr int kGratingSize = 192, kGratingMargin = 32;
constexpr double kGratingPeriod = 9, kGratingNoise = 0.2;
constexpr double kGratingAngles[] = {0, 17, 45, 71, 90, 133, 165};
constexpr int kEdgeW = 128, kEdgeH = 16, kEdgeD = 16, kEdgeX0 = 32, kEdgeSpeed = 2;
constexpr double kEdgeBand = 3;

/// Orientation error on the grating 0.5 + 0.4 sin(2 pi (x cos a + y sin a) / 9) (+ uniform
/// noise of +-0.2 per pixel and frame when noisy) at the middle of three frames, over the
/// interior pixels (32 from each side): max and mean over all angles and pixels.
void gratingError(const FieldOptions& o, bool noisy, double& worst, double& mean)
{
    worst = 0;
    double sum = 0;
    std::int64_t n = 0;
    for (double deg : kGratingAngles) {
        const double a = deg * M_PI / 180;
        auto c = greyVideo(kGratingSize, kGratingSize, 3, [&](int x, int y, int t) {
            const double v = 0.5 + 0.4 * std::sin(2 * M_PI * (x * std::cos(a) + y * std::sin(a)) / kGratingPeriod);
            return noisy ? v + kGratingNoise * hashNoise(x, y, t) : v;
        });
        analysis::computeImportanceAndOrientation(c, o);
        const auto ang = frameOf(c, analysis::kOrientationField, 1);
        for (int y = kGratingMargin; y < kGratingSize - kGratingMargin; ++y)
            for (int x = kGratingMargin; x < kGratingSize - kGratingMargin; ++x) {
                const double e = angleErrorDeg(ang[std::size_t(y) * kGratingSize + x], a + M_PI / 2);
                worst = std::max(worst, e);
                sum += e;
                ++n;
            }
    }
    mean = sum / double(n);
}

/// A vertical edge at x = 32 + 2t (0.1 left, 0.9 right) in a 128x16x16 video: the fraction of
/// the importance of frames 2..13 within 3 voxels of the edge, and the band half-width that
/// holds 90% of it.
void edgeConcentration(const FieldOptions& o, double& within, double& band90)
{
    auto c = greyVideo(kEdgeW, kEdgeH, kEdgeD, [](int x, int, int t) { return x >= kEdgeX0 + kEdgeSpeed * t ? 0.9 : 0.1; });
    analysis::computeImportanceAndOrientation(c, o);
    std::vector<std::pair<double, double>> byDistance; // (|x - edge|, importance)
    double total = 0, near = 0;
    for (int t = 2; t < kEdgeD - 2; ++t) {
        const auto f = frameOf(c, analysis::kImportanceField, t);
        const double e = kEdgeX0 + kEdgeSpeed * t - 0.5;
        for (int y = 0; y < kEdgeH; ++y)
            for (int x = 0; x < kEdgeW; ++x) {
                const double v = f[std::size_t(y) * kEdgeW + x], d = std::fabs(x - e);
                total += v;
                if (d <= kEdgeBand) near += v;
                byDistance.emplace_back(d, v);
            }
    }
    if (!(total > 0)) fail("the moving edge has no importance");
    within = near / total;
    std::sort(byDistance.begin(), byDistance.end());
    double acc = 0;
    band90 = byDistance.back().first;
    for (const auto& [d, v] : byDistance)
        if ((acc += v) >= 0.9 * total) {
            band90 = d;
            break;
        }
}

void BM_Scale(benchmark::State& state, double spatialSigma)
{
    const FieldOptions o = scaleOptions(spatialSigma);
    std::optional<volume::Cube> work;
    std::int64_t faults = 0;
    for (auto _ : state) {
        state.PauseTiming();
        freshStart(work);
        work.emplace(colourOnly(gSetup->scaleCube));
        state.ResumeTiming();
        const std::int64_t f0 = minorFaults();
        analysis::computeImportanceAndOrientation(*work, o);
        faults += minorFaults() - f0;
    }
    work.reset();
    state.counters["page_faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
    const ScaleEffect& e = gSetup->scaleEffects.at(spatialSigma);
    state.counters["spatial_sigma"] = spatialSigma;
    state.counters["frames"] = gSetup->scaleCube.info.depth;
    state.counters["grating_max_deg"] = e.cleanMax;
    state.counters["grating_mean_deg"] = e.cleanMean;
    state.counters["noisy_max_deg"] = e.noisyMax;
    state.counters["noisy_mean_deg"] = e.noisyMean;
    state.counters["edge_within_3"] = e.edgeWithin3;
    state.counters["edge_band_90"] = e.edge90;
}

std::string dims(const volume::Cube& c)
{
    return std::to_string(c.info.width) + "x" + std::to_string(c.info.height) + "x" + std::to_string(c.info.depth);
}

} // namespace
} // namespace cubist::bench

int main(int argc, char** argv)
{
    using namespace cubist;
    using namespace cubist::bench;
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;

    const int w = kFrameWidth, h = kFrameHeight, n = benchFrames();
    Setup setup;
    gSetup = &setup;
    setup.cube = syntheticColorCube(w, h, n);
    if (setup.cube.info.voxelCount() != std::int64_t(w) * h * n) fail("the colour cube is not " + dims(setup.cube));

    // Importance once (default options) for the tables, and the full-resolution reference.
    setup.importance = colourOnly(setup.cube);
    analysis::computeImportance(setup.importance);
    setup.fullSat = SummedAreaTable::build(setup.importance, analysis::kImportanceField);
    if (!(setup.fullSat.total() > 0)) fail("the importance of the synthetic cube is zero");

    // The flow cube: the first frames of the same clip, and their grey frames.
    setup.flowCube = syntheticColorCube(w, h, std::min(kFlowFrames, n));
    for (int k = 0; k < setup.flowCube.info.depth; ++k) setup.grey.push_back(greyFrame(setup.flowCube, k));
    checkSameFlow(setup);

    setup.scaleCube = syntheticColorCube(w, h, std::min(kScaleFrames, n));
    for (double s : kScales) {
        ScaleEffect e;
        const FieldOptions o = scaleOptions(s);
        gratingError(o, false, e.cleanMax, e.cleanMean);
        gratingError(o, true, e.noisyMax, e.noisyMean);
        edgeConcentration(o, e.edgeWithin3, e.edge90);
        setup.scaleEffects[s] = e;
    }

    char perFault[32];
    std::snprintf(perFault, sizeof perFault, "%.3e", secondsPerFault());
    benchmark::AddCustomContext("seconds_per_page_fault", perFault);
    benchmark::AddCustomContext("cube", dims(setup.cube));
    benchmark::AddCustomContext("flow_cube", dims(setup.flowCube));
    benchmark::AddCustomContext("scale_cube", dims(setup.scaleCube));
    benchmark::AddCustomContext("tbb_threads", std::to_string(tbb::info::default_concurrency()));
    benchmark::AddCustomContext("opencv_threads", std::to_string(cv::getNumThreads()));
    benchmark::AddCustomContext("opencv_version", CV_VERSION);
    const FieldOptions d;
    benchmark::AddCustomContext("field_options", "derivativeSigma " + std::to_string(d.derivativeSigma).substr(0, 3) +
                                                     ", spatialSigma " + std::to_string(d.spatialSigma).substr(0, 3) +
                                                     ", temporalSigma " + std::to_string(d.temporalSigma).substr(0, 3));
    benchmark::AddCustomContext("dis_preset", std::to_string(analysis::FlowOptions{}.disPreset));
    benchmark::AddCustomContext("random_boxes", std::to_string(kRandomBoxes));
    benchmark::AddCustomContext("cell_cuts", std::to_string(kCellCuts));
    benchmark::AddCustomContext("cell", std::to_string(kCellW) + "x" + std::to_string(kCellH));
    benchmark::AddCustomContext("slab", "[t-" + std::to_string(kSlabBefore) + ", t+" + std::to_string(kSlabAfter) + ")");

    auto reg = [](const std::string& name, auto fn, auto arg) {
        return benchmark::RegisterBenchmark(name.c_str(), fn, arg)->UseRealTime()->Unit(benchmark::kMillisecond);
    };
    reg("Fields/importance+orientation", BM_Fields, Which::Both)->Iterations(1);
    reg("Fields/importance", BM_Fields, Which::Importance)->Iterations(1);
    reg("Fields/orientation", BM_Fields, Which::Orientation)->Iterations(1);
    for (int f : kCoarsenings) reg("Sat/" + std::to_string(f), BM_Sat, f)->Iterations(1);
    using analysis::FlowMethod;
    reg("Flow/cubist_dis", BM_FlowCubist, FlowMethod::Dis)->Iterations(1);
    reg("Flow/opencv_dis", BM_FlowOpenCv, FlowMethod::Dis)->Iterations(1);
    reg("Flow/cubist_farneback", BM_FlowCubist, FlowMethod::Farneback)->Iterations(1);
    reg("Flow/opencv_farneback", BM_FlowOpenCv, FlowMethod::Farneback)->Iterations(1);
    for (double s : kScales) reg("Scale/" + std::to_string(int(s)), BM_Scale, s)->Iterations(1);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    gSetup = nullptr;
    return 0;
}
