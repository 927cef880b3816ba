// Streamed analysis of a long cube (issue 15, item 4): ensureFieldsStreamed computes the fields
// of a chunked .vdb window by window into chunked cache files. They must be the whole cube's
// fields, bit for bit (values, active voxels, ranges), and each must be the other's cache hit.
#include <cubist/analysis/cache.h>
#include <cubist/core/error.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "test_support.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <gtest/gtest.h>
#include <string>

using namespace cubist;
namespace fs = std::filesystem;

namespace {

/// A grey clip with structure that moves (a drifting sinusoid and an edge) and a little fixed
/// texture, so that DIS has motion to find and its initial guess matters.
volume::Cube movingClip(int W, int H, int D)
{
    return test::greyVideo(W, H, D, [](double x, double y, double t) {
        std::uint32_t h = std::uint32_t(x) * 73856093u ^ std::uint32_t(y) * 19349663u;
        h ^= h >> 13;
        h *= 0x5bd1e995u;
        h ^= h >> 15;
        const double wave = 0.3 * std::sin(0.31 * (x - 1.7 * t)) * std::cos(0.23 * (y + 0.6 * t));
        const double edge = x >= 10 + 1.3 * t ? 0.15 : 0.0;
        return 0.4 + wave + edge + 0.05 * double(h & 0xffff) / 65535.0;
    });
}

analysis::AnalysisRequest all() { return analysis::parseFieldList("all"); }

/// Whether grid `name` of `a` and of `b` hold the same bits at every voxel of every frame,
/// the same number of active voxels and the same recorded range.
void expectSameGrid(const volume::Cube& a, const volume::Cube& b, const std::string& name, const std::string& what)
{
    SCOPED_TRACE(what + ", grid " + name);
    ASSERT_TRUE(a.hasField(name));
    ASSERT_TRUE(b.hasField(name));
    ASSERT_EQ(a.info.depth, b.info.depth);
    std::vector<float> fa, fb;
    for (int t = 0; t < a.info.depth; ++t) {
        volume::readFrame(a, name, t, fa);
        volume::readFrame(b, name, t, fb);
        ASSERT_EQ(fa.size(), fb.size());
        ASSERT_EQ(0, std::memcmp(fa.data(), fb.data(), fa.size() * sizeof(float))) << "frame " << t << " differs";
    }
    const auto ga = volume::findGrid(a, name), gb = volume::findGrid(b, name);
    EXPECT_EQ(ga->activeVoxelCount(), gb->activeVoxelCount());
    for (const char* k : {"value_min", "value_max"}) {
        const auto ma = ga->getMetadata<openvdb::DoubleMetadata>(k), mb = gb->getMetadata<openvdb::DoubleMetadata>(k);
        ASSERT_TRUE(ma && mb) << k;
        EXPECT_EQ(ma->value(), mb->value()) << k;
    }
}

struct Case {
    int depth, inputK, streamK;
};

} // namespace

TEST(StreamedFields, EqualTheWholeCubesFieldsBitForBit)
{
    // Lengths with a one-frame last window (41 = 5 x 8 + 1: its flow repeats the pair before,
    // computed in the window before), a ragged last window, exactly whole windows, a cube
    // shorter than one window, and windows unlike the input's chunks.
    for (const Case c : {Case{41, 8, 8}, Case{37, 16, 16}, Case{32, 16, 16}, Case{6, 8, 8}, Case{41, 16, 8}, Case{29, 8, 24}}) {
        const std::string what = std::to_string(c.depth) + " frames, input chunks of " + std::to_string(c.inputK) +
                                 ", windows of " + std::to_string(c.streamK);
        SCOPED_TRACE(what);
        test::TempDir dir;
        const std::string path = dir / "clip.vdb";
        volume::saveChunkedVdb(movingClip(70, 52, c.depth), path, c.inputK);
        volume::Cube whole = volume::loadCube(path);
        analysis::ensureFields(whole, "", all()); // no cache: the reference
        const auto report = analysis::ensureFieldsStreamed(path, all(), c.streamK);
        EXPECT_EQ(report.computed, (std::vector<std::string>{"importance", "orientation", "flow"}));
        EXPECT_TRUE(report.uncached.empty());
        const auto head = analysis::keyCube(path);
        ASSERT_TRUE(head);
        for (const std::string group : {"importance", "orientation", "flow"}) {
            const std::string file = analysis::cacheFileOf(*head, path, group, all());
            EXPECT_EQ(volume::vdbChunkFrames(file), c.streamK) << file;
            const volume::Cube cached = volume::loadCube(file);
            for (const auto& name : analysis::cacheGridsOf(group)) expectSameGrid(whole, cached, name, what);
        }
    }
}

TEST(StreamedFields, ImportanceOrOrientationAloneEqualTheWholeCubesToo)
{
    // One group alone streams through computeImportance or computeOrientation (not the joint
    // sweep), over windows of unlike sizes (the last ragged, or one frame): what a
    // FieldLeafStock handed from window to window would go through too.
    for (const Case c : {Case{41, 8, 8}, Case{37, 8, 16}}) {
        for (const std::string group : {"importance", "orientation"}) {
            const std::string what = group + ", " + std::to_string(c.depth) + " frames, windows of " +
                                     std::to_string(c.streamK);
            SCOPED_TRACE(what);
            test::TempDir dir;
            const std::string path = dir / "clip.vdb";
            volume::saveChunkedVdb(movingClip(70, 52, c.depth), path, c.inputK);
            const analysis::AnalysisRequest r = analysis::parseFieldList(group);
            volume::Cube whole = volume::loadCube(path);
            analysis::ensureFields(whole, "", r); // no cache: the reference
            const auto report = analysis::ensureFieldsStreamed(path, r, c.streamK);
            EXPECT_EQ(report.computed, (std::vector<std::string>{group}));
            EXPECT_TRUE(report.uncached.empty());
            const volume::Cube cached = volume::loadCube(analysis::cacheFileOf(*analysis::keyCube(path), path, group, r));
            for (const auto& name : analysis::cacheGridsOf(group)) expectSameGrid(whole, cached, name, what);
        }
    }
}

TEST(StreamedFields, FarnebackAndNoConfidenceToo)
{
    test::TempDir dir;
    const std::string path = dir / "clip.vdb";
    volume::saveChunkedVdb(movingClip(40, 36, 25), path, 8);
    for (const auto method : {analysis::FlowMethod::Farneback, analysis::FlowMethod::Dis}) {
        analysis::AnalysisRequest r = analysis::parseFieldList("flow");
        r.flowOptions.method = method;
        r.flowOptions.confidence = analysis::FlowConfidence::None;
        volume::Cube whole = volume::loadCube(path);
        analysis::ensureFields(whole, "", r);
        analysis::ensureFieldsStreamed(path, r);
        const volume::Cube cached = volume::loadCube(analysis::cacheFileOf(*analysis::keyCube(path), path, "flow", r));
        expectSameGrid(whole, cached, analysis::kFlowField, analysis::toString(method));
    }
}

TEST(StreamedFields, AreTheWholeCubesCacheHitsAndItsAreTheirs)
{
    test::TempDir dir;
    const std::string path = dir / "clip.vdb";
    volume::saveChunkedVdb(movingClip(48, 40, 20), path, 8);
    const auto first = analysis::ensureFieldsStreamed(path, all());
    EXPECT_EQ(first.computed.size(), 3u);
    // The streamed files are the loaded cube's hits ...
    EXPECT_TRUE(analysis::cacheHits(path, all()));
    volume::Cube loaded = volume::loadCube(path);
    const auto hit = analysis::ensureFields(loaded, path, all());
    EXPECT_EQ(hit.reused, (std::vector<std::string>{"importance", "orientation", "flow"}));
    EXPECT_TRUE(hit.computed.empty());
    // ... and a second stream recomputes nothing.
    const auto again = analysis::ensureFieldsStreamed(path, all());
    EXPECT_EQ(again.reused.size(), 3u);
    EXPECT_TRUE(again.computed.empty());
    // Other parameters are a miss of their own, beside the first.
    analysis::AnalysisRequest other = all();
    other.fields.spatialSigma = 3;
    const auto miss = analysis::ensureFieldsStreamed(path, other);
    EXPECT_EQ(miss.computed, (std::vector<std::string>{"importance", "orientation"}));
    EXPECT_EQ(miss.reused, (std::vector<std::string>{"flow"}));
}

TEST(StreamedFields, RefuseWhatTheyCannotStream)
{
    test::TempDir dir;
    const std::string one = dir / "one.vdb", chunked = dir / "chunked.vdb";
    volume::saveVdb(movingClip(24, 16, 9), one);
    volume::saveChunkedVdb(movingClip(24, 16, 9), chunked, 8);
    try {
        analysis::ensureFieldsStreamed(one, all());
        FAIL() << "a one-file cube was streamed";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("not a chunked .vdb"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("one.vdb"), std::string::npos) << e.what();
    }
    for (int k : {12, 4, -8}) {
        try {
            analysis::ensureFieldsStreamed(chunked, all(), k);
            FAIL() << "windows of " << k << " frames were taken";
        } catch (const ValueError& e) {
            EXPECT_NE(std::string(e.what()).find(std::to_string(k)), std::string::npos) << e.what();
        }
    }
    EXPECT_THROW(analysis::ensureFieldsStreamed(dir / "missing.vdb", all()), Error);
}

TEST(StreamedFields, ChunkFoldersAreListedAndClearedAsCubistsOnlyWhenTheyHoldOnlyChunks)
{
    test::TempDir dir;
    const std::string path = dir / "clip.vdb";
    volume::saveChunkedVdb(movingClip(40, 32, 20), path, 8);
    analysis::ensureFieldsStreamed(path, all());
    const std::string cache = analysis::cacheDir(path);
    auto info = analysis::inspectCacheFolder(cache);
    std::vector<std::string> chunkDirs;
    std::uint64_t chunkBytes = 0;
    for (const auto& f : info.files)
        if (f.chunks > 0) {
            chunkDirs.push_back(f.path);
            EXPECT_EQ(f.chunks, 3) << f.path; // 20 frames in chunks of 8
            std::uint64_t sum = 0;
            for (const auto& c : test::listFiles(f.path)) sum += fs::file_size(c);
            EXPECT_EQ(f.bytes, sum) << f.path;
            chunkBytes += f.bytes;
        }
    ASSERT_EQ(chunkDirs.size(), 3u);
    EXPECT_GT(info.bytes, chunkBytes);
    EXPECT_TRUE(info.others.empty());
    // A temporary of a process that is gone (a killed write) is cubist's; anything else in a
    // chunk folder makes it someone else's: listed as such and never removed.
    test::spit(chunkDirs[0] + "/.chunk_000008.cubist-tmp-999999999-1.vdb", "partial");
    test::spit(chunkDirs[1] + "/notes.txt", "mine");
    info = analysis::inspectCacheFolder(cache);
    EXPECT_EQ(info.others, (std::vector<std::string>{chunkDirs[1]}));
    const auto r = analysis::clearCacheFolder(cache);
    EXPECT_FALSE(r.folderRemoved);
    EXPECT_FALSE(fs::exists(chunkDirs[0]));
    EXPECT_FALSE(fs::exists(chunkDirs[2]));
    EXPECT_TRUE(fs::exists(chunkDirs[1] + "/notes.txt"));
    EXPECT_EQ(test::listFiles(chunkDirs[1]).size(), 4u); // its 3 chunks and the notes, untouched
}
