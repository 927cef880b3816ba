#include <cubist/analysis/sat.h>
#include <cubist/core/error.h>
#include <cubist/solids/kdtree.h>

#include "color_fixtures.h"

#include <cmath>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::solids;

namespace {
const int W = 64, H = 48, D = 40;
// A bright blob moving right over a faint floor: the balanced cuts follow it smoothly.
float blob(int x, int y, int t)
{
    const double cx = 16 + 0.8 * t, cy = 20 + 0.2 * t;
    return float(0.05 + std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / 60.0));
}
analysis::SummedAreaTable table(float (*f)(int, int, int))
{
    return analysis::SummedAreaTable::build(W, H, D, [&](int t, float* out) {
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) out[y * W + x] = f(x, y, t);
    });
}
std::array<double, 4> rect(const Solid& s, double t)
{
    return {s.track("x0").at(t), s.track("y0").at(t), s.track("x1").at(t), s.track("y1").at(t)};
}
} // namespace

TEST(KdTree, CellsOfEachDepthTileEveryFrameExactly)
{
    const auto sat = table(blob);
    KdTreeOptions o;
    o.depth = 5;
    const auto cells = buildKdTree(sat, nullptr, 24, o);
    ASSERT_EQ(cells.size(), std::size_t((1 << 6) - 2));
    for (double t : {0.0, 13.5, 39.0})
        for (int d = 1; d <= 5; ++d) {
            double area = 0;
            for (const auto& c : cells) {
                if (int(std::log2(c.id)) != d) continue;
                const auto r = rect(c, t);
                ASSERT_LE(r[0], r[2]);
                ASSERT_LE(r[1], r[3]);
                area += (r[2] - r[0]) * (r[3] - r[1]);
            }
            EXPECT_NEAR(area, double(W) * H, 1e-6) << "depth " << d << " t " << t;
            // No gaps or overlaps: every sample point lies in exactly one cell of the depth.
            for (double y = 0.37; y < H; y += 3.1)
                for (double x = 0.21; x < W; x += 2.9) {
                    int n = 0;
                    for (const auto& c : cells) {
                        if (int(std::log2(c.id)) != d) continue;
                        const auto r = rect(c, t);
                        n += x >= r[0] && x < r[2] && y >= r[1] && y < r[3];
                    }
                    ASSERT_EQ(n, 1) << "depth " << d << " t " << t << " at " << x << "," << y;
                }
        }
}

TEST(KdTree, CutsSplitSlabImportanceEqually)
{
    const auto sat = table(blob);
    KdTreeOptions o;
    o.depth = 3;
    o.slabHalfWidth = 3;
    const auto cells = buildKdTree(sat, nullptr, 24, o);
    double worst = 0;
    int checked = 0;
    for (const auto& c : cells) {
        if (!c.hasTrack("cut")) continue;
        const int axis = int(std::log2(c.id)) % 2;
        for (int t = 4; t < D - 4; ++t) {
            const auto r = rect(c, t);
            const double cut = c.track("cut").at(t);
            const double len = r[axis + 2] - r[axis];
            if (cut <= r[axis] + 0.11 * len || cut >= r[axis + 2] - 0.11 * len) continue; // held by the balance limit
            const double t0 = t - 3, t1 = t + 4;
            const double a = axis == 0 ? sat.boxSum(r[0], r[1], t0, cut, r[3], t1) : sat.boxSum(r[0], r[1], t0, r[2], cut, t1);
            const double all = sat.boxSum(r[0], r[1], t0, r[2], r[3], t1);
            worst = std::max(worst, std::fabs(2 * a - all) / all);
            ++checked;
        }
    }
    EXPECT_GT(checked, 50);
    EXPECT_LT(worst, 0.02); // within 2 % after the cut tracks are smoothed
}

TEST(KdTree, UniformOrZeroImportanceHalvesCells)
{
    for (float v : {1.0f, 0.0f}) {
        const auto sat = analysis::SummedAreaTable::build(W, H, D, [&](int, float* out) { std::fill(out, out + W * H, v); });
        KdTreeOptions o;
        o.depth = 2;
        const auto cells = buildKdTree(sat, nullptr, 24, o);
        for (const auto& c : cells)
            if (c.id == 2) {
                const auto r = rect(c, 20);
                EXPECT_NEAR(r[2], W / 2.0, 1e-4); // the first cut halves the frame
                EXPECT_NEAR(r[3], H, 1e-6);
            }
    }
}

TEST(KdTree, MeanColourAndBadInput)
{
    auto video = test::greyVideo(W, H, D, [](double x, double, double) { return x < 32 ? 0.2 : 0.8; });
    const auto sat = analysis::SummedAreaTable::build(W, H, D, [&](int, float* out) { std::fill(out, out + W * H, 1.0f); });
    KdTreeOptions o;
    o.depth = 1;
    const auto cells = buildKdTree(sat, &video, 24, o);
    ASSERT_EQ(cells.size(), 2u);
    EXPECT_NEAR(cells[0].track("r").at(10), 0.2, 1e-4); // left half
    EXPECT_NEAR(cells[1].track("g").at(10), 0.8, 1e-4); // right half
    o.depth = 0;
    EXPECT_THROW(buildKdTree(sat, nullptr, 24, o), ValueError);
    o.depth = 3;
    o.balance = 0.5;
    EXPECT_THROW(buildKdTree(sat, nullptr, 24, o), ValueError);
}
