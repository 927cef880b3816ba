// `cubist ingest --chunk-frames K` (issue 15, item 4): a video or image sequence streamed into a
// chunked .vdb, one chunk held at a time, that every command reads as it reads one file; bad
// values and failures mid-stream leave nothing behind.
#include "test_support.h"

#include <cstdlib>
#include <filesystem>
#include <gtest/gtest.h>

using namespace cubist;
using test::runCubist;
namespace fs = std::filesystem;

namespace {
/// Every file under `dir`, names relative to it.
std::vector<std::string> namesUnder(const std::string& dir)
{
    std::vector<std::string> out;
    for (const auto& f : test::listFiles(dir)) out.push_back(fs::relative(f, dir).string());
    return out;
}
} // namespace

TEST(ChunkedCli, AStreamedIngestReadsBackAsTheOneFileIngest)
{
    test::TempDir d;
    const std::string seq = test::writePngSequence(d / "seq", 48, 32, 37);
    const auto one = runCubist({"ingest", seq, "-o", d / "one.vdb"});
    ASSERT_EQ(one.status, 0) << one.err;
    const auto chunked = runCubist({"ingest", seq, "-o", d / "long.vdb", "--chunk-frames", "8"});
    ASSERT_EQ(chunked.status, 0) << chunked.err;
    EXPECT_NE(chunked.out.find("48x32x37 in chunks of 8 frames"), std::string::npos) << chunked.out;
    // the index and five chunk files (frames 0, 8, 16, 24, 32)
    int chunkFiles = 0;
    for (const auto& n : namesUnder(d.path()))
        if (n.find("long.vdb.chunks-") == 0) ++chunkFiles;
    EXPECT_EQ(chunkFiles, 5);
    const auto info = runCubist({"info", d / "long.vdb"});
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_NE(info.out.find("48 x 32 x 37"), std::string::npos) << info.out;
    EXPECT_NE(info.out.find("chunked: 5 files of 8 frames"), std::string::npos) << info.out;
    EXPECT_EQ(runCubist({"info", d / "one.vdb"}).out.find("chunked"), std::string::npos);
    // slices of every chunk, across a chunk's edge and at the end, equal the one file's
    for (const std::string t : {"0", "7", "8", "23", "36"}) {
        ASSERT_EQ(runCubist({"slice", d / "one.vdb", "--time", t, "-o", d / ("a" + t + ".exr")}).status, 0);
        const auto s = runCubist({"slice", d / "long.vdb", "--time", t, "-o", d / ("b" + t + ".exr")});
        ASSERT_EQ(s.status, 0) << s.err;
        EXPECT_EQ(test::slurp(d / ("a" + t + ".exr")), test::slurp(d / ("b" + t + ".exr"))) << "frame " << t;
    }
    // and a windowed render
    for (const std::string f : {"one", "long"}) {
        const auto r = runCubist({"render", d / (f + ".vdb"), "--style", "tiles", "--frames", "14:17", "--cache-dir",
                                  d / ("cache_" + f), "-o", d / ("out_" + f)});
        ASSERT_EQ(r.status, 0) << r.err;
    }
    const auto a = namesUnder(d / "out_one"), b = namesUnder(d / "out_long");
    ASSERT_EQ(a, b);
    ASSERT_EQ(a.size(), 4u);
    for (const auto& n : a) EXPECT_EQ(test::slurp(d / ("out_one/" + n)), test::slurp(d / ("out_long/" + n))) << n;
}

TEST(ChunkedCli, BadChunkSizesAndFailuresMidStreamLeaveNothing)
{
    test::TempDir d;
    const std::string seq = test::writePngSequence(d / "seq", 16, 16, 20);
    const auto before = namesUnder(d.path());
    test::expectErrorLine(runCubist({"ingest", seq, "-o", d / "x.vdb", "--chunk-frames", "12"}),
                          {"--chunk-frames 12", "multiple of 8"});
    test::expectErrorLine(runCubist({"ingest", seq, "-o", d / "x.vti", "--chunk-frames", "8"}),
                          {"--chunk-frames 8", ".vti"});
    test::expectErrorLine(runCubist({"ingest", seq, "-o", d / "x.vdb", "--chunk-frames", "8", "--sweep", "x"}),
                          {"--sweep x", "--chunk-frames"});
    EXPECT_EQ(namesUnder(d.path()), before);
    // frame 13 (in the second chunk, after the first was written) is not a PNG: the error
    // names it and neither the index nor a chunk stays
    test::spit(d / "seq/frame_0013.png", "not a png");
    const std::string e = test::expectErrorLine(runCubist({"ingest", seq, "-o", d / "x.vdb", "--chunk-frames", "8"}),
                                                {"frame_0013.png"});
    (void)e;
    EXPECT_EQ(namesUnder(d.path()), before);
}

TEST(ChunkedCli, AnalyzeStreamsAChunkedCubeIntoCachesThatRenderReuses)
{
    test::TempDir d;
    const std::string seq = test::writePngSequence(d / "seq", 48, 32, 21);
    ASSERT_EQ(runCubist({"ingest", seq, "-o", d / "long.vdb", "--chunk-frames", "8"}).status, 0);
    ASSERT_EQ(runCubist({"ingest", seq, "-o", d / "one.vdb"}).status, 0);
    const auto first = runCubist({"analyze", d / "long.vdb", "--fields", "all", "--cache-dir", d / "cache"});
    ASSERT_EQ(first.status, 0) << first.err;
    for (const std::string g : {"importance", "orientation", "flow"})
        EXPECT_NE(first.out.find(g + ": computed, cached in"), std::string::npos) << first.out;
    EXPECT_NE(first.out.find("(chunked)"), std::string::npos) << first.out;
    const auto again = runCubist({"analyze", d / "long.vdb", "--fields", "all", "--cache-dir", d / "cache"});
    ASSERT_EQ(again.status, 0) << again.err;
    EXPECT_EQ(again.out.find("computed"), std::string::npos) << again.out;
    // A render of the whole chunked cube reuses the streamed fields, and draws what the
    // one-file cube's render draws (whose fields were computed whole, in memory).
    for (const std::string f : {"long", "one"}) {
        const auto r = runCubist({"render", d / (f + ".vdb"), "--style", "paint", "--cache-dir", d / "cache", "-o",
                                  d / ("out_" + f)});
        ASSERT_EQ(r.status, 0) << r.err;
    }
    const auto a = namesUnder(d / "out_one"), b = namesUnder(d / "out_long");
    ASSERT_EQ(a, b);
    ASSERT_EQ(a.size(), 21u);
    for (const auto& n : a) EXPECT_EQ(test::slurp(d / ("out_one/" + n)), test::slurp(d / ("out_long/" + n))) << n;
    const auto list = runCubist({"cache", "list", d / "long.vdb", "--cache-dir", d / "cache"});
    // the render recomputed none of them (it would have replaced each index by one file)
    std::size_t chunkedFiles = 0;
    for (auto at = list.out.find("(3 chunks)"); at != std::string::npos; at = list.out.find("(3 chunks)", at + 1)) ++chunkedFiles;
    EXPECT_EQ(chunkedFiles, 3u) << list.out;
    // --chunk-frames: a multiple of 8, and only for a chunked cube streamed into the cache
    test::expectErrorLine(runCubist({"analyze", d / "long.vdb", "--chunk-frames", "12", "--cache-dir", d / "cache"}),
                          {"--chunk-frames 12", "multiple of 8"});
    test::expectErrorLine(runCubist({"analyze", d / "one.vdb", "--chunk-frames", "8", "--cache-dir", d / "cache"}),
                          {"--chunk-frames 8", "one.vdb", "not a chunked .vdb"});
    test::expectErrorLine(runCubist({"analyze", d / "long.vdb", "--chunk-frames", "8", "-o", d / "fields.vdb"}),
                          {"--chunk-frames 8", "only into the cache"});
    EXPECT_FALSE(fs::exists(d / "fields.vdb"));
}

TEST(ChunkedCli, GrowAndPaintStreamAChunkedCubeIntoTheWholeCubesWorms)
{
    // Worms of a chunked cube along its flow are grown a window at a time (CUBIST_STREAM_WINDOW
    // bytes of colour and fields: 16 frames of 48x32 here, from frames 0, 8, 16 and 24) and
    // are the whole cube's, bit for bit.
    test::TempDir d;
    const std::string seq = test::writePngSequence(d / "seq", 48, 32, 37);
    ASSERT_EQ(runCubist({"ingest", seq, "-o", d / "long.vdb", "--chunk-frames", "8"}).status, 0);
    ASSERT_EQ(runCubist({"ingest", seq, "-o", d / "one.vdb"}).status, 0);
    ::setenv("CUBIST_STREAM_WINDOW", "1M", 1); // 19 frames of 36 bytes a voxel: K = 8
    const auto streamed = runCubist({"grow", d / "long.vdb", "-o", d / "streamed.cbs", "--orientation", "--density",
                                     "importance", "--separation", "6", "--cache-dir", d / "cache"});
    ::setenv("CUBIST_STREAM_WINDOW", "lots", 1);
    const auto bad = runCubist({"grow", d / "long.vdb", "-o", d / "bad.cbs", "--cache-dir", d / "cache"});
    ::unsetenv("CUBIST_STREAM_WINDOW");
    test::expectErrorLine(bad, {"CUBIST_STREAM_WINDOW", "lots"});
    EXPECT_FALSE(fs::exists(d / "bad.cbs"));
    ASSERT_EQ(streamed.status, 0) << streamed.err;
    // the whole cube loaded (--frames over all of it: a window, which is neither streamed nor cached)
    const auto whole = runCubist({"grow", d / "long.vdb", "-o", d / "whole.cbs", "--orientation", "--density", "importance",
                                  "--separation", "6", "--frames", "0:36", "--cache-dir", d / "other"});
    ASSERT_EQ(whole.status, 0) << whole.err;
    const auto counts = [](const std::string& out) { return out.substr(out.find(": ")); }; // after the file's name
    EXPECT_EQ(counts(streamed.out), counts(whole.out));
    EXPECT_NE(streamed.out.find(" worms ("), std::string::npos) << streamed.out;
    EXPECT_GT(test::slurp(d / "whole.cbs").size(), 1000u);
    EXPECT_EQ(test::slurp(d / "streamed.cbs"), test::slurp(d / "whole.cbs"));
    // the streamed fields went to the cache, chunked
    const auto list = runCubist({"cache", "list", d / "long.vdb", "--cache-dir", d / "cache"});
    EXPECT_NE(list.out.find("(5 chunks)"), std::string::npos) << list.out;
    // render paint of the whole chunked cube: worms streamed into the solids cache, the frames
    // those of the one-file cube's render
    // (the one-file cube's worms are grown and drawn held whole; the chunked cube's are read
    // from their file a window of frames at a time, pipeline::WindowedStyle: the same frames,
    // sprite ids too)
    for (const std::string f : {"long", "one"}) {
        const auto r = runCubist({"render", d / (f + ".vdb"), "--style", "paint", "--layers", "id", "--cache-dir",
                                  d / ("rc_" + f), "-o", d / ("out_" + f)});
        ASSERT_EQ(r.status, 0) << r.err;
    }
    // the one-file cube again: its worms cached, read a frame's worms at a time
    ::setenv("CUBIST_SOLIDS_CHUNK", "1", 1);
    const auto hit = runCubist({"render", d / "one.vdb", "--style", "paint", "--layers", "id", "--cache-dir", d / "rc_one",
                                "-o", d / "out_hit"});
    ::setenv("CUBIST_SOLIDS_CHUNK", "none", 1);
    const auto badChunk = runCubist({"render", d / "one.vdb", "--style", "paint", "--cache-dir", d / "rc_one", "-o",
                                     d / "out_bad"});
    ::unsetenv("CUBIST_SOLIDS_CHUNK");
    ASSERT_EQ(hit.status, 0) << hit.err;
    test::expectErrorLine(badChunk, {"CUBIST_SOLIDS_CHUNK", "none"});
    EXPECT_FALSE(fs::exists(d / "out_bad"));
    const auto a = namesUnder(d / "out_one"), b = namesUnder(d / "out_long");
    ASSERT_EQ(a, b);
    ASSERT_EQ(a.size(), 37u);
    ASSERT_EQ(namesUnder(d / "out_hit"), a);
    for (const auto& n : a) {
        EXPECT_EQ(test::slurp(d / ("out_one/" + n)), test::slurp(d / ("out_long/" + n))) << n;
        EXPECT_EQ(test::slurp(d / ("out_one/" + n)), test::slurp(d / ("out_hit/" + n))) << n;
    }
    bool worms = false;
    for (const auto& n : namesUnder(d / "rc_long")) worms = worms || n.find("worms-") != std::string::npos;
    EXPECT_TRUE(worms) << "the streamed worms are cached";
    // Nowhere to stream the fields through: one line, and no solids file.
    test::spit(d / "plain", "a file, not a folder");
    test::expectErrorLine(runCubist({"grow", d / "long.vdb", "-o", d / "none.cbs", "--cache-dir", d / "plain/sub"}),
                          {"long.vdb", "streamed through the cache", "cannot be written"});
    EXPECT_FALSE(fs::exists(d / "none.cbs"));
}

TEST(ChunkedCli, ALongVideoIsChunkedUnlessOneFileIsAsked)
{
    // The default threshold is 2 GiB of float RGB; CUBIST_CHUNK_ABOVE lowers it for this clip
    // (320x240x150: 132 MiB).
    test::TempDir d;
    const std::string video = test::sourcePath("data-samples/box_320x240_150f.mp4");
    const auto small = runCubist({"ingest", video, "-o", d / "small.vdb"});
    ASSERT_EQ(small.status, 0) << small.err;
    EXPECT_EQ(small.out.find("chunks"), std::string::npos) << small.out;
    ::setenv("CUBIST_CHUNK_ABOVE", "100M", 1);
    const auto lng = runCubist({"ingest", video, "-o", d / "long.vdb"});
    const auto one = runCubist({"ingest", video, "-o", d / "one.vdb", "--chunk-frames", "0"});
    const auto window = runCubist({"ingest", video, "-o", d / "window.vdb", "--frames", "0:49"});
    ::setenv("CUBIST_CHUNK_ABOVE", "lots", 1);
    const auto bad = runCubist({"ingest", video, "-o", d / "bad.vdb"});
    ::unsetenv("CUBIST_CHUNK_ABOVE");
    ASSERT_EQ(lng.status, 0) << lng.err;
    EXPECT_NE(lng.out.find("320x240x150 in chunks of 64 frames"), std::string::npos) << lng.out;
    EXPECT_NE(lng.err.find("written chunked, 64 frames a file"), std::string::npos) << lng.err;
    EXPECT_NE(lng.err.find("--chunk-frames 0"), std::string::npos) << lng.err;
    ASSERT_EQ(one.status, 0) << one.err;
    EXPECT_EQ(one.out.find("chunks"), std::string::npos) << one.out;
    ASSERT_EQ(window.status, 0) << window.err; // 50 frames: 44 MiB, under the threshold
    EXPECT_EQ(window.out.find("chunks"), std::string::npos) << window.out;
    test::expectErrorLine(bad, {"CUBIST_CHUNK_ABOVE", "lots"});
    EXPECT_FALSE(fs::exists(d / "bad.vdb"));
    test::expectErrorLine(runCubist({"ingest", video, "-o", d / "neg.vdb", "--chunk-frames", "-8"}), {"--chunk-frames -8"});
    // the chunked and one-file cubes hold the same frames
    for (const std::string t : {"0", "64", "149"}) {
        ASSERT_EQ(runCubist({"slice", d / "long.vdb", "--time", t, "-o", d / ("a" + t + ".exr")}).status, 0);
        ASSERT_EQ(runCubist({"slice", d / "one.vdb", "--time", t, "-o", d / ("b" + t + ".exr")}).status, 0);
        EXPECT_EQ(test::slurp(d / ("a" + t + ".exr")), test::slurp(d / ("b" + t + ".exr"))) << "frame " << t;
    }
}
