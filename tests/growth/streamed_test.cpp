// Streamed growth (issue 15, item 4): growWormsStreamed, a window of frames at a time, makes
// the worms that growCurves and makeWorms make on the whole cube, bit for bit.
#include <cubist/core/error.h>
#include <cubist/growth/grower.h>
#include <cubist/growth/still.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "cube_fixtures.h"

#include <openvdb/openvdb.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::growth;

namespace {

using test::hash01;

/// A vec3 field f(x, y, t) named `name`, added to `cube`.
void addVec3(volume::Cube& cube, const std::string& name, const std::function<std::array<double, 3>(int, int, int)>& f)
{
    volume::setGrid(cube, test::vec3Grid(cube.info, f, name));
}

void addFloat(volume::Cube& cube, const std::string& name, const std::function<double(double, double, double)>& f)
{
    const volume::Cube other = test::analyticCube(cube.info.width, cube.info.height, cube.info.depth, f, name);
    volume::setGrid(cube, volume::findGrid(other, name));
}

/// A video with a static, noisy-free left part (the still mask holds there) and a textured
/// right part drifting under a flow that varies in space and time, plus importance and
/// orientation fields.
volume::Cube testVideo(int W, int H, int D, bool fields)
{
    volume::Cube cube = test::colourVideo(W, H, D, [&](int x, int y, int t) -> std::array<double, 3> {
        if (x < 20) return {0.3, 0.3 + 0.01 * (y % 3), 0.2}; // still: no change from frame to frame
        const int sx = int(std::floor(x - 0.8 * t)), sy = int(std::floor(y - 0.3 * t));
        return {hash01(sx / 3, sy / 3, 0, 1), hash01(sx / 3, sy / 3, 0, 2), hash01(sx / 3, sy / 3, 0, 3)};
    });
    auto u = [](int x, int y, int t) { return x < 20 ? 0.0 : 0.6 + 0.4 * std::sin(0.2 * y + 0.1 * t); };
    auto v = [](int x, int, int t) { return x < 20 ? 0.0 : 0.3 * std::cos(0.15 * x - 0.2 * t); };
    addVec3(cube, "flow", [&](int x, int y, int t) -> std::array<double, 3> { return {u(x, y, t), v(x, y, t), 1.0}; });
    if (fields) {
        addFloat(cube, "importance", [](double x, double y, double t) { return 2.0 * hash01(int(x) / 4, int(y) / 4, int(t) / 5, 7); });
        addFloat(cube, "orientation", [](double x, double y, double t) { return 3.0 * std::sin(0.05 * x + 0.07 * y + 0.3 * t); });
    }
    return cube;
}

/// Frames [first, last] of `cube` at z 0.. with the whole cube's stored ranges (as a window of
/// a file keeps them). first: a multiple of 8.
std::shared_ptr<const volume::Cube> window(const volume::Cube& cube, int first, int last)
{
    auto w = std::make_shared<volume::Cube>(volume::cubeFrames(cube, first, last, -first));
    w->info.firstFrame = cube.info.firstFrame + first;
    w->info.depth = last - first + 1;
    for (const auto& g : cube.grids()->grids) {
        auto p = volume::findGrid(*w, g->getName());
        for (const char* k : {"value_min", "value_max"})
            if (auto m = g->getMetadata<openvdb::DoubleMetadata>(k)) p->insertMeta(k, *m);
    }
    return w;
}

void expectSameWorms(const std::vector<solids::Solid>& a, const std::vector<solids::Solid>& b)
{
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        ASSERT_EQ(a[i].id, b[i].id) << i;
        ASSERT_EQ(a[i].t0, b[i].t0) << i;
        ASSERT_EQ(a[i].t1, b[i].t1) << i;
        ASSERT_EQ(a[i].tracks.size(), b[i].tracks.size()) << i;
        for (std::size_t k = 0; k < a[i].tracks.size(); ++k) {
            ASSERT_EQ(a[i].tracks[k].first, b[i].tracks[k].first);
            const auto &ta = a[i].tracks[k].second, &tb = b[i].tracks[k].second;
            ASSERT_EQ(ta.control, tb.control) << "worm " << a[i].id << " track " << a[i].tracks[k].first;
            ASSERT_EQ(ta.lo, tb.lo);
            ASSERT_EQ(ta.hi, tb.hi);
        }
    }
}

struct Case {
    int D, K;
    bool fields, density;
};

} // namespace

TEST(StreamedWorms, AreTheWholeCubesWormsBitForBit)
{
    const int W = 64, H = 40;
    for (const Case c : {Case{37, 8, true, true}, Case{37, 16, true, false}, Case{24, 8, false, false}, Case{9, 8, true, true},
                         Case{1, 8, true, false}, Case{2, 8, false, false}}) {
        SCOPED_TRACE("D " + std::to_string(c.D) + ", K " + std::to_string(c.K) + (c.fields ? ", fields" : "") +
                     (c.density ? ", density" : ""));
        const volume::Cube video = testVideo(W, H, c.D, c.fields);
        GrowOptions o;
        o.separation = 4;
        o.minFrames = std::min(2, c.D);
        o.minSeparation = 2;
        // the whole: what pipeline::buildWorms does
        const StillMask still(video);
        GrowOptions whole = o;
        whole.still = &still;
        if (c.density) whole.importance = &video;
        auto field = gridField(video, "flow");
        GrowStats ws;
        const auto curves = growCurves(*field, whole, &ws);
        const auto expected = makeWorms(curves, &video, 4.0, &still);
        ASSERT_GT(expected.size(), 10u);
        // streamed: windows [floor8(t - 1), that + K + 7], as the pipeline loads them
        int asked = 0, held = 0;
        std::weak_ptr<const volume::Cube> last;
        auto windowFor = [&](int t) {
            EXPECT_TRUE(last.expired()) << "the last window is let go of before the next is asked for (frame " << t << ")";
            ++asked;
            const int first = t == 0 ? 0 : (t - 1) / 8 * 8;
            const int lastFrame = std::min(c.D - 1, first + c.K + 7);
            auto w = window(video, first, lastFrame);
            last = w;
            held = std::max(held, lastFrame - first + 1);
            return GrowWindow{w, first};
        };
        GrowStats ss;
        const auto streamed = growWormsStreamed(W, H, c.D, windowFor, o, c.density, "flow", 4.0, &ss);
        expectSameWorms(streamed, expected);
        // to a sink: each worm as its curve ends, none returned; by id, the same worms
        std::vector<solids::Solid> sunk;
        asked = 0;
        last.reset();
        const auto none = growWormsStreamed(W, H, c.D, windowFor, o, c.density, "flow", 4.0, nullptr, {},
                                            [&](solids::Solid&& s) { sunk.push_back(std::move(s)); });
        EXPECT_TRUE(none.empty());
        std::sort(sunk.begin(), sunk.end(), [](const solids::Solid& a, const solids::Solid& b) { return a.id < b.id; });
        expectSameWorms(sunk, expected);
        EXPECT_EQ(ss.born, ws.born);
        EXPECT_EQ(ss.tooClose, ws.tooClose);
        EXPECT_EQ(ss.leftVolume, ws.leftVolume);
        EXPECT_EQ(ss.dropped, ws.dropped);
        EXPECT_EQ(ss.keptStill, ws.keptStill);
        EXPECT_EQ(ss.seedsStill, ws.seedsStill);
        if (c.D > 8) {
            EXPECT_GT(ws.keptStill + ws.seedsStill, 0) << "the still part is exercised";
        }
        EXPECT_LE(held, c.K + 8);
        EXPECT_EQ(asked, c.D <= c.K + 8 ? 1 : 1 + (c.D - (c.K + 8) + c.K - 1) / c.K);
    }
}

TEST(StreamedWorms, RefuseAWindowThatMissesTheFramesTheSweepReads)
{
    const volume::Cube video = testVideo(32, 24, 20, false);
    GrowOptions o;
    o.separation = 4;
    // a window that starts at frame t instead of t - 1: the still mask and the flow pair need t - 1
    auto late = [&](int t) {
        const int first = t / 8 * 8;
        return GrowWindow{window(video, first, std::min(19, first + 7)), first};
    };
    try {
        growWormsStreamed(32, 24, 20, late, o, false, "flow");
        FAIL() << "a window without frame t - 1 was taken";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("the window for frame 8 holds 32x24 frames 8 to 15 (expected 32x24 frames 7 to 8)"),
                  std::string::npos)
            << e.what();
    }
    auto none = [&](int) { return GrowWindow{}; };
    EXPECT_THROW(growWormsStreamed(32, 24, 20, none, o, false, "flow"), ValueError);
    GrowOptions given = o;
    const StillMask still(video);
    given.still = &still;
    EXPECT_THROW(growWormsStreamed(32, 24, 20, late, given, false, "flow"), ValueError);
    auto noFlow = [&](int t) {
        auto w = std::make_shared<volume::Cube>();
        w->info = video.info;
        volume::setGrid(*w, volume::findGrid(video, volume::kColorField));
        (void)t;
        return GrowWindow{w, 0};
    };
    EXPECT_THROW(growWormsStreamed(32, 24, 20, noFlow, o, false, "flow"), ValueError);
}
