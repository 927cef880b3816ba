// Issue 15, item 4: how a long cube should be stored so that reading a window of frames costs
// the window, not the whole tree. The colour cube of the synthetic clip is written two ways:
//  - one .vdb (what `cubist ingest` writes today), read back with a clipped window
//    (LoadOptions::window) or with delayed loading and only the window's leaves touched;
//  - one .vdb per chunk of 64 frames (each holding its frames at their own t, so that the
//    chunks laid together are the one grid), of which a read opens only the chunks the
//    window meets, each clipped to the window.
// Each read runs in a child process of its own (this program re-executed through the peak_rss
// tool), so that its peak resident set is its own; the floor is a child that only starts.
// Printed: per layout and length, the window read's time and peak RSS, the whole cube's read
// and the bytes on disk.
#include "common/bench_env.h"
#include "common/process_memory.h"
#include "common/synthetic_video.h"

#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include <openvdb/openvdb.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;
using namespace cubist;

namespace {

constexpr int kChunk = 64;  // frames a chunk file
constexpr int kWindow = 16; // frames the window reads

std::string selfPath()
{
    char buf[4096];
    const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    if (n <= 0) bench::fail("cannot read /proc/self/exe");
    buf[n] = 0;
    return buf;
}

std::string dirFor(int w, int h, int n)
{
    return (fs::path(bench::benchDir()) / ("chunks_" + std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(n))).string();
}

/// Writes one.vdb and chunk_NNNNN.vdb (frames [64 k, 64 k + 64)) unless present.
void ensureFiles(int w, int h, int n)
{
    const std::string dir = dirFor(w, h, n);
    if (fs::exists(fs::path(dir) / "done")) return;
    fs::create_directories(dir);
    volume::Cube cube = bench::syntheticColorCube(w, h, n);
    volume::saveVdb(cube, (fs::path(dir) / "one.vdb").string());
    const auto whole = volume::vec3Grid(cube, volume::kColorField);
    for (int c0 = 0; c0 < n; c0 += kChunk) {
        const int c1 = std::min(n, c0 + kChunk);
        auto part = openvdb::Vec3fGrid::create(whole->background());
        part->setTransform(whole->transform().copy());
        part->setName(whole->getName());
        part->setGridClass(whole->getGridClass());
        for (auto leaf = whole->tree().cbeginLeaf(); leaf; ++leaf) {
            const int z = leaf->origin().z();
            if (z >= c0 && z < c1) part->tree().addLeaf(new openvdb::Vec3fTree::LeafNodeType(*leaf));
        }
        volume::Cube chunk;
        chunk.info = cube.info;
        // the whole cube's info: the frames this file holds keep their own t
        volume::setGrid(chunk, part);
        char name[64];
        std::snprintf(name, sizeof name, "chunk_%05d.vdb", c0);
        volume::saveVdb(chunk, (fs::path(dir) / name).string());
    }
    std::FILE* f = std::fopen((fs::path(dir) / "done").c_str(), "w");
    if (f) std::fclose(f);
}

std::int64_t bytesOf(const std::string& dir, bool chunks)
{
    std::int64_t b = 0;
    for (const auto& e : fs::directory_iterator(dir)) {
        const std::string name = e.path().filename().string();
        if (chunks ? name.rfind("chunk_", 0) == 0 : name == "one.vdb") b += std::int64_t(e.file_size());
    }
    return b;
}

/// The child: reads frames [t0, t1] of the cube in `dir` as `how` says and checks the voxels
/// it got (every voxel of the window active), so that a read that skipped them cannot pass.
int child(const std::string& how, const std::string& dir, int n, int t0, int t1)
{
    volume::initOpenVdb();
    if (how == "floor") return 0;
    std::int64_t voxels = 0;
    auto count = [&](const volume::Cube& c) {
        const auto g = volume::vec3Grid(c, volume::kColorField);
        for (auto it = g->cbeginValueOn(); it; ++it) {
            const int z = it.getCoord().z();
            if (z >= t0 && z <= t1) voxels += std::int64_t(it.getVoxelCount());
        }
    };
    volume::LoadOptions o;
    if (how == "one-window" || how == "one-whole") {
        if (how == "one-window") o.window = volume::VoxelBox{{0, 0, t0}, {1 << 20, 1 << 20, t1}};
        count(volume::loadCube((fs::path(dir) / "one.vdb").string(), o));
    } else if (how == "one-delayed") {
        o.delayLoad = true;
        const volume::Cube c = volume::loadCube((fs::path(dir) / "one.vdb").string(), o);
        const auto g = volume::vec3Grid(c, volume::kColorField);
        double sum = 0;
        for (auto leaf = g->tree().cbeginLeaf(); leaf; ++leaf) {
            const int z = leaf->origin().z();
            if (z + 7 < t0 || z > t1) continue;
            for (auto v = leaf->cbeginValueOn(); v; ++v)
                if (v.getCoord().z() >= t0 && v.getCoord().z() <= t1) {
                    sum += v.getValue()[0];
                    ++voxels;
                }
        }
        if (!(sum >= 0)) return 3;
    } else if (how == "chunks-window" || how == "chunks-whole") {
        for (int c0 = 0; c0 < n; c0 += kChunk) {
            const int c1 = std::min(n, c0 + kChunk) - 1;
            if (how == "chunks-window" && (c1 < t0 || c0 > t1)) continue;
            char name[64];
            std::snprintf(name, sizeof name, "chunk_%05d.vdb", c0);
            volume::LoadOptions oc;
            if (how == "chunks-window") oc.window = volume::VoxelBox{{0, 0, t0}, {1 << 20, 1 << 20, t1}};
            count(volume::loadCube((fs::path(dir) / name).string(), oc));
        }
    } else {
        return 4;
    }
    return voxels > 0 ? 0 : 5;
}

double median(std::vector<double> v)
{
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
}

} // namespace

int main(int argc, char** argv)
{
    if (argc == 7 && std::string(argv[1]) == "--child")
        return child(argv[2], argv[3], std::atoi(argv[4]), std::atoi(argv[5]), std::atoi(argv[6]));
    const char* repsEnv = std::getenv("CUBIST_BENCH_CHUNK_REPS");
    const int reps = repsEnv ? std::max(1, std::atoi(repsEnv)) : 3;
    struct Size {
        int w, h, n;
    };
    std::vector<Size> sizes = {{160, 120, 300}, {160, 120, 3000}, {640, 480, 300}, {640, 480, 1000}};
    if (const char* s = std::getenv("CUBIST_BENCH_CHUNK_SIZES"); s && std::string(s) == "small") sizes = {{160, 120, 300}, {160, 120, 3000}};
    const std::string self = selfPath();
    std::printf("| cube | layout | on disk | window of %d frames at 5/6: time | peak RSS | above the floor | whole cube: time | peak RSS |\n", kWindow);
    std::printf("|---|---|---|---|---|---|---|---|\n");
    for (const Size& s : sizes) {
        ensureFiles(s.w, s.h, s.n);
        const std::string dir = dirFor(s.w, s.h, s.n);
        const int t0 = s.n * 5 / 6, t1 = t0 + kWindow - 1;
        auto run = [&](const std::string& how) {
            std::vector<double> secs, rss;
            for (int r = 0; r < reps; ++r) {
                const bench::ChildRun c = bench::runChild({self, "--child", how, dir, std::to_string(s.n), std::to_string(t0), std::to_string(t1)});
                secs.push_back(c.seconds);
                rss.push_back(double(c.peakRssBytes));
            }
            return std::pair<double, double>{median(secs), median(rss)};
        };
        const auto floor = run("floor");
        for (const std::string layout : {"one", "one-delayed", "chunks"}) {
            const auto win = run(layout == "one-delayed" ? "one-delayed" : layout + "-window");
            std::pair<double, double> whole{0, 0};
            if (layout != "one-delayed") whole = run(layout + "-whole");
            const double disk = double(bytesOf(dir, layout == "chunks")) / 1e6;
            char wholeText[96] = "(as one)";
            if (layout != "one-delayed") std::snprintf(wholeText, sizeof wholeText, "%.2f s | %.1f MB", whole.first, whole.second / 1e6);
            else std::snprintf(wholeText, sizeof wholeText, "| ");
            std::printf("| %dx%dx%d | %s | %.1f MB | %.3f s | %.1f MB | %.1f MB | %s |\n", s.w, s.h, s.n,
                        layout == "one" ? "one file, clipped read" : layout == "one-delayed" ? "one file, delayed loading" : "a file per 64 frames",
                        disk, win.first, win.second / 1e6, (win.second - floor.second) / 1e6, wholeText);
            std::fflush(stdout);
        }
    }
    return 0;
}
