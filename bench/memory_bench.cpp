// Memory, as the issue asks for it printed:
//  - the colour grid of a 640x480x300 PNG ingest, bytes per voxel (the grid's own memUsage and
//    the process's peak-RSS growth while loadCube ran) beside 12 B/voxel of dense float RGB;
//  - the peak RSS of `cubist slice --time` on frame 2500 of a 3000-frame .vdb beside frame 250
//    of a 300-frame one (160x120 frames, to keep disk and time small): the slice reads only
//    the leaves it touches, so the two peaks should be close. `cubist info` on the long cube
//    is the floor a cubist process needs to start.
// The children run through the peak_rss tool (see tools/peak_rss.cpp for why).
#include "common/bench_env.h"
#include "common/process_memory.h"
#include "common/synthetic_video.h"

#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include <benchmark/benchmark.h>
#include <filesystem>

#ifndef CUBIST_CLI
#error "CUBIST_CLI must name the cubist program (bench/CMakeLists.txt sets it)"
#endif

namespace fs = std::filesystem;

namespace cubist::bench {
namespace {

/// The small frames of the long and short cubes.
constexpr int kSmallWidth = 160, kSmallHeight = 120;

struct VdbCube {
    std::string path;
    int frames = 0, sliceAt = 0; ///< frame count; the frame that is sliced (5/6 of the way in)
    std::int64_t bytes = 0;
};

/// Writes `frames` frames of the sequence in `seq` to a .vdb with `cubist ingest` and puts
/// its size and the ingest's peak RSS into the context (key ingest_<frames>_...).
VdbCube ingest(const std::string& seq, int frames)
{
    VdbCube c;
    c.frames = frames;
    c.sliceAt = frames * 5 / 6;
    c.path = (fs::path(benchDir()) / ("cube_" + std::to_string(frames) + "f.vdb")).string();
    const ChildRun run = runChild({CUBIST_CLI, "ingest", seq, "--frames",
                                   "0:" + std::to_string(frames - 1), "-o", c.path});
    c.bytes = std::int64_t(fs::file_size(c.path));
    const std::string key = "ingest_" + std::to_string(frames) + "_";
    benchmark::AddCustomContext(key + "peak_rss_bytes", std::to_string(run.peakRssBytes));
    benchmark::AddCustomContext(key + "seconds", std::to_string(run.seconds));
    return c;
}

/// One child process a repetition; the time is the child's wall time.
void BM_Cli(benchmark::State& state, const VdbCube* cube, bool slice)
{
    const std::string out = (fs::path(benchDir()) / "slice_out.exr").string();
    ChildRun run;
    for (auto _ : state) {
        run = slice ? runChild({CUBIST_CLI, "slice", cube->path, "--time",
                                std::to_string(cube->sliceAt), "-o", out})
                    : runChild({CUBIST_CLI, "info", cube->path});
        state.SetIterationTime(run.seconds);
    }
    state.counters["frames"] = cube->frames;
    state.counters["time_index"] = slice ? cube->sliceAt : -1;
    state.counters["vdb_MB"] = double(cube->bytes) / 1e6;
    state.counters["peak_rss_MB"] = double(run.peakRssBytes) / 1e6;
}

/// `cubist render --style mosaic` of ten frames 5/6 of the way into the cube: the frames
/// stream through the ring buffer (2N + 1 = 17 frames), so the peak should not grow with
/// the cube's length.
void BM_CliRender(benchmark::State& state, const VdbCube* cube)
{
    const std::string out = (fs::path(benchDir()) / ("render_out_" + std::to_string(cube->frames))).string();
    ChildRun run;
    for (auto _ : state) {
        run = runChild({CUBIST_CLI, "render", "--style", "mosaic", cube->path, "-o", out, "--frames",
                        std::to_string(cube->sliceAt) + ":" + std::to_string(cube->sliceAt + 9)});
        state.SetIterationTime(run.seconds);
    }
    fs::remove_all(out);
    state.counters["frames"] = cube->frames;
    state.counters["time_index"] = cube->sliceAt;
    state.counters["vdb_MB"] = double(cube->bytes) / 1e6;
    state.counters["peak_rss_MB"] = double(run.peakRssBytes) / 1e6;
}

/// The colour grid of loadCube on the PNG sequence, in this process. It must be the first
/// large allocation of the process for the peak-RSS growth to mean anything: the memory
/// benchmarks before it run in child processes.
void BM_ColorGrid(benchmark::State& state, const std::string* pngDir)
{
    const std::int64_t peakBefore = peakRssBytes(), rssBefore = currentRssBytes();
    double gridBytes = 0, voxels = 0, active = 0, peakGrowth = 0, rssGrowth = 0;
    for (auto _ : state) {
        const volume::Cube cube = volume::loadCube(*pngDir);
        peakGrowth = double(peakRssBytes() - peakBefore);
        rssGrowth = double(currentRssBytes() - rssBefore);
        const auto grid = volume::vec3Grid(cube, volume::kColorField);
        gridBytes = double(grid->memUsage());
        voxels = double(cube.info.voxelCount());
        active = double(grid->activeVoxelCount());
    }
    state.counters["voxels"] = voxels;
    state.counters["active_fraction"] = active / voxels;
    state.counters["grid_B_per_voxel"] = gridBytes / voxels;
    state.counters["peak_rss_growth_B_per_voxel"] = peakGrowth / voxels;
    state.counters["rss_growth_B_per_voxel"] = rssGrowth / voxels;
    state.counters["dense_rgb_B_per_voxel"] = 3 * sizeof(float);
}

} // namespace
} // namespace cubist::bench

int main(int argc, char** argv)
{
    using namespace cubist::bench;
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;

    const int n = benchFrames();
    const std::string smallSeq = ensurePngSequence(kSmallWidth, kSmallHeight, 10 * n);
    const std::string pngDir = ensurePngSequence(kFrameWidth, kFrameHeight, n);
    // Written fresh each run: they are outputs of the code under test.
    const VdbCube longCube = ingest(smallSeq, 10 * n), shortCube = ingest(smallSeq, n);
    benchmark::AddCustomContext("small_frame", std::to_string(kSmallWidth) + "x" + std::to_string(kSmallHeight));
    benchmark::AddCustomContext("color_cube", std::to_string(kFrameWidth) + "x" +
                                                  std::to_string(kFrameHeight) + "x" + std::to_string(n));

    const std::string longName = std::to_string(longCube.frames), shortName = std::to_string(shortCube.frames);
    for (auto* b : {benchmark::RegisterBenchmark(("CliSlice/frames:" + longName).c_str(), BM_Cli, &longCube, true),
                    benchmark::RegisterBenchmark(("CliSlice/frames:" + shortName).c_str(), BM_Cli, &shortCube, true),
                    benchmark::RegisterBenchmark(("CliInfo/frames:" + longName).c_str(), BM_Cli, &longCube, false),
                    benchmark::RegisterBenchmark(("CliRender/frames:" + longName).c_str(), BM_CliRender, &longCube),
                    benchmark::RegisterBenchmark(("CliRender/frames:" + shortName).c_str(), BM_CliRender, &shortCube)})
        b->Iterations(1)->UseManualTime()->Unit(benchmark::kMillisecond);
    // Peak RSS only rises: one repetition, whatever the command line asks.
    benchmark::RegisterBenchmark("ColorGrid/png", BM_ColorGrid, &pngDir)
        ->Iterations(1)
        ->Repetitions(1)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
