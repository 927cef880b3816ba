#include <cubist/core/error.h>
#include <cubist/solids/shards.h>

#include "test_support.h"

#include <cmath>
#include <fstream>
#include <gtest/gtest.h>
#include <random>

using namespace cubist;
using namespace cubist::solids;

namespace {
CuttingSurface line(double cx, double cy, double dx, double dy)
{
    return CuttingSurface{{CuttingLineKey{0, {cx, cy}, {dx, dy}}}};
}
bool inside(const ShardPolygon& p, const Point2& q)
{
    int pos = 0, neg = 0;
    for (std::size_t i = 0; i < p.vertices.size(); ++i) {
        const auto& a = p.vertices[i];
        const auto& b = p.vertices[(i + 1) % p.vertices.size()];
        const double c = (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]);
        pos += c > 1e-9;
        neg += c < -1e-9;
    }
    return pos == 0 || neg == 0;
}
void expectTiling(const std::vector<CuttingSurface>& lines, double W, double H, double t, const std::string& what)
{
    const auto shards = shardsAt(lines, W, H, t);
    double area = 0;
    for (const auto& s : shards) {
        EXPECT_GT(s.area, 0) << what;
        area += s.area;
    }
    EXPECT_NEAR(area, W * H, 1e-9 * W * H) << what;
    // No gaps, no overlaps, and each point's bit code names the shard that holds it.
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> ux(0, W), uy(0, H);
    for (int k = 0; k < 400; ++k) {
        const Point2 p{ux(rng), uy(rng)};
        int n = 0;
        std::uint64_t holder = 0;
        for (const auto& s : shards)
            if (inside(s, p)) ++n, holder = s.id;
        ASSERT_GE(n, 1) << what << " gap at " << p[0] << "," << p[1];
        if (n == 1) {
            EXPECT_EQ(holder, shardIdAt(lines, t, p)) << what;
        }
        ASSERT_LE(n, 2) << what; // on a shared edge a point may touch two shards, never more
    }
}
} // namespace

TEST(Shards, RandomLineSetsTileTheFrame)
{
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> ux(0, 320), uy(0, 240), ua(0, M_PI);
    for (int trial = 0; trial < 20; ++trial) {
        std::vector<CuttingSurface> lines;
        for (int i = 0; i < 1 + trial % 12; ++i) {
            const double a = ua(rng);
            lines.push_back(line(ux(rng), uy(rng), std::cos(a), std::sin(a)));
        }
        expectTiling(lines, 320, 240, 0, "trial " + std::to_string(trial));
    }
}

TEST(Shards, DegenerateLinesAreHandled)
{
    const std::vector<std::vector<CuttingSurface>> cases = {
        {line(100, 50, 1, 0), line(100, 90, 1, 0), line(5, 50, -3, 0)},  // parallel, and coincident (opposite sense)
        {line(0, 0, 1, 1), line(320, 0, -1, 1)},                          // through corners
        {line(160, 120, 1, 1e-9), line(160, 120, 1, -1e-9)},              // nearly parallel, crossing inside
        {line(0, 120, 0, 1), line(320, 120, 0, 1)},                       // along the frame's edges
        {line(160, 0, 1, 0)},                                             // along the top edge
    };
    for (std::size_t k = 0; k < cases.size(); ++k) expectTiling(cases[k], 320, 240, 0, "case " + std::to_string(k));
    // Two lines crossing in the middle make four shards with the four bit codes.
    const auto four = shardsAt({line(160, 120, 1, 0), line(160, 120, 0, 1)}, 320, 240, 0);
    ASSERT_EQ(four.size(), 4u);
    for (std::uint64_t id = 0; id < 4; ++id) EXPECT_EQ(four[id].id, id);
    for (const auto& s : four) EXPECT_NEAR(s.area, 160 * 120, 1e-6);
}

TEST(Shards, KeyframedLinesInterpolateAndIdsAreStable)
{
    // A vertical line sweeping right between frames 10 and 30, held outside.
    CuttingSurface sweep{{CuttingLineKey{10, {100, 120}, {0, 1}}, CuttingLineKey{30, {200, 120}, {0, 1}}}};
    Point2 c, d;
    sweep.at(0, c, d);
    EXPECT_DOUBLE_EQ(c[0], 100);
    sweep.at(20, c, d);
    EXPECT_DOUBLE_EQ(c[0], 150);
    sweep.at(99, c, d);
    EXPECT_DOUBLE_EQ(c[0], 200);
    const std::vector<CuttingSurface> lines{sweep, line(0, 60, 1, 0)};
    const Point2 far{20, 200}; // never crossed by the sweep
    const auto id0 = shardIdAt(lines, 0, far);
    for (double t = 0; t <= 40; t += 0.5) {
        EXPECT_EQ(shardIdAt(lines, t, far), id0) << t;
        expectTiling(lines, 320, 240, t, "t " + std::to_string(t));
    }
    // A point the line sweeps over changes shard, and the shard of its id exists then.
    EXPECT_NE(shardIdAt(lines, 10, {150, 200}), shardIdAt(lines, 30, {150, 200}));
}

TEST(Shards, CuttingLineFilesAndTheirErrors)
{
    test::TempDir d;
    { std::ofstream(d / "ok.json") << R"({"lines": [{"keys": [{"frame": 5, "center": [10, 20], "direction": [1, 2]},
                                                          {"frame": 0, "center": [30, 20], "direction": [1, 0]}]}]})"; }
    const auto lines = readCuttingLines(d / "ok.json", 64, 48);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0].keys.front().frame, 0); // sorted
    auto bad = [&](const std::string& text, const std::string& part) {
        { std::ofstream(d / "bad.json") << text; }
        try {
            readCuttingLines(d / "bad.json", 64, 48);
            ADD_FAILURE() << text;
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
        }
    };
    bad("", "not valid JSON");
    bad(R"({"lines": []})", "at least one line");
    bad(R"({"lines": [{"keys": []}]})", "line 0: needs at least one key");
    bad(R"({"lines": [{"keys": [{"frame": 0, "center": [1, 1], "direction": [0, 0]}]}]})", "zero length");
    // (A centre outside the frame is a line entering from outside, allowed since issue 10;
    // only centres beyond +-10^6 are refused.)
    bad(R"({"lines": [{"keys": [{"frame": 0, "center": [2e6, 1], "direction": [1, 0]}]}]})", "expected components within +-1000000");
    EXPECT_THROW(readCuttingLines(d / "missing.json", 64, 48), IoError);
}

TEST(Shards, FlowFollowsTranslatingAndTurningLines)
{
    // A horizontal line moving down 1 px a frame: everywhere it bounds, the flow is (0, 1).
    CuttingSurface down{{CuttingLineKey{0, {160, 100}, {1, 0}}, CuttingLineKey{50, {160, 150}, {1, 0}}}};
    const std::vector<CuttingSurface> one{down};
    const auto sh = shardsAt(one, 320, 240, 10);
    for (const Point2 p : {Point2{20, 30}, Point2{300, 200}, Point2{160, 111}}) {
        const auto f = shardFlow(one, sh, 10, p);
        EXPECT_NEAR(f[0], 0, 1e-12);
        EXPECT_NEAR(f[1], 1, 1e-12);
    }
    // Add a still vertical line: the flow is a weighted mean of (0, 1) and (0, 0), nearer
    // the moving line's velocity close to it.
    const std::vector<CuttingSurface> two{down, line(200, 120, 0, 1)};
    const auto sh2 = shardsAt(two, 320, 240, 10);
    const auto nearMoving = shardFlow(two, sh2, 10, {100, 112});
    const auto nearStill = shardFlow(two, sh2, 10, {198, 40});
    EXPECT_GT(nearMoving[1], 0.8);
    EXPECT_LT(nearStill[1], 0.2);
    EXPECT_GE(nearStill[1], 0.0);
    // A line turning about its centre moves points on either side in opposite directions.
    CuttingSurface turn{{CuttingLineKey{0, {160, 120}, {1, 0}}, CuttingLineKey{10, {160, 120}, {1, 0.5}}}};
    const std::vector<CuttingSurface> t1{turn};
    const auto sh3 = shardsAt(t1, 320, 240, 2);
    const auto right = shardFlow(t1, sh3, 2, {260, 119}), left = shardFlow(t1, sh3, 2, {60, 119});
    EXPECT_GT(right[1], 0);
    EXPECT_LT(left[1], 0);
}

TEST(Shards, SolidsRecordEveryShardOverItsInterval)
{
    // A line sweeping across the frame between frames 0 and 20 and a fixed one: the sweep
    // makes shards appear and vanish.
    CuttingSurface sweep{{CuttingLineKey{0, {10, 120}, {0, 1}}, CuttingLineKey{20, {310, 120}, {0, 1}}}};
    const std::vector<CuttingSurface> lines{sweep, line(160, 120, 1, 0)};
    const auto solids = shardSolids(lines, 320, 240, 25, [](double x, double, double) {
        return std::array<float, 3>{float(x / 320), 0, 0};
    });
    ASSERT_EQ(solids.size(), 4u);
    for (const auto& s : solids) {
        EXPECT_EQ(s.kind, SolidKind::Shard);
        EXPECT_GE(s.t1, s.t0);
        for (int t = int(s.t0); t <= int(s.t1); ++t) {
            // the centroid of a present shard lies in it: its id is the shard's
            if (s.track("present").at(t) > 0.99) {
                EXPECT_EQ(shardIdAt(lines, t, {s.track("cx").at(t), s.track("cy").at(t)}), s.id) << s.id << " t " << t;
            }
        }
    }
    double total = 0;
    for (const auto& s : solids) total += s.track("present").at(12) > 0.5 ? s.track("area").at(12) : 0;
    EXPECT_NEAR(total, 320.0 * 240, 320.0 * 240 * 0.02);
}

TEST(Shards, LinesMayEnterFromOutsideTheFrame)
{
    // Issue 10: a line whose centre lies outside the frame is natural (a mosaic's edge, a
    // sweep that starts off-screen). One entering from the left, one missing the frame
    // entirely, and one whose centre moves from far outside to inside: the shards still
    // cover every pixel exactly once, and the flow stays finite.
    test::TempDir d;
    test::spit(d / "out.json", R"({"lines": [
        {"keys": [{"frame": 0, "center": [-40, 20], "direction": [1, 0.4]}]},
        {"keys": [{"frame": 0, "center": [500, -300], "direction": [1, 0]}]},
        {"keys": [{"frame": 0, "center": [-1000, 24], "direction": [0.2, 1]}, {"frame": 9, "center": [30, 24], "direction": [0.2, 1]}]}]})");
    const auto lines = readCuttingLines(d / "out.json", 64, 48);
    ASSERT_EQ(lines.size(), 3u);
    for (int t = 0; t < 10; ++t) expectTiling(lines, 64, 48, t, "frame " + std::to_string(t));
    // Frame 0: the third line is far outside, so only the first cuts: two shards. Frame 9:
    // it crosses the frame too.
    EXPECT_EQ(shardsAt(lines, 64, 48, 0).size(), 2u);
    EXPECT_GE(shardsAt(lines, 64, 48, 9).size(), 3u);
    for (int t = 0; t < 9; ++t) {
        const auto sh = shardsAt(lines, 64, 48, t);
        for (const auto& p : std::vector<Point2>{{1, 1}, {32, 24}, {63, 47}}) {
            const auto v = shardFlow(lines, sh, t, p);
            EXPECT_TRUE(std::isfinite(v[0]) && std::isfinite(v[1])) << t;
        }
    }
}
