// The analysis module's costs and what its knobs buy:
//  - Fields/*: importance plus orientation in one sweep (the issue: at most 10 s for a
//    640x480x300 video; the paper needed about 20 minutes) and each alone, on the synthetic
//    colour cube. Every iteration starts from a cube holding only the colour grid (shared,
//    read-only), so the grids an earlier iteration added are neither reused nor replaced.
//    Fields/warm/importance+orientation: the same sweep given a FieldLeafStock holding the
//    sweep before's leaves (repeated sweeps' steady state; not the target's one-shot figure).
//  - Sat/<coarsen>: SummedAreaTable::build of that importance at coarsen 1 (the issue: at most
//    2 s), 2, 4 and 8, its memory, and what coarse cells cost: relative box-integral error
//    against the full-resolution table on random kd-tree-sized boxes, and the error in voxels
//    of the kd-tree's importance-balancing cut (bisection on boxSum).
//  - Flow/*: computeFlow per frame pair on a short cube against OpenCV's DISOpticalFlow::calc
//    (same preset) and calcOpticalFlowFarneback (same parameters as modules/analysis/src/
//    flow.cpp) on the same 8-bit grey frames; the setup checks that both see the same frames.
//    Flow/*_change: the default, DIS times its change confidence, against the same method in
//    OpenCV calls on the same grey frames (absdiff, boxFilter, the Laplacian noise estimate
//    through filter2D and integral); the setup checks that the two flows are equal.
//  - FlowTrade/<method>/<confidence>: each flow method and confidence on the generated clip
//    with known flow (tests/support/static_clip.h, 640x480x20): time per pair, mean |flow| on
//    its static background (the issue's mask and the true one), the error on the moving disc,
//    and the EPE on Sintel alley_1 (../shared/data/flow, when present); for DIS also the
//    peer's EPE, OpenCV's DIS at that preset on OpenCV's own grey of the PNGs.
//  - Fields/importance+orientation+flow: what `cubist analyze --fields all` computes (the
//    issue's 10 s for 640x480x300).
//  - Scale/<spatialSigma>: importance plus orientation at spatialSigma 1, 2, 4 on a shorter
//    cube, with the effect of the scale on analytic fields (a rotated grating's orientation
//    error, clean and noisy; a moving edge's importance concentration).
// Every timed run starts as a fresh process would (the previous run's results freed and the
// heap trimmed, see freshStart) and reports the minor page faults it took; the setup measures
// what one costs here, since in a virtual machine first touches can cost as much as the work.
#include "common/bench_env.h"
#include "common/synthetic_video.h"
#include "detail/grid_builder.h"
#include "static_clip.h"

#include <cubist/analysis/cache.h>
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
#include <filesystem>
#include <fstream>
#include <functional>
#include <malloc.h>
#include <map>
#include <memory>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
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

/// The generated clip's masks: per pair, the issue's static background, the true one, and
/// the disc 3 px inside its edge; and Sintel alley_1 (frames 2 and 3, ground truth of 2).
struct ClipTruth {
    test::StaticClipOptions options;
    volume::Cube cube;
    std::vector<std::vector<std::uint8_t>> issueStatic, trueStatic, object;
    volume::Cube sintel; ///< empty when the data is absent
    cv::Mat sintelTruth; ///< CV_32FC2
    cv::Mat sintelGrey[2]; ///< the two frames as OpenCV's own BGR2GRAY of the PNGs (the peer's input)
};

struct Setup {
    volume::Cube cube;       ///< the full-size colour cube
    volume::Cube importance; ///< the same colour grid plus "importance" (default options)
    SummedAreaTable fullSat; ///< the reference for the coarse tables
    volume::Cube flowCube;
    std::vector<cv::Mat> grey; ///< the flow cube's frames as computeFlow sees them
    ClipTruth clip;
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

/// System CPU time of this process so far, seconds (mostly page faults in these runs: the
/// kernel's share of the time, the faults' cost whether they trap or are populated ahead).
double systemSeconds()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_stime.tv_sec) + 1e-6 * double(u.ru_stime.tv_usec);
}

void BM_Fields(benchmark::State& state, Which which)
{
    std::optional<volume::Cube> work;
    std::int64_t faults = 0;
    double sys = 0;
    for (auto _ : state) {
        state.PauseTiming();
        freshStart(work); // outside the timing
        work.emplace(colourOnly(gSetup->cube));
        state.ResumeTiming();
        const std::int64_t f0 = minorFaults();
        const double s0 = systemSeconds();
        switch (which) {
        case Which::Both: analysis::computeImportanceAndOrientation(*work); break;
        case Which::Importance: analysis::computeImportance(*work); break;
        case Which::Orientation: analysis::computeOrientation(*work); break;
        }
        sys += systemSeconds() - s0;
        faults += minorFaults() - f0;
    }
    const std::size_t expected = which == Which::Both ? 4 : which == Which::Importance ? 2 : 3;
    if (work->grids()->grids.size() != expected)
        fail("the fields computation added " + std::to_string(work->grids()->grids.size() - 1) +
             " grids, expected " + std::to_string(expected - 1));
    work.reset();
    state.counters["frames"] = gSetup->cube.info.depth;
    state.counters["page_faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
    state.counters["sys_s"] = benchmark::Counter(sys, benchmark::Counter::kAvgIterations);
}

/// Fields/warm/importance+orientation: the same sweep given a FieldLeafStock that holds the
/// leaves of the sweep before (the steady state of repeated sweeps over one size: the viewer,
/// the streamed windows). Outside the timing, a first sweep fills the stock, and each timed
/// sweep's grids go back into it. Not the target's figure: a one-shot `cubist analyze` has no
/// sweep before it (Fields/importance+orientation is that one).
void BM_FieldsWarm(benchmark::State& state)
{
    std::optional<volume::Cube> work;
    analysis::FieldLeafStock stock;
    std::int64_t faults = 0;
    double sys = 0;
    std::size_t held = 0;
    for (auto _ : state) {
        state.PauseTiming();
        if (work) {
            stock.recycle(std::move(*work)); // the last sweep's leaves, for this one
        } else {
            volume::Cube first = colourOnly(gSetup->cube);
            analysis::computeImportanceAndOrientation(first, {}, {}, &stock);
            stock.recycle(std::move(first));
        }
        freshStart(work);
        held = stock.size();
        work.emplace(colourOnly(gSetup->cube));
        state.ResumeTiming();
        const std::int64_t f0 = minorFaults();
        const double s0 = systemSeconds();
        analysis::computeImportanceAndOrientation(*work, {}, {}, &stock);
        sys += systemSeconds() - s0;
        faults += minorFaults() - f0;
    }
    if (work->grids()->grids.size() != 4)
        fail("the warm fields computation added " + std::to_string(work->grids()->grids.size() - 1) + " grids, expected 3");
    if (held == 0) fail("the warm fields computation was given an empty stock");
    work.reset();
    state.counters["frames"] = gSetup->cube.info.depth;
    state.counters["stock_leaves"] = double(held);
    state.counters["page_faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
    state.counters["sys_s"] = benchmark::Counter(sys, benchmark::Counter::kAvgIterations);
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

/// computeFlow's change confidence in OpenCV calls, for the peer that does the chosen method's
/// work without cubist: buffers reused between frames, as computeFlow reuses its own.
struct OpenCvChange {
    cv::Mat lap, sum, diff, box;
    /// The noise estimate of flow.h (frameNoiseLevel): the mean |Laplacian-difference| over
    /// each 16x16 window's interior pixels (filter2D, then window sums from integral), at the
    /// flattest tenth, times sqrt(pi/2) / 6, at least kMinNoiseLevel.
    double noise(const cv::Mat& g)
    {
        static const cv::Mat k = (cv::Mat_<float>(3, 3) << 1, -2, 1, -2, 4, -2, 1, -2, 1);
        cv::filter2D(g, lap, CV_32F, k, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE); // exact integers
        lap = cv::abs(lap);
        cv::integral(lap, sum, CV_64F);
        const int W = g.cols, H = g.rows;
        std::vector<double> level;
        for (int y0 = 0; y0 < H; y0 += 16)
            for (int x0 = 0; x0 < W; x0 += 16) {
                const int xa = std::max(1, x0), xb = std::min(W - 1, x0 + 16), ya = std::max(1, y0),
                          yb = std::min(H - 1, y0 + 16);
                if (xa >= xb || ya >= yb) continue;
                const double s = sum.at<double>(yb, xb) - sum.at<double>(ya, xb) - sum.at<double>(yb, xa) + sum.at<double>(ya, xa);
                level.push_back(s / (double(xb - xa) * (yb - ya)));
            }
        const auto q = level.begin() + std::ptrdiff_t(0.1 * double(level.size()));
        std::nth_element(level.begin(), q, level.end());
        return std::max(analysis::kMinNoiseLevel, *q * std::sqrt(M_PI / 2) / 6);
    }
    /// out = flow times the confidence of a -> b at noise sigma (FlowOptions' defaults).
    void apply(const cv::Mat& a, const cv::Mat& b, double sigma, const cv::Mat& flow, cv::Mat& out)
    {
        const analysis::FlowOptions o;
        cv::absdiff(a, b, diff);
        // Sums over the window's pixels inside the frame, as means over those pixels.
        cv::boxFilter(diff, box, CV_16U, cv::Size(15, 15), cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
        auto inside = [](int i, int n) { return std::min(i + 7, n - 1) - std::max(i - 7, 0) + 1; };
        const float lo = float(o.changeLow * sigma), span = float((o.changeHigh - o.changeLow) * sigma);
        out.create(flow.size(), CV_32FC2);
        cv::parallel_for_(cv::Range(0, flow.rows), [&](const cv::Range& r) {
            for (int y = r.start; y < r.end; ++y) {
                const std::uint16_t* s = box.ptr<std::uint16_t>(y);
                const cv::Vec2f* in = flow.ptr<cv::Vec2f>(y);
                cv::Vec2f* o2 = out.ptr<cv::Vec2f>(y);
                const int ny = inside(y, flow.rows);
                for (int x = 0; x < flow.cols; ++x) {
                    const float v = float(s[x]) / float(ny * inside(x, flow.cols)) - lo,
                                c = v <= 0 ? 0.0f : (v >= span ? 1.0f : v / span);
                    o2[x] = c > 0 ? in[x] * c : cv::Vec2f(0, 0);
                }
            }
        });
    }
};

/// Fails unless computeFlow's flow of frame 0 is OpenCV's on our grey frames 0 and 1 (without
/// the confidence, and with the default one against OpenCvChange): the peers then do the same
/// work on the same input.
void checkSameFlow(const Setup& s)
{
    for (int variant = 0; variant < 3; ++variant) {
        const auto m = variant == 2 ? analysis::FlowMethod::Farneback : analysis::FlowMethod::Dis;
        const bool change = variant == 1;
        volume::Cube two;
        two.info = s.flowCube.info;
        two.info.depth = 2;
        volume::setGrid(two, volume::findGrid(s.flowCube, volume::kColorField));
        analysis::FlowOptions o;
        o.method = m;
        if (!change) o.confidence = analysis::FlowConfidence::None;
        analysis::computeFlow(two, o);
        const auto mine = frameOf(two, analysis::kFlowField, 0);
        cv::Mat flow, gated;
        auto dis = cv::DISOpticalFlow::create(o.disPreset);
        opencvFlow(m, s.grey[0], s.grey[1], flow, dis);
        if (change) {
            OpenCvChange c;
            c.apply(s.grey[0], s.grey[1], 0.5 * (c.noise(s.grey[0]) + c.noise(s.grey[1])), flow, gated);
            flow = gated;
        }
        double worst = 0, moving = 0, still = 0;
        for (int y = 0; y < flow.rows; ++y)
            for (int x = 0; x < flow.cols; ++x) {
                const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
                const float* p = &mine[(std::size_t(y) * flow.cols + x) * 3];
                worst = std::max({worst, double(std::fabs(p[0] - f[0])), double(std::fabs(p[1] - f[1]))});
                moving += std::hypot(f[0], f[1]) > 0.5;
                still += f[0] == 0 && f[1] == 0;
            }
        const std::string name = std::string(analysis::toString(m)) + (change ? " with its change confidence" : "");
        if (worst > 1e-3)
            fail("computeFlow (" + name + ") and OpenCV on the same grey frames differ by " + std::to_string(worst) +
                 " px: they are not given the same frames or parameters");
        if (moving < 100) fail(name + " finds no motion between frames 0 and 1");
        if (change && still < 1000) fail(name + " holds nothing still between frames 0 and 1");
    }
}

void BM_FlowCubist(benchmark::State& state, analysis::FlowMethod m, analysis::FlowConfidence conf)
{
    analysis::FlowOptions o;
    o.method = m;
    o.confidence = conf;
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
    state.counters["flow_MB"] = double(volume::findGrid(*work, analysis::kFlowField)->memUsage()) / 1e6;
    work.reset();
    state.counters["page_faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
    state.counters["pairs"] = gSetup->flowCube.info.depth - 1;
}

void BM_FlowOpenCv(benchmark::State& state, analysis::FlowMethod m, bool change)
{
    const auto& g = gSetup->grey;
    cv::Mat flow, gated;
    OpenCvChange c;
    std::vector<double> noise(g.size());
    for (auto _ : state) {
        auto dis = cv::DISOpticalFlow::create(analysis::FlowOptions{}.disPreset);
        if (change) noise[0] = c.noise(g[0]);
        for (std::size_t k = 0; k + 1 < g.size(); ++k) {
            opencvFlow(m, g[k], g[k + 1], flow, dis);
            if (change) {
                noise[k + 1] = c.noise(g[k + 1]);
                c.apply(g[k], g[k + 1], 0.5 * (noise[k] + noise[k + 1]), flow, gated);
                benchmark::DoNotOptimize(gated.data);
            }
            benchmark::DoNotOptimize(flow.data);
        }
    }
    state.counters["pairs"] = double(g.size() - 1);
}

// --- Flow methods and confidences on the generated clip (the trade table) --------------------

struct FlowConfig {
    analysis::FlowMethod method;
    int preset;
    analysis::FlowConfidence confidence;
    std::string name() const
    {
        return std::string(analysis::toString(method)) + (method == analysis::FlowMethod::Dis ? std::to_string(preset) : "") +
               "/" + analysis::toString(confidence);
    }
    analysis::FlowOptions options() const
    {
        analysis::FlowOptions o;
        o.method = method;
        o.disPreset = method == analysis::FlowMethod::Dis ? preset : o.disPreset;
        o.confidence = confidence;
        return o;
    }
};

/// Reads a Middlebury .flo file (tag 202021.25, int32 width and height, float u, v).
cv::Mat readFlo(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    float tag = 0;
    std::int32_t w = 0, h = 0;
    in.read(reinterpret_cast<char*>(&tag), 4).read(reinterpret_cast<char*>(&w), 4).read(reinterpret_cast<char*>(&h), 4);
    if (!in || tag != 202021.25f || w < 1 || h < 1 || w > 10000 || h > 10000)
        fail(path + ": not a Middlebury .flo file (expected tag 202021.25 and a size up to 10000x10000)");
    cv::Mat m(h, w, CV_32FC2);
    in.read(reinterpret_cast<char*>(m.data), std::streamsize(w) * h * 8);
    if (!in) fail(path + ": truncated (expected " + std::to_string(std::int64_t(w) * h * 8) + " bytes of flow)");
    return m;
}

/// A colour cube of PNG frames, decoded as loadCube decodes them (8-bit sRGB to linear).
volume::Cube pngCube(const std::vector<std::string>& files)
{
    volume::Cube cube;
    std::vector<float> rgb;
    std::optional<volume::detail::SlabBuilder> b;
    const auto& lut = srgbDecodeTable(8);
    for (const auto& f : files) {
        const cv::Mat bgr = cv::imread(f, cv::IMREAD_COLOR);
        if (bgr.empty() || bgr.depth() != CV_8U) fail(f + ": cannot read as an 8-bit colour image");
        if (!b) {
            cube.info.kind = "video";
            cube.info.width = bgr.cols;
            cube.info.height = bgr.rows;
            cube.info.fps = 24;
            cube.info.colorSpace = "linear-srgb";
            cube.info.source = f;
            b.emplace(bgr.cols, bgr.rows, 3, volume::kColorField, f);
        } else if (bgr.cols != cube.info.width || bgr.rows != cube.info.height) {
            fail(f + ": size differs from the first frame's");
        }
        rgb.resize(std::size_t(bgr.cols) * bgr.rows * 3);
        for (int y = 0; y < bgr.rows; ++y)
            for (int x = 0; x < bgr.cols; ++x) {
                const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
                float* o = &rgb[(std::size_t(y) * bgr.cols + x) * 3];
                o[0] = lut[p[2]];
                o[1] = lut[p[1]];
                o[2] = lut[p[0]];
            }
        b->addSlice(rgb.data());
    }
    cube.info.depth = cube.info.sourceFrames = int(files.size());
    auto g = b->finish();
    g->setTransform(volume::cubeTransform(cube.info));
    volume::setGrid(cube, g);
    return cube;
}

void setupClip(ClipTruth& c, int frames)
{
    c.options.frames = frames;
    c.cube = test::staticClipCube(c.options);
    const auto images = test::staticClipFrames(c.options);
    const auto& o = c.options;
    const double r = test::staticClipRadius(o) - 3;
    for (int t = 0; t + 1 < frames; ++t) {
        c.issueStatic.push_back(test::staticBackgroundMask(images[t], images[t + 1]));
        c.trueStatic.push_back(test::staticClipTrueStatic(o, t));
        std::vector<std::uint8_t> disc(std::size_t(o.width) * o.height, 0);
        double cx, cy;
        test::staticClipCentre(o, t, cx, cy);
        for (int y = 0; y < o.height; ++y)
            for (int x = 0; x < o.width; ++x) disc[std::size_t(y) * o.width + x] = std::hypot(x + 0.5 - cx, y + 0.5 - cy) < r;
        c.object.push_back(std::move(disc));
    }
    const std::string dir = std::string(CUBIST_SOURCE_DIR) + "/../shared/data/flow/sintel_alley_1_clean";
    if (!std::filesystem::exists(dir + "/gt/frame_0002.flo")) {
        std::fprintf(stderr, "bench: note: %s/gt/frame_0002.flo not found: no Sintel EPE in the trade table\n", dir.c_str());
        return;
    }
    c.sintel = pngCube({dir + "/frame_0002.png", dir + "/frame_0003.png"});
    c.sintelTruth = readFlo(dir + "/gt/frame_0002.flo");
    for (int k = 0; k < 2; ++k)
        cv::cvtColor(cv::imread(dir + "/frame_000" + std::to_string(2 + k) + ".png"), c.sintelGrey[k], cv::COLOR_BGR2GRAY);
    if (c.sintelTruth.cols != c.sintel.info.width || c.sintelTruth.rows != c.sintel.info.height)
        fail(dir + ": the ground truth's size differs from the frames'");
}

void BM_FlowTrade(benchmark::State& state, FlowConfig cfg)
{
    const analysis::FlowOptions o = cfg.options();
    const ClipTruth& clip = gSetup->clip;
    std::optional<volume::Cube> work;
    std::int64_t faults = 0;
    for (auto _ : state) {
        state.PauseTiming();
        freshStart(work);
        work.emplace(colourOnly(clip.cube));
        state.ResumeTiming();
        const std::int64_t f0 = minorFaults();
        analysis::computeFlow(*work, o);
        faults += minorFaults() - f0;
    }
    // What it buys, from the last run's flow.
    double staticIssue = 0, staticTrue = 0, object = 0;
    std::int64_t nIssue = 0, nTrue = 0, nObject = 0;
    const int W = clip.options.width, H = clip.options.height;
    for (int t = 0; t + 1 < clip.options.frames; ++t) {
        const auto f = frameOf(*work, analysis::kFlowField, t);
        for (std::size_t i = 0; i < std::size_t(W) * H; ++i) {
            const double m = std::hypot(f[i * 3], f[i * 3 + 1]);
            if (clip.issueStatic[t][i]) staticIssue += m, ++nIssue;
            if (clip.trueStatic[t][i]) staticTrue += m, ++nTrue;
            if (clip.object[t][i])
                object += std::hypot(f[i * 3] - clip.options.vx, f[i * 3 + 1] - clip.options.vy), ++nObject;
        }
    }
    if (nIssue == 0 || nTrue == 0 || nObject == 0) fail("the generated clip has no static background or no object");
    work.reset();
    state.counters["pairs"] = clip.options.frames - 1;
    state.counters["page_faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
    state.counters["static_flow"] = staticIssue / double(nIssue);
    state.counters["static_flow_true"] = staticTrue / double(nTrue);
    state.counters["object_epe"] = object / double(nObject);
    if (clip.sintel.info.depth == 2) {
        volume::Cube s = colourOnly(clip.sintel);
        analysis::computeFlow(s, o);
        const auto f = frameOf(s, analysis::kFlowField, 0);
        double epe = 0;
        for (int y = 0; y < clip.sintelTruth.rows; ++y)
            for (int x = 0; x < clip.sintelTruth.cols; ++x) {
                const cv::Vec2f g = clip.sintelTruth.at<cv::Vec2f>(y, x);
                const float* p = &f[(std::size_t(y) * clip.sintelTruth.cols + x) * 3];
                epe += std::hypot(p[0] - g[0], p[1] - g[1]);
            }
        state.counters["sintel_epe"] = epe / double(clip.sintelTruth.total());
        if (cfg.method == analysis::FlowMethod::Dis) {
            // The peer: OpenCV's DIS at the same preset on OpenCV's own grey of the PNGs, as a
            // user of OpenCV would call it (no confidence).
            cv::Mat peer;
            cv::DISOpticalFlow::create(cfg.preset)->calc(clip.sintelGrey[0], clip.sintelGrey[1], peer);
            double e = 0;
            for (int y = 0; y < peer.rows; ++y)
                for (int x = 0; x < peer.cols; ++x) {
                    const cv::Vec2f g = clip.sintelTruth.at<cv::Vec2f>(y, x), q = peer.at<cv::Vec2f>(y, x);
                    e += std::hypot(q[0] - g[0], q[1] - g[1]);
                }
            state.counters["sintel_epe_opencv"] = e / double(clip.sintelTruth.total());
        }
    }
}

/// What `cubist analyze --fields all` computes, without the cache.
void BM_AnalyzeAll(benchmark::State& state)
{
    const analysis::AnalysisRequest r = analysis::parseFieldList("all");
    std::optional<volume::Cube> work;
    std::int64_t faults = 0;
    for (auto _ : state) {
        state.PauseTiming();
        freshStart(work);
        work.emplace(colourOnly(gSetup->cube));
        state.ResumeTiming();
        const std::int64_t f0 = minorFaults();
        analysis::ensureFields(*work, "", r);
        faults += minorFaults() - f0;
    }
    if (work->grids()->grids.size() != 5)
        fail("analyze --fields all added " + std::to_string(work->grids()->grids.size() - 1) + " grids, expected 4");
    work.reset();
    state.counters["frames"] = gSetup->cube.info.depth;
    state.counters["page_faults"] = benchmark::Counter(double(faults), benchmark::Counter::kAvgIterations);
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
    setupClip(setup.clip, std::min(kFlowFrames, n));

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
    reg("Fields/importance+orientation", BM_Fields, Which::Both)->MeasureProcessCPUTime()->Iterations(1);
    benchmark::RegisterBenchmark("Fields/warm/importance+orientation", BM_FieldsWarm)
        ->UseRealTime()
        ->MeasureProcessCPUTime()
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1);
    reg("Fields/importance", BM_Fields, Which::Importance)->Iterations(1);
    reg("Fields/orientation", BM_Fields, Which::Orientation)->Iterations(1);
    benchmark::RegisterBenchmark("Fields/importance+orientation+flow", BM_AnalyzeAll)
        ->UseRealTime()
        ->MeasureProcessCPUTime()
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1);
    for (int f : kCoarsenings) reg("Sat/" + std::to_string(f), BM_Sat, f)->Iterations(1);
    using analysis::FlowConfidence;
    using analysis::FlowMethod;
    auto reg2 = [](const std::string& name, auto fn, auto a, auto b) {
        // CPU time of all threads beside the real time: on a loaded machine it is the steadier.
        return benchmark::RegisterBenchmark(name.c_str(), fn, a, b)
            ->UseRealTime()
            ->MeasureProcessCPUTime()
            ->Unit(benchmark::kMillisecond)
            ->Iterations(1);
    };
    reg2("Flow/cubist_dis", BM_FlowCubist, FlowMethod::Dis, FlowConfidence::None);
    reg2("Flow/opencv_dis", BM_FlowOpenCv, FlowMethod::Dis, false);
    reg2("Flow/cubist_dis_change", BM_FlowCubist, FlowMethod::Dis, FlowConfidence::Change);
    reg2("Flow/opencv_dis_change", BM_FlowOpenCv, FlowMethod::Dis, true);
    reg2("Flow/cubist_farneback", BM_FlowCubist, FlowMethod::Farneback, FlowConfidence::None);
    reg2("Flow/opencv_farneback", BM_FlowOpenCv, FlowMethod::Farneback, false);
    for (const FlowConfig& c : std::vector<FlowConfig>{
             {FlowMethod::Dis, 0, FlowConfidence::None},
             {FlowMethod::Dis, 0, FlowConfidence::Change},
             {FlowMethod::Dis, 1, FlowConfidence::None},
             {FlowMethod::Dis, 1, FlowConfidence::Change},
             {FlowMethod::Dis, 1, FlowConfidence::ChangeAndStructure},
             {FlowMethod::Dis, 2, FlowConfidence::None},
             {FlowMethod::Dis, 2, FlowConfidence::Change},
             {FlowMethod::Farneback, 0, FlowConfidence::None},
             {FlowMethod::Farneback, 0, FlowConfidence::Change}})
        reg("FlowTrade/" + c.name(), BM_FlowTrade, c)->MeasureProcessCPUTime()->Iterations(1);
    for (double s : kScales) reg("Scale/" + std::to_string(int(s)), BM_Scale, s)->Iterations(1);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    gSetup = nullptr;
    return 0;
}
