// The speed-accuracy trade of slice interpolation: time per oblique 640x480 slice and RMS
// error against an analytic volume, for nearest, trilinear and tricubic (Catmull-Rom).
// The volume is the smooth field f(x,y,t) = 0.5 + 0.25 sin(2 pi x/37) cos(2 pi y/53)
// sin(2 pi t/29) sampled at the voxels of a FloatGrid; the error of a pixel is its value
// minus f at the pixel's exact sample point (SliceGeometry::pixelCenter).
#include "common/bench_env.h"
#include "detail/grid_builder.h"

#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <benchmark/benchmark.h>
#include <cmath>
#include <tbb/info.h>
#include <vector>

namespace cubist::bench {
namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kPeriodX = 37, kPeriodY = 53, kPeriodT = 29;

double field(double x, double y, double t)
{
    return 0.5 + 0.25 * std::sin(kTwoPi * x / kPeriodX) * std::cos(kTwoPi * y / kPeriodY) *
                     std::sin(kTwoPi * t / kPeriodT);
}

struct Setup {
    volume::Cube cube;
    volume::SliceGeometry geom;
};
Setup* gSetup = nullptr;

/// The field sampled at every voxel, built slice by slice (a separable product: three small
/// tables instead of a sine per voxel). Values lie in [0.25, 0.75], so every voxel is stored.
volume::Cube analyticCube(int w, int h, int n)
{
    volume::Cube cube;
    auto& info = cube.info;
    info.width = w;
    info.height = h;
    info.depth = info.sourceFrames = n;
    info.source = "analytic field";
    std::vector<double> sx(w), cy(h);
    for (int x = 0; x < w; ++x) sx[x] = std::sin(kTwoPi * x / kPeriodX);
    for (int y = 0; y < h; ++y) cy[y] = std::cos(kTwoPi * y / kPeriodY);
    volume::detail::SlabBuilder builder(w, h, 1, "value", info.source);
    std::vector<float> slice(std::size_t(w) * h);
    for (int t = 0; t < n; ++t) {
        const double st = 0.25 * std::sin(kTwoPi * t / kPeriodT);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) slice[std::size_t(y) * w + x] = float(0.5 + st * sx[x] * cy[y]);
        builder.addSlice(slice.data());
    }
    auto grid = builder.finish();
    grid->setTransform(volume::cubeTransform(info));
    volume::setGrid(cube, grid);
    return cube;
}

struct Error {
    double rms = 0, max = 0;
    std::int64_t pixels = 0;
};

/// Error over the pixels whose every tap (up to tricubic's) lies inside the cube, so that
/// the edge clamp does not count: 1 <= p <= dim - 3 on each axis.
Error measureError(const Image& img, const volume::SliceGeometry& g, const volume::CubeInfo& d)
{
    Error e;
    double sum = 0;
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) {
            const Vec3 p = g.pixelCenter(i, j);
            if (p.x < 1 || p.y < 1 || p.z < 1 || p.x > d.width - 3 || p.y > d.height - 3 ||
                p.z > d.depth - 3)
                continue;
            const double err = img.at(i, j, 0) - field(p.x, p.y, p.z);
            sum += err * err;
            e.max = std::max(e.max, std::abs(err));
            ++e.pixels;
        }
    if (e.pixels < 1000) fail("the oblique plane has too few interior pixels to measure error");
    e.rms = std::sqrt(sum / double(e.pixels));
    return e;
}

void BM_Slice(benchmark::State& state, volume::Interp mode)
{
    volume::SliceOptions opts;
    opts.interp = mode;
    Image img;
    for (auto _ : state) {
        img = volume::sliceCube(gSetup->cube, gSetup->geom, opts);
        benchmark::DoNotOptimize(img.data.data());
    }
    const Error e = measureError(img, gSetup->geom, gSetup->cube.info);
    state.counters["rms_error"] = e.rms;
    state.counters["max_error"] = e.max;
    state.counters["pixels"] = double(e.pixels);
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
    setup.cube = analyticCube(w, h, n);
    volume::PlaneSpec plane = volume::PlaneSpec::pointNormal({w / 2.0, h / 2.0, n / 2.0}, {1, 0, 1});
    plane.extentW = w;
    plane.extentH = h;
    setup.geom = volume::resolvePlane(plane, setup.cube.info, w, h);

    benchmark::AddCustomContext("cube", std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(n));
    benchmark::AddCustomContext("plane", plane.describe() + ", extent " + std::to_string(w) + "x" +
                                             std::to_string(h));
    benchmark::AddCustomContext("field", "0.5 + 0.25 sin(2 pi x/37) cos(2 pi y/53) sin(2 pi t/29)");
    benchmark::AddCustomContext("tbb_threads", std::to_string(tbb::info::default_concurrency()));
    for (auto mode : {volume::Interp::Nearest, volume::Interp::Linear, volume::Interp::Cubic})
        benchmark::RegisterBenchmark((std::string("Interp/") + volume::toString(mode)).c_str(), BM_Slice, mode)
            ->UseRealTime()
            ->Unit(benchmark::kMillisecond);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    gSetup = nullptr;
    return 0;
}
