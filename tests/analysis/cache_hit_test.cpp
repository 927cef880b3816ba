// Cache hits that cost next to nothing (issue 15, item 2): a hit is decided from headers and
// metadata, and reads no voxel data. What a call reads is counted by the kernel: rchar of
// /proc/self/io, every byte that read(2) and pread(2) hand the process (OpenVDB, FFmpeg and
// the solids reader all read through them). Each test first checks that the counter sees a
// voxel load (so that a small count means nothing was loaded, not that nothing was counted).
#include <cubist/analysis/cache.h>
#include <cubist/core/error.h>
#include <cubist/pipeline/scene_builder.h>
#include <cubist/solids/solids_file.h>
#include <cubist/style/params.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "cube_fixtures.h"
#include "test_support.h"

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <gtest/gtest.h>
#include <set>
#include <string>

using namespace cubist;
namespace fs = std::filesystem;

namespace {

/// Bytes this process has read so far (rchar of /proc/self/io).
std::uint64_t bytesRead()
{
    std::ifstream in("/proc/self/io");
    std::string key;
    std::uint64_t v = 0;
    while (in >> key >> v)
        if (key == "rchar:") return v;
    ADD_FAILURE() << "/proc/self/io has no rchar line";
    return 0;
}

/// Bytes that `f` reads.
template <class F>
std::uint64_t readBy(F&& f)
{
    const std::uint64_t before = bytesRead();
    f();
    return bytesRead() - before;
}

std::uint64_t sizeOf(const std::string& file) { return std::uint64_t(fs::file_size(file)); }

/// What a header costs at most: OpenVDB's stream buffer and the precheck's reads of a
/// file's descriptors, metadata and transforms.
constexpr std::uint64_t kHeaderSlack = 64 << 10;

/// A grey clip of texture that does not compress away (a hash per voxel, plus an edge that
/// moves, for the flow): its voxels and fields are megabytes, its headers kilobytes.
volume::Cube noiseClip(int W, int H, int D, int seed = 0)
{
    return test::greyVideo(W, H, D, [seed](double x, double y, double t) {
        std::uint32_t h = std::uint32_t(x) * 73856093u ^ std::uint32_t(y) * 19349663u ^ std::uint32_t(t) * 83492791u ^
                          std::uint32_t(seed) * 2654435761u;
        h ^= h >> 13;
        h *= 0x5bd1e995u;
        h ^= h >> 15;
        const double edge = x >= 20 + 2 * t ? 0.7 : 0.2;
        return edge + 0.25 * double(h & 0xffff) / 65535.0;
    });
}

struct Clip {
    test::TempDir dir;
    std::string path = dir / "clip.vdb";
    explicit Clip(int seed = 0) { volume::saveVdb(noiseClip(112, 80, 24, seed), path); }
    /// The group's file for the default request (its variant: GROUP-<16 hex>.vdb).
    std::string cacheFile(const std::string& group) const
    {
        return analysis::cacheFileOf(*analysis::keyCube(path), path, group, analysis::parseFieldList(group));
    }
};

} // namespace

TEST(CacheHit, AnalyzeHitReadsHeadersOnly)
{
    Clip c;
    const auto r = analysis::parseFieldList("all");
    {
        auto cube = volume::loadCube(c.path);
        const auto rep = analysis::ensureFields(cube, c.path, r);
        ASSERT_EQ(rep.computed, (std::vector<std::string>{"importance", "orientation", "flow"}));
    }
    const std::uint64_t fields =
        sizeOf(c.cacheFile("importance")) + sizeOf(c.cacheFile("orientation")) + sizeOf(c.cacheFile("flow"));
    // The counter sees a voxel load: the input's, and a cached field's.
    EXPECT_GE(readBy([&] { volume::loadCube(c.path); }), sizeOf(c.path));
    EXPECT_GE(readBy([&] { volume::loadCube(c.cacheFile("orientation")); }), sizeOf(c.cacheFile("orientation")));
    ASSERT_GT(sizeOf(c.path) + fields, 40 * kHeaderSlack) << "the clip is too small to tell headers from voxels";

    analysis::CacheReport rep;
    bool hit = false;
    const std::uint64_t n = readBy([&] { hit = analysis::cacheHits(c.path, r, &rep); });
    EXPECT_TRUE(hit);
    std::cout << "[ info     ] the hit read " << n << " bytes; the input and its fields hold " << sizeOf(c.path) + fields
              << "\n";
    EXPECT_EQ(rep.reused, (std::vector<std::string>{"importance", "orientation", "flow"}));
    EXPECT_TRUE(rep.computed.empty());
    // Four headers (the input and three cache files), no voxels.
    EXPECT_LT(n, 4 * kHeaderSlack) << "a hit read " << n << " bytes; the input and its fields hold "
                                   << sizeOf(c.path) + fields;

    // The hit is the key ensureFields uses: a loaded cube finds the same groups cached.
    auto cube = volume::loadCube(c.path);
    EXPECT_EQ(analysis::ensureFields(cube, c.path, r).reused, rep.reused);
}

TEST(CacheHit, AStaleKeyIsAMissAndRecomputes)
{
    Clip c;
    analysis::AnalysisRequest r;
    r.importance = true;
    {
        auto cube = volume::loadCube(c.path);
        analysis::ensureFields(cube, c.path, r);
    }
    ASSERT_TRUE(analysis::cacheHits(c.path, r));
    // Other parameters: no hit; ensureFields then recomputes, saying why.
    analysis::AnalysisRequest other = r;
    other.fields.spatialSigma = 3.5;
    EXPECT_FALSE(analysis::cacheHits(c.path, other));
    // Groups that were never cached: no hit, even with importance cached.
    analysis::AnalysisRequest more = r;
    more.flow = true;
    EXPECT_FALSE(analysis::cacheHits(c.path, more));
    // Another input under the same name (its size or time differs): no hit.
    fs::remove(c.path);
    volume::saveVdb(noiseClip(112, 80, 24, 7), c.path);
    fs::last_write_time(c.path, fs::last_write_time(c.path) + std::chrono::seconds(5));
    EXPECT_FALSE(analysis::cacheHits(c.path, r));
    auto cube = volume::loadCube(c.path);
    const auto rep = analysis::ensureFields(cube, c.path, r);
    EXPECT_EQ(rep.computed, std::vector<std::string>{"importance"});
    ASSERT_EQ(rep.notes.size(), 1u);
    EXPECT_NE(rep.notes[0].find("other parameters or input"), std::string::npos) << rep.notes[0];
    EXPECT_TRUE(analysis::cacheHits(c.path, r)); // and the next run hits again
    // A cache file that cannot be read: no hit (ensureFields recomputes it, tested in Cache).
    test::spit(c.cacheFile("importance"), "not a vdb");
    EXPECT_FALSE(analysis::cacheHits(c.path, r));
}

TEST(CacheHit, AVideosHeaderKeysAsItsDecodedCube)
{
    // keyCube of a video is its container's header: its keys must be those of the decoded cube.
    test::TempDir dir;
    const std::string video = dir / "box.mp4";
    fs::copy_file(test::sourcePath("data-samples/box_320x240_150f.mp4"), video);
    const auto head = analysis::keyCube(video);
    ASSERT_TRUE(head.has_value());
    const auto cube = volume::loadCube(video);
    for (const char* g : {"importance", "orientation", "flow"}) {
        const auto r = analysis::parseFieldList(g);
        EXPECT_EQ(analysis::cacheKey(*head, video, g, r), analysis::cacheKey(cube, video, g, r)) << g;
    }
    EXPECT_EQ(head->info.fps, cube.info.fps);
    // and a .vdb's header those of its loaded cube
    Clip c;
    const auto vhead = analysis::keyCube(c.path);
    ASSERT_TRUE(vhead.has_value());
    const auto vcube = volume::loadCube(c.path);
    EXPECT_EQ(analysis::cacheKey(*vhead, c.path, "flow", analysis::parseFieldList("flow")),
              analysis::cacheKey(vcube, c.path, "flow", analysis::parseFieldList("flow")));
    // inputs that have no header to key from: nothing (the loaded cube keys them)
    EXPECT_FALSE(analysis::keyCube(dir / "missing.vdb").has_value());
}

namespace {
style::StyleParams styleOf(style::StyleKind k)
{
    style::StyleParams p;
    p.style = k;
    return p;
}
} // namespace

TEST(CacheHit, ACachedRenderReadsOnlyItsSolids)
{
    Clip c;
    for (const auto kind : {style::StyleKind::Paint, style::StyleKind::Voronoi, style::StyleKind::Tiles}) {
        SCOPED_TRACE(style::toString(kind));
        const auto p = styleOf(kind);
        pipeline::SceneRequest req;
        req.input = c.path;
        auto solidsFiles = [&] {
            std::set<std::string> out;
            std::error_code ec;
            for (const auto& e : fs::directory_iterator(analysis::cacheDir(c.path), ec))
                if (e.path().extension() == ".cbs") out.insert(e.path().string());
            return out;
        };
        const auto before = solidsFiles();
        const auto made = pipeline::buildScene(p, req); // computes the fields and the solids
        ASSERT_TRUE(made->cube != nullptr);
        std::string solidsFile; // the one this style's scene wrote
        for (const auto& f : solidsFiles())
            if (!before.count(f)) solidsFile = f;
        ASSERT_FALSE(solidsFile.empty());

        std::unique_ptr<pipeline::SceneData> hit;
        const std::uint64_t n = readBy([&] { hit = pipeline::buildScene(p, req); });
        EXPECT_EQ(hit->cube, nullptr) << "the cube was loaded";
        EXPECT_EQ(hit->video, nullptr) << "frames were opened";
        EXPECT_TRUE(hit->notes.empty());
        std::cout << "[ info     ] " << style::toString(kind) << ": the hit read " << n << " bytes, its solids "
                  << sizeOf(solidsFile) << ", the input " << sizeOf(c.path) << "\n";
        // the solids file and headers; not the input (nor a field)
        EXPECT_GE(n, sizeOf(solidsFile));
        EXPECT_LT(n, sizeOf(solidsFile) + 4 * kHeaderSlack)
            << "a hit read " << n << " bytes; the solids are " << sizeOf(solidsFile) << ", the input " << sizeOf(c.path);
        ASSERT_GT(sizeOf(c.path), 8 * kHeaderSlack);
        // the same scene as the one made
        EXPECT_EQ(hit->scene.width, made->scene.width);
        EXPECT_EQ(hit->scene.height, made->scene.height);
        EXPECT_EQ(hit->scene.depth, made->scene.depth);
        EXPECT_EQ(hit->scene.fps, made->scene.fps);
        ASSERT_EQ(hit->solids.size(), made->solids.size());
        for (std::size_t i = 0; i < hit->solids.size(); ++i) {
            ASSERT_EQ(hit->solids[i].tracks.size(), made->solids[i].tracks.size());
            for (std::size_t k = 0; k < hit->solids[i].tracks.size(); ++k) {
                EXPECT_EQ(hit->solids[i].tracks[k].first, made->solids[i].tracks[k].first) << i;
                EXPECT_EQ(hit->solids[i].tracks[k].second.control, made->solids[i].tracks[k].second.control) << i;
            }
        }
    }
}

TEST(CacheHit, ASceneOnAChangedInputIsRemade)
{
    Clip c;
    const auto p = styleOf(style::StyleKind::Paint);
    pipeline::SceneRequest req;
    req.input = c.path;
    pipeline::buildScene(p, req);
    ASSERT_EQ(pipeline::buildScene(p, req)->cube, nullptr); // a hit
    // Other recipe: loaded and grown again.
    pipeline::SceneRequest other = req;
    other.worms = pipeline::defaultRecipe(p).worms;
    other.worms->separation += 2;
    EXPECT_NE(pipeline::buildScene(p, other)->cube, nullptr);
    // Other content under the same name: loaded and grown again, never the old worms.
    fs::remove(c.path);
    volume::saveVdb(noiseClip(112, 80, 24, 9), c.path);
    fs::last_write_time(c.path, fs::last_write_time(c.path) + std::chrono::seconds(5));
    const auto remade = pipeline::buildScene(p, req);
    EXPECT_NE(remade->cube, nullptr);
    EXPECT_EQ(pipeline::buildScene(p, req)->cube, nullptr); // then hits again
}

TEST(CacheHit, ACachedRenderLoadsOnlyTheFieldsItMaps)
{
    // A scalar volume's worms coloured by one field and painted by another (data mapped at
    // render time): on a hit the cube is read for the mapped fields alone, not the third.
    test::TempDir d;
    auto rho = [](double x, double y, double) { return std::hypot(x - 15.5, y - 11.5); };
    volume::Cube cube = test::analyticCube(32, 24, 8, rho, "density");
    for (const char* name : {"temp", "pressure"}) {
        const double k = name[0] == 't' ? 1 : 5;
        auto f = test::analyticCube(32, 24, 8, [k](double x, double y, double z) { return 100 + k * x + 2 * y + 3 * z; }, name);
        volume::setGrid(cube, volume::findGrid(f, name));
    }
    volume::saveVdb(cube, d / "v.vdb");
    auto p = style::parseStyleParams(R"({"paint": {"importance_scale": 1}, "data": {"colour": {"field": "temp"}}})", "style");
    pipeline::SceneRequest req;
    req.input = d / "v.vdb";
    req.worms = pipeline::wormRecipeFromJson(R"({"colour": "density", "field": "isodensity:density", "separation": 4})", "recipe");
    const auto made = pipeline::buildScene(p, req);
    ASSERT_NE(made->cube, nullptr);
    const auto hit = pipeline::buildScene(p, req);
    ASSERT_NE(hit->cube, nullptr);
    EXPECT_EQ(hit->cube->fieldNames(), std::vector<std::string>{"temp"});
    EXPECT_EQ(hit->params.data.colour.range, made->params.data.colour.range);
    ASSERT_EQ(hit->solids.size(), made->solids.size());
    for (std::size_t i = 0; i < hit->solids.size(); ++i) {
        ASSERT_TRUE(hit->solids[i].hasTrack("temp"));
        EXPECT_EQ(hit->solids[i].track("temp").control, made->solids[i].track("temp").control) << i;
    }
}

// The same through the CLI: a child's reads count in its parent's rchar once it is reaped,
// so the bytes that one `cubist` run reads are the test's count across it. The shell's and
// the program's start (its shared libraries' headers, a re-exec) are measured apart, by the
// same command on an input that does not exist (it fails before reading anything else).
TEST(CacheHitCli, AnalyzeAndRenderOnAHitReadNoVoxels)
{
    Clip c;
    ASSERT_EQ(test::runCubist({"analyze", c.path, "--fields", "all"}).status, 0);
    const std::uint64_t fields =
        sizeOf(c.cacheFile("importance")) + sizeOf(c.cacheFile("orientation")) + sizeOf(c.cacheFile("flow"));
    const std::string missing = c.dir / "missing.vdb";
    const std::uint64_t start = readBy([&] { EXPECT_EQ(test::runCubist({"analyze", missing, "--fields", "all"}).status, 1); });
    // the count sees a child's voxel reads: -o on a hit reads the cached grids it writes
    test::RunResult r;
    const std::uint64_t withOutput = readBy([&] { r = test::runCubist({"analyze", c.path, "--fields", "all", "-o", c.dir / "f.vdb"}); });
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_GE(withOutput, fields);
    const std::uint64_t hit = readBy([&] { r = test::runCubist({"analyze", c.path, "--fields", "all"}); });
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("flow: reused"), std::string::npos) << r.out;
    std::cout << "[ info     ] analyze: the start read " << start << " bytes, a hit " << hit << ", -o on a hit " << withOutput
              << "\n";
    EXPECT_LT(hit, start + 4 * kHeaderSlack) << "the input and its fields hold " << sizeOf(c.path) + fields;

    ASSERT_EQ(test::runCubist({"render", c.path, "--style", "paint", "--frames", "0:1", "-o", c.dir / "a"}).status, 0);
    std::uint64_t worms = 0;
    for (const auto& e : fs::directory_iterator(analysis::cacheDir(c.path)))
        if (e.path().filename().string().rfind("worms-", 0) == 0) worms += sizeOf(e.path().string());
    ASSERT_GT(worms, 0u);
    const std::uint64_t renderStart = readBy([&] {
        EXPECT_EQ(test::runCubist({"render", missing, "--style", "paint", "--frames", "0:1", "-o", c.dir / "c"}).status, 1);
    });
    const std::uint64_t render = readBy([&] { r = test::runCubist({"render", c.path, "--style", "paint", "--frames", "0:1", "-o", c.dir / "b"}); });
    ASSERT_EQ(r.status, 0) << r.err;
    std::cout << "[ info     ] paint: the start read " << renderStart << " bytes, a hit " << render << ", its worms " << worms
              << ", the input " << sizeOf(c.path) << "\n";
    EXPECT_GE(render, worms);
    // headers, and what a render reads besides its solids (its style's images); not the input
    ASSERT_GT(sizeOf(c.path), 16 * kHeaderSlack);
    EXPECT_LT(render, renderStart + worms + 8 * kHeaderSlack) << "the input holds " << sizeOf(c.path);
}

namespace {
/// Worms as a long video's: 12 born a frame over `frames` frames, each alive 10 to 30 frames,
/// with paint's tracks (about 19 MB at 2000 frames).
solids::SolidsFile longWorms(int kFrames)
{
    solids::SolidsFile f;
    f.metadata = "{\"kind\":\"worms\"}";
    for (int k = 0; k < 24000; ++k) { // 12 born a frame, each alive 10 to 30 frames
        solids::Solid s;
        s.id = std::uint64_t(k);
        s.t0 = double(k / 12);
        s.t1 = std::min(double(kFrames - 1), s.t0 + 10 + (k * 7919) % 21);
        const std::size_t n = std::size_t(s.t1 - s.t0) + 1;
        std::vector<double> x(n), y(n), c(n, 0.1 + 0.8 * double(k % 11) / 10.0);
        for (std::size_t i = 0; i < n; ++i) {
            x[i] = double((k * 37) % 32) + 0.3 * double(i);
            y[i] = double((k * 11) % 24) + 0.1 * double(i);
        }
        s.tracks.emplace_back("x", solids::fitFrames(s.t0, x));
        s.tracks.emplace_back("y", solids::fitFrames(s.t0, y));
        for (const char* t : {"r", "g", "b", "orientation", "importance"}) s.tracks.emplace_back(t, solids::fitFrames(s.t0, c));
        f.solids.push_back(std::move(s));
    }
    return f;
}
} // namespace

// Issue 15: "a render reads only the grids, and the time windows, that its style needs". A
// Slurm task renders `--frames A:B` of a long input whose worms are cached in one file: of a
// solids file in format version 3 larger than SolidsReader::kHoldBytes it reads the header,
// the block index and the blocks alive near its frames. The frames are those drawn from the
// same worms in version 2 (which the reader checks whole when it opens it).
TEST(CacheHitCli, APaintWindowOfALongSolidsFileReadsOnlyItsBlocks)
{
    test::TempDir d;
    constexpr int kFrames = 2000;
    volume::saveVdb(test::greyVideo(32, 24, kFrames, [](double x, double y, double t) {
                        return 0.2 + 0.6 * double((int(x) + int(y) + int(t)) % 7) / 6.0;
                    }),
                    d / "long.vdb");
    const solids::SolidsFile f = longWorms(kFrames);
    solids::writeSolids(f, d / "w.cbs");
    const std::uint64_t size = sizeOf(d / "w.cbs");
    ASSERT_GT(size, solids::SolidsReader::kHoldBytes) << "a file the reader does not hold whole";
    test::spit(d / "w2.cbs", test::solidsAsVersion2(test::slurp(d / "w.cbs")));

    const std::string missing = d / "missing.vdb";
    const std::uint64_t start = readBy([&] {
        EXPECT_EQ(test::runCubist({"render", missing, "--style", "paint", "--solids", d / "w.cbs", "--frames", "1000:1003",
                                   "-o", d / "none"})
                      .status,
                  1);
    });
    test::RunResult r;
    const std::uint64_t v3 = readBy([&] {
        r = test::runCubist({"render", d / "long.vdb", "--style", "paint", "--solids", d / "w.cbs", "--frames", "1000:1003",
                             "-o", d / "a"});
    });
    ASSERT_EQ(r.status, 0) << r.err;
    const std::uint64_t v2 = readBy([&] {
        r = test::runCubist({"render", d / "long.vdb", "--style", "paint", "--solids", d / "w2.cbs", "--frames", "1000:1003",
                             "-o", d / "b"});
    });
    ASSERT_EQ(r.status, 0) << r.err;
    std::cout << "[ info     ] paint of 4 of " << kFrames << " frames: the start read " << start << " bytes, version 3 "
              << v3 << ", version 2 " << v2 << ", the solids file " << size << ", the cube " << sizeOf(d / "long.vdb")
              << "\n";
    // version 2: the start, the solids file whole, the window's records again and what a
    // render reads besides (the brush images); version 3 the same but a twentieth of the file
    ASSERT_GE(v2, start + size) << "version 2 is read whole (the counter sees it)";
    const std::uint64_t besides = v2 - start - size;
    std::cout << "[ info     ] version 3 read " << v3 - start - std::min(besides, v3 - start)
              << " bytes more than the start and what version 2 reads besides the file\n";
    EXPECT_LT(v3, start + besides + size / 20) << "of " << size << " bytes of worms";
    const auto frames = test::listFiles(d / "a");
    ASSERT_EQ(frames.size(), 4u);
    for (const auto& file : frames) {
        const std::string name = fs::path(file).filename().string();
        EXPECT_EQ(test::slurp(file), test::slurp((fs::path(d / "b") / name).string())) << name;
    }
}

// Given solids (`render --solids`) that the style draws alone: the frame size and length come
// from the cube's header; no frame source is opened (it opened every chunk of a chunked cube,
// and OpenVDB copied each: 2.5 GB read for 16 frames of a 2000-frame 320x240 cube).
TEST(CacheHitCli, GivenSolidsReadTheCubesHeaderOnly)
{
    test::TempDir d;
    const std::string pattern = test::writePngSequence(d / "png", 160, 120, 24);
    test::RunResult r = test::runCubist({"ingest", pattern, "-o", d / "one.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = test::runCubist({"ingest", pattern, "-o", d / "chunked.vdb", "--chunk-frames", "8"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = test::runCubist({"grow", d / "one.vdb", "-o", d / "w.cbs", "--orientation", "--density", "importance"});
    ASSERT_EQ(r.status, 0) << r.err;
    std::uint64_t chunks = 0;
    for (const auto& f : test::listFiles(d.path()))
        if (f.find("chunked.vdb.chunks-") != std::string::npos) chunks += sizeOf(f);
    ASSERT_GT(chunks, 16 * kHeaderSlack);
    ASSERT_GT(sizeOf(d / "one.vdb"), 16 * kHeaderSlack);
    const std::uint64_t start = readBy([&] {
        EXPECT_EQ(test::runCubist({"render", d / "missing.vdb", "--style", "paint", "--solids", d / "w.cbs", "--frames", "10:11",
                                   "-o", d / "none"})
                      .status,
                  1);
    });
    for (const std::string cube : {"one", "chunked"}) {
        const std::uint64_t n = readBy([&] {
            r = test::runCubist({"render", d / (cube + ".vdb"), "--style", "paint", "--solids", d / "w.cbs", "--frames",
                                 "10:11", "-o", d / ("out-" + cube)});
        });
        ASSERT_EQ(r.status, 0) << r.err;
        std::cout << "[ info     ] paint of 2 frames from given worms, " << cube << " cube: the start read " << start
                  << " bytes, the render " << n << ", the worms " << sizeOf(d / "w.cbs") << "\n";
        // the start, the worms (held: read once) and what a render reads besides (brush images)
        EXPECT_LT(n, start + sizeOf(d / "w.cbs") + 8 * kHeaderSlack) << cube << ": the cube holds "
                                                                      << (cube == "one" ? sizeOf(d / "one.vdb") : chunks);
    }
    // the same frames from either cube
    const auto frames = test::listFiles(d / "out-one");
    ASSERT_EQ(frames.size(), 2u);
    for (const auto& f : frames)
        EXPECT_EQ(test::slurp(f), test::slurp((fs::path(d / "out-chunked") / fs::path(f).filename()).string())) << f;
}

// `cubist info` of a solids file larger than the reader holds, in format version 3: its header,
// head, block index and first block, not the file (readSolids would hold it all, and refuse
// one past the memory budget).
TEST(CacheHitCli, InfoOfALargeSolidsFileReadsItsIndex)
{
    test::TempDir d;
    solids::writeSolids(longWorms(2000), d / "w.cbs");
    const std::uint64_t size = sizeOf(d / "w.cbs");
    ASSERT_GT(size, solids::SolidsReader::kHoldBytes);
    const std::uint64_t start = readBy([&] { EXPECT_EQ(test::runCubist({"info", d / "missing.cbs"}).status, 1); });
    test::RunResult r;
    const std::uint64_t n = readBy([&] { r = test::runCubist({"info", d / "w.cbs"}); });
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("solids      24000 (format version 3)\n"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("kind        worm\n"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("frames      0..1999\n"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("tracks      7 a solid (x, y, r, g, b, orientation, importance;"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("made with   {\"kind\":\"worms\"}"), std::string::npos) << r.out;
    std::cout << "[ info     ] info of a " << size << "-byte solids file read " << n << " bytes, the start " << start << "\n";
    EXPECT_LT(n, start + kHeaderSlack) << "of " << size;
}
