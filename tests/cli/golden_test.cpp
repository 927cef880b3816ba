// Golden outputs of every style and of `cubist grow` on the embedded clip (issue 11): hashes
// of the rendered pixels and of the solids, recorded before the style module was split into
// draw, style and pipeline. Time planes must reproduce them bit for bit; a commit that
// changes one must say why, and update the table here.
//
// CUBIST_GOLDEN_RECORD=1 prints the current table instead of comparing.
#include <cubist/core/hash.h>
#include <cubist/solids/solids_file.h>

#include "test_support.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <gtest/gtest.h>
#include <map>

using namespace cubist;
using test::runCubist;
namespace fs = std::filesystem;

namespace {

/// FNV-1a of every channel's pixels (as float, channels in name order) and the channel names.
std::uint64_t exrHash(const fs::path& file)
{
    Imf::InputFile in(file.c_str());
    const auto dw = in.header().dataWindow();
    const int w = dw.max.x - dw.min.x + 1, h = dw.max.y - dw.min.y + 1;
    std::string bytes;
    for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it) {
        std::vector<float> px(std::size_t(w) * h);
        Imf::FrameBuffer fb;
        fb.insert(it.name(), Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(px.data()) - (dw.min.x + std::size_t(dw.min.y) * w) * 4,
                                        4, 4 * std::size_t(w)));
        in.setFrameBuffer(fb);
        in.readPixels(dw.min.y, dw.max.y);
        bytes += it.name();
        bytes.append(reinterpret_cast<const char*>(px.data()), px.size() * 4);
    }
    return fnv1a64(bytes);
}

/// FNV-1a of the solids (kind, id, interval, every track's name, layout, control points and
/// range), leaving out the metadata, which names the temporary input.
std::uint64_t solidsHash(const fs::path& file)
{
    const auto f = solids::readSolids(file.string());
    std::string b;
    auto put = [&](const void* p, std::size_t n) { b.append(static_cast<const char*>(p), n); };
    for (const auto& s : f.solids) {
        const int kind = int(s.kind);
        put(&kind, sizeof kind);
        put(&s.id, sizeof s.id);
        put(&s.t0, sizeof s.t0);
        put(&s.t1, sizeof s.t1);
        for (const auto& [name, tr] : s.tracks) {
            b += name;
            const double l[2] = {tr.layout.t0(), tr.layout.t1()};
            put(l, sizeof l);
            put(tr.control.data(), tr.control.size() * sizeof(double));
            put(&tr.lo, sizeof tr.lo);
            put(&tr.hi, sizeof tr.hi);
        }
    }
    return fnv1a64(b);
}

std::string hex(std::uint64_t v)
{
    char s[20];
    std::snprintf(s, sizeof s, "%016llx", static_cast<unsigned long long>(v));
    return s;
}

// Recorded at commit "tests: golden hashes" (before the split), Release build. Changed since:
// slice/* when the slice style's half-voxel shift was fixed (it now equals `cubist slice
// --time`, TheSliceStyleIsTheTimeSliceAtEveryPixel); grow/worms, paint/* and voronoi/* with
// issue 12: the flow's default confidence (flow zero where the frames differ by noise only)
// and worms that hold still where the video does (growth::StillMask: no births or ends there,
// colour, orientation and importance held).
const std::map<std::string, std::string> kGolden = {
    {"grow/kdtree", "251ac96ce3e6c15d"},
    {"grow/shards", "5fde8b6de9c40d6d"},
    {"grow/worms", "c5ff6d42d4af2d1a"},
    {"mosaic/mosaic.0011.exr", "de366bb932f58f21"},
    {"mosaic/mosaic.0012.exr", "f75387b806ebfc1a"},
    {"mosaic/mosaic.0013.exr", "c7cfd04723298d1b"},
    {"paint/paint.0011.exr", "5143e98696d3eb3d"},
    {"paint/paint.0012.exr", "db0d3785cbc6a280"},
    {"paint/paint.0013.exr", "b5c424a6b1963c44"},
    {"shards/shards.0011.exr", "942349a8aabe0cf7"},
    {"shards/shards.0012.exr", "33dbb297ead0ef9b"},
    {"shards/shards.0013.exr", "09f764f848c7ff7b"},
    {"slice/slice.0011.exr", "7016e61ccd89295d"},
    {"slice/slice.0012.exr", "4b982ec9f551bbb8"},
    {"slice/slice.0013.exr", "9058883149d03ed1"},
    {"tiles/tiles.0011.exr", "619e74f5d4af166e"},
    {"tiles/tiles.0012.exr", "8576df4f2181f015"},
    {"tiles/tiles.0013.exr", "becd6ecd8b451819"},
    {"voronoi/voronoi.0011.exr", "9b6f4a8640b21856"},
    {"voronoi/voronoi.0012.exr", "bcab3eeb19515948"},
    {"voronoi/voronoi.0013.exr", "9a21c41137b7f0a3"},
};

} // namespace

TEST(Golden, EveryStyleAndGrowReproduceTheRecordedOutputs)
{
    test::TempDir d;
    // The embedded clip's first 24 frames (the styles' caches go beside this cube).
    auto r = runCubist({"ingest", test::sourcePath("data-samples/box_320x240_150f.mp4"), "--frames", "0:23", "-o", d / "box.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string lines = test::sourcePath("data-samples/box_lines.json");
    std::map<std::string, std::string> got;
    for (const std::string style : {"paint", "voronoi", "shards", "mosaic", "tiles", "slice"}) {
        std::vector<std::string> args = {"render", "--style", style, d / "box.vdb", "--frames", "10:12", "--float", "-o", d / style};
        if (style == "shards") args.insert(args.end(), {"--lines", lines});
        r = runCubist(args);
        ASSERT_EQ(r.status, 0) << style << ": " << r.err;
        for (int f = 10; f <= 12; ++f) {
            char name[64];
            std::snprintf(name, sizeof name, "%s.%04d.exr", style.c_str(), f + 1);
            got[style + "/" + name] = hex(exrHash(fs::path(d / style) / name));
        }
    }
    for (const auto& [kind, extra] : std::vector<std::pair<std::string, std::vector<std::string>>>{
             {"worms", {}}, {"kdtree", {}}, {"shards", {"--lines", lines}}}) {
        std::vector<std::string> args = {"grow", d / "box.vdb", "--kind", kind, "-o", d / (kind + ".cbs")};
        args.insert(args.end(), extra.begin(), extra.end());
        r = runCubist(args);
        ASSERT_EQ(r.status, 0) << kind << ": " << r.err;
        got["grow/" + kind] = hex(solidsHash(d / (kind + ".cbs")));
    }
    if (std::getenv("CUBIST_GOLDEN_RECORD")) {
        for (const auto& [k, v] : got) std::printf("    {\"%s\", \"%s\"},\n", k.c_str(), v.c_str());
        GTEST_SKIP() << "recorded (CUBIST_GOLDEN_RECORD)";
    }
    ASSERT_EQ(got.size(), kGolden.size());
    for (const auto& [k, v] : kGolden) {
        ASSERT_TRUE(got.count(k)) << k;
        EXPECT_EQ(got[k], v) << k;
    }
}

TEST(Golden, TheSliceStyleIsTheTimeSliceAtEveryPixel)
{
    // Issue 11's defect: the slice style centred its plane at (W/2, H/2), half a voxel off,
    // and matched the 2x2 box average of the frame instead of the frame.
    test::TempDir d;
    auto r = runCubist({"ingest", test::sourcePath("data-samples/box_320x240_150f.mp4"), "--frames", "0:5", "-o", d / "box.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"render", "--style", "slice", d / "box.vdb", "--frames", "3:3", "--float", "-o", d / "style"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"slice", d / "box.vdb", "--time", "3", "--float", "-o", d / "cut.exr"});
    ASSERT_EQ(r.status, 0) << r.err;
    auto channel = [](const fs::path& f, const char* c) {
        int w = 0, h = 0;
        return test::readExrChannel(f, c, w, h);
    };
    for (const char* c : {"R", "G", "B"}) {
        const auto a = channel(d / "style/slice.0004.exr", c), b = channel(d / "cut.exr", c);
        ASSERT_EQ(a.size(), std::size_t(320 * 240));
        ASSERT_EQ(a.size(), b.size());
        int differ = 0;
        for (std::size_t i = 0; i < a.size(); ++i) differ += a[i] != b[i];
        EXPECT_EQ(differ, 0) << "channel " << c << ": pixels that differ";
    }
}
