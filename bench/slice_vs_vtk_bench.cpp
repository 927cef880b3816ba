// An oblique 640x480 trilinear slice of a 640x480x300 colour cube: cubist::volume::sliceCube
// on the Vec3 grid against VTK's vtkImageReslice on the same voxels as a dense 3-component
// float vtkImageData, measured in the same run (the issue: "at least as fast as
// vtkImageReslice"). Both threaded with their defaults; the setup checks that both sample
// the same plane before anything is timed.
#include "common/bench_env.h"
#include "common/synthetic_video.h"

#include <cubist/volume/slice.h>

#include <algorithm>
#include <benchmark/benchmark.h>
#include <cmath>
#include <tbb/info.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkImageReslice.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkSMPTools.h>

namespace cubist::bench {
namespace {

struct Setup {
    volume::Cube cube;
    volume::SliceGeometry geom;
    vtkNew<vtkImageData> volumeData;
    vtkNew<vtkImageReslice> reslice;
    double insideFraction = 0;
};
Setup* gSetup = nullptr;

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
void configureReslice(vtkImageReslice& r, vtkImageData& input, const volume::SliceGeometry& g)
{
    const double su = length(g.du), sv = length(g.dv);
    const Vec3 u = (1.0 / su) * g.du, v = (1.0 / sv) * g.dv, n = cross(u, v);
    const Vec3 o = g.pixelCenter(0, 0);
    r.SetInputData(&input);
    r.SetResliceAxesDirectionCosines(u.x, u.y, u.z, v.x, v.y, v.z, n.x, n.y, n.z);
    r.SetResliceAxesOrigin(o.x, o.y, o.z);
    r.SetInterpolationModeToLinear();
    r.SetOutputSpacing(su, sv, 1.0);
    r.SetOutputOrigin(0, 0, 0);
    r.SetOutputExtent(0, g.width - 1, 0, g.height - 1, 0, 0);
    r.SetOutputDimensionality(2);
}

/// Compares the two slices at every pixel whose sample point lies at least one voxel inside
/// the cube (where neither implementation's edge rule applies); fails loudly on a mismatch.
void checkSamePlane(Setup& s)
{
    const Image mine = volume::sliceCube(s.cube, s.geom);
    s.reslice->Update();
    vtkImageData* out = s.reslice->GetOutput();
    int ext[6];
    out->GetExtent(ext);
    if (ext[1] - ext[0] + 1 != s.geom.width || ext[3] - ext[2] + 1 != s.geom.height ||
        out->GetNumberOfScalarComponents() != 3 || out->GetScalarType() != VTK_FLOAT)
        fail("vtkImageReslice output is not a " + std::to_string(s.geom.width) + "x" +
             std::to_string(s.geom.height) + " 3-component float image");
    const float* theirs = static_cast<const float*>(out->GetScalarPointer());
    const auto& d = s.cube.info;
    std::int64_t compared = 0, inside = 0;
    double worst = 0;
    for (int j = 0; j < s.geom.height; ++j)
        for (int i = 0; i < s.geom.width; ++i) {
            const Vec3 p = s.geom.pixelCenter(i, j);
            inside += p.x >= -0.5 && p.x <= d.width - 0.5 && p.y >= -0.5 && p.y <= d.height - 0.5 &&
                      p.z >= -0.5 && p.z <= d.depth - 0.5;
            if (p.x < 1 || p.y < 1 || p.z < 1 || p.x > d.width - 2 || p.y > d.height - 2 ||
                p.z > d.depth - 2)
                continue;
            for (int c = 0; c < 3; ++c) {
                const double a = mine.at(i, j, c);
                const double b = theirs[(std::size_t(j) * s.geom.width + i) * 3 + c];
                worst = std::max(worst, std::abs(a - b));
            }
            ++compared;
        }
    const double tolerance = 1e-4;
    if (compared < 1000 || worst > tolerance)
        fail("sliceCube and vtkImageReslice disagree: max |difference| " + std::to_string(worst) +
             " over " + std::to_string(compared) + " interior pixels (tolerance " +
             std::to_string(tolerance) + "); they are not sampling the same plane");
    s.insideFraction = double(inside) / (double(s.geom.width) * s.geom.height);
    benchmark::AddCustomContext("checked_pixels", std::to_string(compared));
    benchmark::AddCustomContext("max_abs_difference", std::to_string(worst));
}

void setCounters(benchmark::State& state, int threads)
{
    state.counters["threads"] = threads;
    state.counters["inside"] = gSetup->insideFraction;
}

void BM_SliceCubist(benchmark::State& state)
{
    volume::SliceOptions opts;
    opts.interp = volume::Interp::Linear;
    for (auto _ : state) {
        Image img = volume::sliceCube(gSetup->cube, gSetup->geom, opts);
        benchmark::DoNotOptimize(img.data.data());
    }
    setCounters(state, tbb::info::default_concurrency());
}

void BM_SliceVtk(benchmark::State& state)
{
    vtkImageReslice& r = *gSetup->reslice;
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
    // The plane: through the centre, normal (1, 0, 1), one voxel per pixel.
    volume::PlaneSpec plane = volume::PlaneSpec::pointNormal({w / 2.0, h / 2.0, n / 2.0}, {1, 0, 1});
    plane.extentW = w;
    plane.extentH = h;
    setup.geom = volume::resolvePlane(plane, setup.cube.info, w, h);
    configureReslice(*setup.reslice, *setup.volumeData, setup.geom);
    checkSamePlane(setup);

    vtkImageReslice& r = *setup.reslice;
    benchmark::AddCustomContext("cube", std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(n));
    benchmark::AddCustomContext("plane", plane.describe() + ", extent " + std::to_string(w) + "x" +
                                             std::to_string(h));
    benchmark::AddCustomContext("cubist_threading", "TBB, " + std::to_string(tbb::info::default_concurrency()) + " threads");
    benchmark::AddCustomContext(
        "vtk_threading",
        r.GetEnableSMP() ? std::string("vtkSMPTools (") + vtkSMPTools::GetBackend() + "), " +
                               std::to_string(vtkSMPTools::GetEstimatedNumberOfThreads()) + " threads"
                         : "vtkMultiThreader, " + std::to_string(r.GetNumberOfThreads()) + " threads");

    benchmark::RegisterBenchmark("ObliqueSlice/cubist", BM_SliceCubist)->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark("ObliqueSlice/vtkImageReslice", BM_SliceVtk)->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    gSetup = nullptr;
    return 0;
}
