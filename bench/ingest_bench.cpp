// Ingest against decoding alone: loadCube of a 640x480 PNG and EXR (half RGB) sequence
// against reading the same files with the decoder only, cv::imread for PNG and
// Imf::InputFile into a float RGB buffer for EXR. The issue asks for ingest within 1.5x of
// decoding. One iteration is the whole sequence; tables.py divides the medians.
#include "common/bench_env.h"
#include "common/synthetic_video.h"

#include <cubist/volume/io.h>

#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <algorithm>
#include <benchmark/benchmark.h>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <tbb/info.h>
#include <vector>

namespace fs = std::filesystem;

namespace cubist::bench {
namespace {

struct Sequence {
    std::string dir;
    std::vector<std::string> files; // sorted, as loadCube orders a folder
    std::int64_t bytes = 0;
};
Sequence gPng, gExr;
int gFrames = 0;

Sequence describe(const std::string& dir)
{
    Sequence s{dir, {}, folderBytes(dir)};
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().extension() == ".png" || e.path().extension() == ".exr")
            s.files.push_back(e.path().string());
    std::sort(s.files.begin(), s.files.end());
    if (int(s.files.size()) != gFrames) fail(dir + ": expected " + std::to_string(gFrames) + " frames");
    return s;
}

/// Reads every file once so that both sides of a comparison start from the page cache.
void warmPageCache(const Sequence& s)
{
    std::vector<char> buf(1 << 20);
    for (const auto& f : s.files) {
        std::ifstream in(f, std::ios::binary);
        while (in.read(buf.data(), std::streamsize(buf.size()))) {
        }
    }
}

void setCounters(benchmark::State& state, const Sequence& s)
{
    state.counters["frames"] = double(s.files.size());
    state.counters["disk_MB"] = double(s.bytes) / 1e6;
}

void BM_Ingest(benchmark::State& state, const Sequence* s)
{
    for (auto _ : state) {
        volume::Cube cube = volume::loadCube(s->dir);
        state.PauseTiming(); // freeing a gigabyte of leaves is not ingest
        if (cube.info.width != kFrameWidth || cube.info.height != kFrameHeight ||
            cube.info.depth != gFrames)
            fail(s->dir + ": loadCube returned a cube of the wrong size");
        cube = volume::Cube();
        state.ResumeTiming();
    }
    setCounters(state, *s);
}

void BM_DecodePng(benchmark::State& state)
{
    for (auto _ : state) {
        for (const auto& f : gPng.files) {
            cv::Mat m = cv::imread(f, cv::IMREAD_UNCHANGED);
            if (m.empty()) fail(f + ": cv::imread failed");
            benchmark::DoNotOptimize(m.data);
        }
    }
    setCounters(state, gPng);
}

void BM_DecodeExr(benchmark::State& state)
{
    std::vector<float> rgb;
    for (auto _ : state) {
        for (const auto& f : gExr.files) {
            Imf::InputFile in(f.c_str());
            const Imath::Box2i dw = in.header().dataWindow();
            const int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
            rgb.assign(std::size_t(w) * h * 3, 0.0f); // as the loader does, once a frame
            const std::size_t xs = 3 * sizeof(float), ys = xs * std::size_t(w);
            char* base = reinterpret_cast<char*>(rgb.data()) - dw.min.x * long(xs) - dw.min.y * long(ys);
            Imf::FrameBuffer fb;
            fb.insert("R", Imf::Slice(Imf::FLOAT, base, xs, ys));
            fb.insert("G", Imf::Slice(Imf::FLOAT, base + sizeof(float), xs, ys));
            fb.insert("B", Imf::Slice(Imf::FLOAT, base + 2 * sizeof(float), xs, ys));
            in.setFrameBuffer(fb);
            in.readPixels(dw.min.y, dw.max.y);
            benchmark::DoNotOptimize(rgb.data());
        }
    }
    setCounters(state, gExr);
}

} // namespace
} // namespace cubist::bench

int main(int argc, char** argv)
{
    using namespace cubist::bench;
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;

    gFrames = benchFrames();
    gPng = describe(ensurePngSequence(kFrameWidth, kFrameHeight, gFrames));
    gExr = describe(ensureExrSequence(kFrameWidth, kFrameHeight, gFrames));
    warmPageCache(gPng);
    warmPageCache(gExr);
    benchmark::AddCustomContext("cube", std::to_string(kFrameWidth) + "x" +
                                            std::to_string(kFrameHeight) + "x" + std::to_string(gFrames));
    benchmark::AddCustomContext("tbb_threads", std::to_string(tbb::info::default_concurrency()));

    // One iteration reads the whole sequence; repetitions (from the command line) give the
    // median. Wall time: the loaders build grids on every core.
    for (auto* b : {benchmark::RegisterBenchmark("Ingest/png", BM_Ingest, &gPng),
                    benchmark::RegisterBenchmark("DecodeOnly/png", BM_DecodePng),
                    benchmark::RegisterBenchmark("Ingest/exr", BM_Ingest, &gExr),
                    benchmark::RegisterBenchmark("DecodeOnly/exr", BM_DecodeExr)})
        b->Iterations(1)->UseRealTime()->Unit(benchmark::kMillisecond);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
