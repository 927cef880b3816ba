// The grower at the extremes of its parameters: the home of the growth module's extremes tests.
// Separations and steps near zero once ran away (1e-15 grew 350,669 worms in 1 GB on a
// 64x48x30 cube; a step of 1e-9 was still running after a minute); now they are refused by
// name, and the work of what is allowed is estimated against the memory budget first.
#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/growth/grower.h>

#include <array>
#include <cmath>
#include <map>
#include <vector>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::growth;

namespace {
void expectRefused(const GrowOptions& o, VectorField& f, const std::string& part)
{
    try {
        growCurves(f, o);
        ADD_FAILURE() << "grew curves; expected an error naming " << part;
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
}
} // namespace

TEST(ExtremesGrowth, SeparationsAndStepsBelowTheirFloorAreRefusedByName)
{
    auto f = constantField({0.3, 0.1, 1}, 64, 48, 30);
    for (double sep : {1e-15, 0.0, -1.0, 0.49, std::nan("")}) {
        GrowOptions o;
        o.separation = sep;
        expectRefused(o, *f, "GrowOptions::separation");
    }
    for (double step : {1e-9, 0.0, 0.0099, 1.5, std::nan("")}) {
        GrowOptions o;
        o.step = step;
        expectRefused(o, *f, "GrowOptions::step");
    }
}

TEST(ExtremesGrowth, TheFloorsThemselvesGrow)
{
    auto f = constantField({0.3, 0.1, 1}, 24, 16, 4);
    GrowOptions o;
    o.separation = kMinSeparation;
    o.step = kMinStep;
    const auto curves = growCurves(*f, o);
    EXPECT_GT(curves.size(), 24u * 16u); // about 2 per voxel at half a voxel apart
    for (const auto& c : curves)
        for (const auto& p : c.xy) ASSERT_TRUE(std::isfinite(p[0]) && std::isfinite(p[1]));
}

TEST(ExtremesGrowth, TheWorkIsEstimatedBeforeItStarts)
{
    // 4096 x 4096 x 10^5 frames at half a voxel apart: about 1.3e8 curves a frame, far
    // beyond any budget; refused at once, before a single curve is seeded.
    auto f = constantField({0, 0, 1}, 4096, 4096, 100000);
    GrowOptions o;
    o.separation = kMinSeparation;
    expectRefused(o, *f, "growing curves 0.5 voxels apart through 4096x4096x100000");
    // The same budget holds the default separation on a normal video.
    auto small = constantField({0.5, 0, 1}, 64, 48, 30);
    EXPECT_FALSE(growCurves(*small, GrowOptions{}).empty());
}

namespace {
/// The least distance, over every frame, between points of two different curves on that
/// frame, where it is below `near`; INFINITY where no two come nearer (a grid of cells of side
/// `near`: every pair nearer than that lies in neighbouring cells).
double nearestPairBelow(const std::vector<Curve>& curves, int depth, double near)
{
    double best = INFINITY;
    for (int t = 0; t < depth; ++t) {
        std::map<std::pair<long long, long long>, std::vector<std::array<double, 2>>> grid;
        auto cell = [&](double v) { return (long long)std::floor(v / near); };
        for (const auto& c : curves)
            if (t >= c.t0 && t <= c.t1()) {
                const auto& q = c.xy[std::size_t(t - c.t0)];
                grid[{cell(q[0]), cell(q[1])}].push_back(q);
            }
        for (const auto& [k, pts] : grid)
            for (long long dx = -1; dx <= 1; ++dx)
                for (long long dy = -1; dy <= 1; ++dy) {
                    const auto it = grid.find({k.first + dx, k.second + dy});
                    if (it == grid.end()) continue;
                    for (std::size_t i = 0; i < pts.size(); ++i)
                        for (std::size_t j = 0; j < it->second.size(); ++j) {
                            if (it == grid.find(k) && j <= i) continue; // a pair once, never a point with itself
                            best = std::min(best, std::hypot(pts[i][0] - it->second[j][0], pts[i][1] - it->second[j][1]));
                        }
                }
    }
    return best < near ? best : INFINITY;
}
} // namespace

// Issue 14 ("Against VTK's streamlines"): VTK 9.1's vtkEvenlySpacedStreamlines2D crashed at
// 160x120 with separation 8, and at 640x480. The grower, on a swirling, time-varying field at
// those sizes and at separations from the floor to most of the frame, grows finite curves and
// holds what Jobard-Lefer promises: no two curves nearer on any frame than the test distance
// (testRatio x d_sep) at which one of them ends.
TEST(ExtremesGrowth, EverySeparationHoldsItsTestDistanceAt160x120And640x480)
{
    struct Case {
        int w, h, d;
        std::vector<double> seps;
    };
    int nearerThanDSep = 0; // cases whose curves come nearer than d_sep itself: the check sees pairs
    for (const Case& c : {Case{160, 120, 6, {kMinSeparation, 1.0, 3.0, 8.0, 40.0, 119.0}},
                          Case{640, 480, 3, {2.0, 8.0, 50.0, 479.0}}}) {
        SCOPED_TRACE(std::to_string(c.w) + "x" + std::to_string(c.h));
        auto f = functionField(
            [&](const Vec3& p) {
                return Vec3{2.5 * std::sin(p[1] / 17.0 + p[2] / 3.0), 2.5 * std::cos(p[0] / 13.0 - p[2] / 2.0), 1.0};
            },
            c.w, c.h, c.d);
        for (double sep : c.seps) {
            GrowOptions o;
            o.separation = sep;
            const auto curves = growCurves(*f, o);
            ASSERT_FALSE(curves.empty()) << c.w << "x" << c.h << " d_sep " << sep;
            for (const auto& cv : curves)
                for (const auto& p : cv.xy) ASSERT_TRUE(std::isfinite(p[0]) && std::isfinite(p[1]));
            if (curves.size() > 1) {
                EXPECT_GE(nearestPairBelow(curves, c.d, o.testRatio * sep), o.testRatio * sep - 1e-9)
                    << c.w << "x" << c.h << " d_sep " << sep << ", " << curves.size() << " curves";
                nearerThanDSep += std::isfinite(nearestPairBelow(curves, c.d, sep));
            }
        }
    }
    EXPECT_GE(nearerThanDSep, 4); // the swirl brings curves together until the test distance ends them
}
