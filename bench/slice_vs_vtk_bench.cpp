// An oblique 640x480 slice of a 640x480x300 colour cube, nearest, trilinear and tricubic:
// cubist::volume::sliceCube on the Vec3 grid against VTK's vtkImageReslice on the same voxels
// as a dense 3-component float vtkImageData, measured in the same run (issue 16: "at most
// 0.6x vtkImageReslice's time, for nearest, linear and cubic alike"). Both threaded with
// their defaults; the setup checks that both sample the same plane with the same kernel
// before anything is timed. VTK's cubic is the same Catmull-Rom kernel as ours
// (vtkTricubicInterpWeights: -f/2 (f-1)^2, ((3f-2) f/2 - 1)(f-1), ...), with clamped taps.
// cubist is timed twice: sliceCube, which finds the leaves through the tree every slice, and
// a CubeSlicer made once for the run (a viewer's way: the index of the cube's leaves is built
// at its first slice, timed apart as cubist_slicer_index_ms, not in the slices' times); the
// two give the same bits (checked before timing). And a third time, cubist_slicer_into: the
// CubeSlicer writing into one image kept for the run, as vtkImageReslice writes into the array
// it keeps between updates (vtkImageData::AllocateScalars reuses it), where the other two
// allocate and zero a new image each slice; the same bits again.
#include "common/bench_env.h"
#include "common/synthetic_video.h"

#include <cubist/volume/slice.h>

#include <algorithm>
#include <benchmark/benchmark.h>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <tbb/info.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkImageReslice.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkSMPTools.h>

namespace cubist::bench {
namespace {

constexpr volume::Interp kModes[] = {volume::Interp::Nearest, volume::Interp::Linear, volume::Interp::Cubic};

struct Setup {
    volume::Cube cube;
    volume::SliceGeometry geom;
    vtkNew<vtkImageData> volumeData;
    vtkNew<vtkImageReslice> reslice[3]; ///< one per mode, in kModes' order
    double insideFraction = 0;
    std::unique_ptr<volume::CubeSlicer> slicer; ///< made once, its index built in the setup
};
Setup* gSetup = nullptr;

int modeIndex(volume::Interp m) { return m == volume::Interp::Nearest ? 0 : (m == volume::Interp::Linear ? 1 : 2); }

/// The same frames as the cube, as point data of a vtkImageData with spacing 1 and origin 0:
/// VTK's structured index (i, j, k) is the cube's voxel (i, j, k).
void fillImageData(vtkImageData& img, int w, int h, int n)
{
    img.SetDimensions(w, h, n);
    img.SetSpacing(1, 1, 1);
    img.SetOrigin(0, 0, 0);
    vtkNew<vtkFloatArray> colors;
    colors->SetName("color");
    colors->SetNumberOfComponents(3);
    colors->SetNumberOfTuples(vtkIdType(w) * h * n);
    float* dst = colors->GetPointer(0);
    std::vector<float> rgb;
    for (int t = 0; t < n; ++t) {
        syntheticFrameLinear(w, h, t, rgb);
        std::copy(rgb.begin(), rgb.end(), dst + std::size_t(t) * rgb.size());
    }
    img.GetPointData()->SetScalars(colors);
}

/// vtkImageReslice set to produce exactly the lattice `g`: output pixel (i, j) lies at the
/// axes origin + i * |du| * du^ + j * |dv| * dv^, which is g.pixelCenter(i, j).
void configureReslice(vtkImageReslice& r, vtkImageData& input, const volume::SliceGeometry& g, volume::Interp mode)
{
    const double su = length(g.du), sv = length(g.dv);
    const Vec3 u = (1.0 / su) * g.du, v = (1.0 / sv) * g.dv, n = cross(u, v);
    const Vec3 o = g.pixelCenter(0, 0);
    r.SetInputData(&input);
    r.SetResliceAxesDirectionCosines(u.x, u.y, u.z, v.x, v.y, v.z, n.x, n.y, n.z);
    r.SetResliceAxesOrigin(o.x, o.y, o.z);
    switch (mode) {
    case volume::Interp::Nearest: r.SetInterpolationModeToNearestNeighbor(); break;
    case volume::Interp::Linear: r.SetInterpolationModeToLinear(); break;
    case volume::Interp::Cubic: r.SetInterpolationModeToCubic(); break;
    }
    r.SetOutputSpacing(su, sv, 1.0);
    r.SetOutputOrigin(0, 0, 0);
    r.SetOutputExtent(0, g.width - 1, 0, g.height - 1, 0, 0);
    r.SetOutputDimensionality(2);
}

/// Compares the two slices of one mode at every pixel whose taps all lie inside the cube
/// (where neither implementation's edge rule applies: one voxel in for nearest and linear,
/// tricubic's four taps for cubic); fails loudly on a mismatch. Nearest must agree exactly,
/// except where the sample point lies within 1e-4 voxel of a rounding tie on some axis (VTK
/// rounds through a fixed offset, ours is floor(p + 0.5), and the two compute the point
/// differently: they may pick the other voxel there); those pixels are counted apart.
void checkSamePlane(Setup& s, volume::Interp mode)
{
    volume::SliceOptions opts;
    opts.interp = mode;
    const Image mine = volume::sliceCube(s.cube, s.geom, opts);
    const Image reused = s.slicer->slice(s.geom, opts);
    if (mine.data.size() != reused.data.size() ||
        std::memcmp(mine.data.data(), reused.data.data(), mine.data.size() * sizeof(float)) != 0)
        fail(std::string("CubeSlicer and sliceCube (") + volume::toString(mode) + ") give different slices");
    // Into an image of the same size holding other values (the timed loop's reuse): the same bits.
    Image into(s.geom.width, s.geom.height, {"R", "G", "B"});
    std::fill(into.data.begin(), into.data.end(), 7.0f);
    s.slicer->slice(s.geom, opts, into);
    if (into.data != mine.data || into.channels != mine.channels)
        fail(std::string("CubeSlicer into a reused image and sliceCube (") + volume::toString(mode) +
             ") give different slices");
    vtkImageReslice& r = *s.reslice[modeIndex(mode)];
    r.Update();
    vtkImageData* out = r.GetOutput();
    int ext[6];
    out->GetExtent(ext);
    if (ext[1] - ext[0] + 1 != s.geom.width || ext[3] - ext[2] + 1 != s.geom.height ||
        out->GetNumberOfScalarComponents() != 3 || out->GetScalarType() != VTK_FLOAT)
        fail("vtkImageReslice output is not a " + std::to_string(s.geom.width) + "x" +
             std::to_string(s.geom.height) + " 3-component float image");
    const float* theirs = static_cast<const float*>(out->GetScalarPointer());
    const auto& d = s.cube.info;
    const double hi = mode == volume::Interp::Cubic ? 3 : 2; // the last tap at floor(p) + 2 or + 1
    std::int64_t compared = 0, inside = 0, ties = 0;
    double worst = 0;
    for (int j = 0; j < s.geom.height; ++j)
        for (int i = 0; i < s.geom.width; ++i) {
            const Vec3 p = s.geom.pixelCenter(i, j);
            inside += p.x >= -0.5 && p.x <= d.width - 0.5 && p.y >= -0.5 && p.y <= d.height - 0.5 &&
                      p.z >= -0.5 && p.z <= d.depth - 0.5;
            if (p.x < 1 || p.y < 1 || p.z < 1 || p.x > d.width - hi || p.y > d.height - hi ||
                p.z > d.depth - hi)
                continue;
            double diff = 0;
            for (int c = 0; c < 3; ++c) {
                const double a = mine.at(i, j, c);
                const double b = theirs[(std::size_t(j) * s.geom.width + i) * 3 + c];
                diff = std::max(diff, std::abs(a - b));
            }
            if (mode == volume::Interp::Nearest && diff > 0) {
                bool tie = false;
                for (int a = 0; a < 3; ++a) tie |= std::abs(p[a] - std::floor(p[a]) - 0.5) < 1e-4;
                if (tie) {
                    ++ties; // another voxel picked at a rounding tie: not a disagreement
                    continue;
                }
            }
            worst = std::max(worst, diff);
            ++compared;
        }
    const double tolerance = mode == volume::Interp::Nearest ? 0.0 : 1e-4;
    const std::string name = volume::toString(mode);
    if (compared < 1000 || worst > tolerance)
        fail("sliceCube and vtkImageReslice (" + name + ") disagree: max |difference| " +
             std::to_string(worst) + " over " + std::to_string(compared) + " interior pixels (tolerance " +
             std::to_string(tolerance) + "); they are not sampling the same plane with the same kernel");
    s.insideFraction = double(inside) / (double(s.geom.width) * s.geom.height);
    // The linear peer's keys stay as they were (bench/tables.py reads them).
    const std::string suffix = mode == volume::Interp::Linear ? "" : "_" + name;
    benchmark::AddCustomContext("checked_pixels" + suffix, std::to_string(compared));
    benchmark::AddCustomContext("max_abs_difference" + suffix, std::to_string(worst));
    if (mode == volume::Interp::Nearest) benchmark::AddCustomContext("tie_pixels_differing_nearest", std::to_string(ties));
}

void setCounters(benchmark::State& state, int threads)
{
    state.counters["threads"] = threads;
    state.counters["inside"] = gSetup->insideFraction;
}

void BM_SliceCubist(benchmark::State& state, volume::Interp mode)
{
    volume::SliceOptions opts;
    opts.interp = mode;
    for (auto _ : state) {
        Image img = volume::sliceCube(gSetup->cube, gSetup->geom, opts);
        benchmark::DoNotOptimize(img.data.data());
    }
    setCounters(state, tbb::info::default_concurrency());
}

void BM_SliceCubistReused(benchmark::State& state, volume::Interp mode)
{
    volume::SliceOptions opts;
    opts.interp = mode;
    for (auto _ : state) {
        Image img = gSetup->slicer->slice(gSetup->geom, opts);
        benchmark::DoNotOptimize(img.data.data());
    }
    setCounters(state, tbb::info::default_concurrency());
}

/// Into one image kept for the run, as vtkImageReslice keeps its output's array between
/// updates (vtkImageData::AllocateScalars reuses it): every pixel written each slice.
void BM_SliceCubistInto(benchmark::State& state, volume::Interp mode)
{
    volume::SliceOptions opts;
    opts.interp = mode;
    Image img;
    for (auto _ : state) {
        gSetup->slicer->slice(gSetup->geom, opts, img);
        benchmark::DoNotOptimize(img.data.data());
    }
    setCounters(state, tbb::info::default_concurrency());
}

void BM_SliceVtk(benchmark::State& state, volume::Interp mode)
{
    vtkImageReslice& r = *gSetup->reslice[modeIndex(mode)];
    for (auto _ : state) {
        r.Modified(); // without it Update() returns the cached output
        r.Update();
        benchmark::DoNotOptimize(r.GetOutput()->GetScalarPointer());
    }
    setCounters(state, r.GetEnableSMP() ? vtkSMPTools::GetEstimatedNumberOfThreads()
                                        : r.GetNumberOfThreads());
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
    fillImageData(*setup.volumeData, w, h, n);
    // The issue's plane: through the centre, normal (1, 0, 1), one voxel per pixel.
    volume::PlaneSpec plane = volume::PlaneSpec::pointNormal({w / 2.0, h / 2.0, n / 2.0}, {1, 0, 1});
    plane.extentW = w;
    plane.extentH = h;
    setup.geom = volume::resolvePlane(plane, setup.cube.info, w, h);
    setup.slicer = std::make_unique<volume::CubeSlicer>(setup.cube);
    {
        // The first slice builds the index of the cube's leaves: its time, once.
        volume::SliceOptions opts;
        opts.interp = volume::Interp::Nearest;
        const auto t0 = std::chrono::steady_clock::now();
        setup.slicer->slice(setup.geom, opts);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        benchmark::AddCustomContext("cubist_slicer_index_ms", std::to_string(ms) + " (first slice, nearest, index included)");
    }
    for (auto mode : kModes) {
        configureReslice(*setup.reslice[modeIndex(mode)], *setup.volumeData, setup.geom, mode);
        checkSamePlane(setup, mode);
    }

    vtkImageReslice& r = *setup.reslice[0];
    benchmark::AddCustomContext("cube", std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(n));
    benchmark::AddCustomContext("plane", plane.describe() + ", extent " + std::to_string(w) + "x" +
                                             std::to_string(h));
    benchmark::AddCustomContext("cubist_threading", "TBB, " + std::to_string(tbb::info::default_concurrency()) + " threads");
    benchmark::AddCustomContext(
        "vtk_threading",
        r.GetEnableSMP() ? std::string("vtkSMPTools (") + vtkSMPTools::GetBackend() + "), " +
                               std::to_string(vtkSMPTools::GetEstimatedNumberOfThreads()) + " threads"
                         : "vtkMultiThreader, " + std::to_string(r.GetNumberOfThreads()) + " threads");

    // Linear keeps its old names (bench/tables.py reads them); nearest and cubic add the mode.
    for (auto mode : kModes) {
        const std::string suffix = mode == volume::Interp::Linear ? "" : std::string("/") + volume::toString(mode);
        benchmark::RegisterBenchmark(("ObliqueSlice/cubist" + suffix).c_str(), BM_SliceCubist, mode)
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("ObliqueSlice/cubist_slicer" + suffix).c_str(), BM_SliceCubistReused, mode)
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("ObliqueSlice/cubist_slicer_into" + suffix).c_str(), BM_SliceCubistInto, mode)
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("ObliqueSlice/vtkImageReslice" + suffix).c_str(), BM_SliceVtk, mode)
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
    }
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    gSetup = nullptr;
    return 0;
}
