// The time-sweeping evenly spaced grower against analytic fields.
#include <cubist/core/error.h>
#include <cubist/growth/grower.h>

#include "color_fixtures.h"
#include "cube_fixtures.h"

#include <cmath>
#include <gtest/gtest.h>
#include <limits>
#include <map>

using namespace cubist;
using namespace cubist::growth;

namespace {
/// Positions of all curves alive at frame t.
std::vector<std::array<double, 2>> at(const std::vector<Curve>& cs, int t)
{
    std::vector<std::array<double, 2>> p;
    for (const auto& c : cs)
        if (t >= c.t0 && t <= c.t1()) p.push_back(c.xy[t - c.t0]);
    return p;
}
double minPairDistance(const std::vector<std::array<double, 2>>& p)
{
    double m = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::size_t j = i + 1; j < p.size(); ++j)
            m = std::min(m, std::hypot(p[i][0] - p[j][0], p[i][1] - p[j][1]));
    return m;
}
} // namespace

TEST(Grower, ConstantFieldGivesStraightEvenlySpacedCurves)
{
    auto f = constantField({1.0, 0.5, 1.0}, 96, 64, 30);
    GrowOptions o;
    o.separation = 6;
    GrowStats st;
    const auto curves = growCurves(*f, o, &st);
    ASSERT_GT(curves.size(), 50u);
    for (const auto& c : curves)
        for (std::size_t i = 0; i < c.xy.size(); ++i) { // straight, moving with the field
            ASSERT_NEAR(c.xy[i][0] - c.xy[0][0], 1.0 * i, 1e-9);
            ASSERT_NEAR(c.xy[i][1] - c.xy[0][1], 0.5 * i, 1e-9);
        }
    // Evenly spaced, the stated tolerance: every point's nearest neighbour lies within
    // [testRatio * d_sep, 1.5 * d_sep] (interior points; the frame edge has no neighbour beyond).
    for (int t : {0, 10, 29}) {
        const auto p = at(curves, t);
        for (std::size_t i = 0; i < p.size(); ++i) {
            if (p[i][0] < 8 || p[i][1] < 8 || p[i][0] > 88 || p[i][1] > 56) continue;
            double nn = 1e9;
            for (std::size_t j = 0; j < p.size(); ++j)
                if (j != i) nn = std::min(nn, std::hypot(p[i][0] - p[j][0], p[i][1] - p[j][1]));
            EXPECT_GE(nn, o.testRatio * o.separation - 1e-9) << "frame " << t;
            EXPECT_LE(nn, 1.5 * o.separation) << "frame " << t;
        }
    }
    EXPECT_GT(st.leftVolume, 0); // curves leave through the frame's edges and new ones are born
    EXPECT_GT(st.born, std::int64_t(curves.size()) / 2);
}

TEST(Grower, MinimumSeparationNeverBelowTheThreshold)
{
    // A converging swirl: curves crowd together and must end before they get too close.
    const double cx = 40, cy = 30;
    auto f = functionField([&](const Vec3& p) {
        const double dx = p.x - cx, dy = p.y - cy;
        return Vec3{-0.08 * dy - 0.05 * dx, 0.08 * dx - 0.05 * dy, 1.0};
    }, 80, 60, 40);
    GrowOptions o;
    o.separation = 5;
    o.integrator = Integrator::RK4;
    GrowStats st;
    const auto curves = growCurves(*f, o, &st);
    for (int t = 0; t < 40; ++t) EXPECT_GE(minPairDistance(at(curves, t)), o.testRatio * o.separation) << t;
    EXPECT_GT(st.tooClose, 0);
}

TEST(Grower, HigherOrderIntegratorsFollowARotationMoreClosely)
{
    // Rigid rotation about the frame's centre: exact paths are circles.
    const double cx = 50, cy = 50, w = 0.06;
    auto f = functionField([&](const Vec3& p) { return Vec3{-w * (p.y - cy), w * (p.x - cx), 1.0}; }, 100, 100, 60);
    std::map<Integrator, double> err;
    for (Integrator m : {Integrator::Euler, Integrator::RK2, Integrator::RK4}) {
        GrowOptions o;
        o.separation = 12;
        o.integrator = m;
        const auto curves = growCurves(*f, o);
        double worst = 0;
        for (const auto& c : curves) {
            const double r0x = c.xy[0][0] - cx, r0y = c.xy[0][1] - cy;
            for (std::size_t i = 0; i < c.xy.size(); ++i) {
                const double a = w * i, ex = cx + r0x * std::cos(a) - r0y * std::sin(a), ey = cy + r0x * std::sin(a) + r0y * std::cos(a);
                worst = std::max(worst, std::hypot(c.xy[i][0] - ex, c.xy[i][1] - ey));
            }
        }
        err[m] = worst;
    }
    EXPECT_LT(err[Integrator::RK2], err[Integrator::Euler] / 10);
    EXPECT_LT(err[Integrator::RK4], err[Integrator::RK2] / 10);
    EXPECT_LT(err[Integrator::RK4], 1e-4);
}

TEST(Grower, ImportanceMakesCurvesDenser)
{
    // Importance 1 on the left half of the frame, 0 on the right.
    auto imp = test::analyticCube(80, 40, 4, [](double x, double, double) { return x < 40 ? 1.0 : 0.0; }, "importance");
    auto f = constantField({0, 0, 1}, 80, 40, 4);
    GrowOptions o;
    o.separation = 8;
    o.minSeparation = 3;
    o.importance = &imp;
    const auto p = at(growCurves(*f, o), 2);
    int left = 0, right = 0; // away from the boundary between the halves
    for (const auto& q : p) {
        if (q[0] < 38) ++left;
        if (q[0] > 42) ++right;
    }
    EXPECT_GT(left, 4 * right);
}

TEST(Grower, DeterministicAndBadInput)
{
    auto f = functionField([](const Vec3& p) { return Vec3{0.3 * std::sin(p.y / 7), 0.2, 1}; }, 50, 40, 12);
    const auto a = growCurves(*f), b = growCurves(*f);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].xy, b[i].xy);

    GrowOptions o;
    o.separation = 0;
    EXPECT_THROW(growCurves(*f, o), ValueError);
    o.separation = 51;
    EXPECT_THROW(growCurves(*f, o), ValueError);
    o.separation = 8;
    o.step = 0;
    EXPECT_THROW(growCurves(*f, o), ValueError);
    auto still = constantField({1, 0, 0}, 20, 20, 5); // no time component
    try {
        growCurves(*still);
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("positive time component"), std::string::npos) << e.what();
    }
    auto nan = constantField({std::nan(""), 0, 1}, 20, 20, 5);
    EXPECT_THROW(growCurves(*nan), ValueError);
    auto c = test::analyticCube(8, 8, 8, [](double, double, double) { return 1; });
    EXPECT_THROW(gridField(c, "value"), ValueError); // not a vec3 field
}

TEST(Grower, GridFieldAndWormsSampleTheCube)
{
    auto video = test::greyVideo(48, 32, 10, [](double x, double, double) { return x / 48.0; });
    // A flow grid (1, 0, 1) stored in the cube, as the analysis module stores optical flow.
    {
        volume::Cube flow = test::analyticCube(48, 32, 10, [](double, double, double) { return 0; });
        volume::detail::SlabBuilder b(48, 32, 3, "flow", "test");
        std::vector<float> s(48 * 32 * 3);
        for (std::size_t i = 0; i < s.size(); i += 3) s[i] = 1, s[i + 1] = 0, s[i + 2] = 1;
        for (int t = 0; t < 10; ++t) b.addSlice(s.data());
        volume::setGrid(video, b.finish());
    }
    auto f = gridField(video, "flow");
    GrowOptions o;
    o.separation = 6;
    const auto curves = growCurves(*f, o);
    ASSERT_FALSE(curves.empty());
    const auto worms = makeWorms(curves, &video);
    ASSERT_EQ(worms.size(), curves.size());
    for (std::size_t k = 0; k < worms.size(); ++k) {
        const auto& w = worms[k];
        const auto& c = curves[k];
        EXPECT_EQ(w.t0, c.t0);
        EXPECT_EQ(w.t1, c.t1());
        for (std::size_t i = 0; i < c.xy.size(); ++i) {
            const double t = c.t0 + double(i);
            EXPECT_NEAR(w.track("x").at(t), c.xy[i][0], 1e-6);
            // colour follows the grey ramp x / 48 along the curve
            EXPECT_NEAR(w.track("r").at(t), c.xy[i][0] / 48.0, 0.03);
        }
    }
}

TEST(Worms, ConstantAndKeyframedPositions)
{
    const auto still = constantCurve(12.5, 7.25, 3, 20, 5);
    const auto keyed = keyframedCurve({{30, 40, 10}, {10, 0, 0}, {20, 20, 30}}, 0, 40, 6);
    const auto worms = makeWorms({still, keyed}, nullptr, 1.0);
    ASSERT_EQ(worms.size(), 2u);
    for (double t = 3; t <= 20; t += 0.5) {
        EXPECT_NEAR(worms[0].track("x").at(t), 12.5, 1e-9);
        EXPECT_NEAR(worms[0].track("y").at(t), 7.25, 1e-9);
    }
    const auto& kx = worms[1].track("x");
    const auto& ky = worms[1].track("y");
    EXPECT_NEAR(kx.at(5), 0, 0.05);   // held before the first key
    EXPECT_NEAR(kx.at(15), 10, 0.05); // linear between keys
    EXPECT_NEAR(ky.at(15), 15, 0.05);
    EXPECT_NEAR(ky.at(25), 20, 0.05);
    EXPECT_NEAR(kx.at(38), 40, 0.05); // held after the last key
    EXPECT_THROW(keyframedCurve({}, 0, 5), ValueError);
    EXPECT_THROW(keyframedCurve({{0, 1, std::nan("")}}, 0, 5), ValueError);
    EXPECT_THROW(constantCurve(1, 1, 5, 4), ValueError);
}

TEST(Grower, WormsGrowAlongTheShardFlow)
{
    // The paper's source of worms: one cutting line sweeping down 0.5 px a frame drags them.
    solids::CuttingSurface down{{solids::CuttingLineKey{0, {80, 20}, {1, 0}}, solids::CuttingLineKey{40, {80, 40}, {1, 0}}}};
    auto f = shardFlowField({down}, 160, 120, 40);
    GrowOptions o;
    o.separation = 10;
    const auto curves = growCurves(*f, o);
    ASSERT_FALSE(curves.empty());
    for (const auto& c : curves)
        for (std::size_t i = 1; i < c.xy.size(); ++i) {
            ASSERT_NEAR(c.xy[i][1] - c.xy[i - 1][1], 0.5, 1e-9);
            ASSERT_NEAR(c.xy[i][0], c.xy[0][0], 1e-9);
        }
    EXPECT_THROW(shardFlowField({}, 16, 16, 4), ValueError);
}
