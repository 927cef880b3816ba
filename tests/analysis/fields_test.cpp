#include <cubist/analysis/fields.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"

#include <cmath>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::analysis;

namespace {
std::vector<float> frame(const volume::Cube& c, const std::string& f, int t)
{
    std::vector<float> v;
    volume::readFrame(c, f, t, v);
    return v;
}
double angleErrorDeg(double a, double b) // orientations are defined modulo 180 degrees
{
    double d = std::fmod(std::fabs(a - b), M_PI);
    return std::min(d, M_PI - d) * 180 / M_PI;
}
} // namespace

TEST(Importance, ConstantVideoIsExactlyZero)
{
    auto c = test::greyVideo(32, 24, 9, [](double, double, double) { return 0.42; });
    computeImportance(c);
    for (int t = 0; t < 9; ++t)
        for (float v : frame(c, kImportanceField, t)) ASSERT_EQ(v, 0.0f);
}

TEST(Importance, MovingEdgeConcentratesOnTheEdge)
{
    // A vertical edge at x = 20 + 2t: dark left, bright right.
    const int W = 64, H = 16, D = 12;
    auto edge = [](double x, double, double t) { return x >= 20 + 2 * t ? 0.9 : 0.1; };
    auto c = test::greyVideo(W, H, D, edge);
    FieldOptions o;
    computeImportance(c, o);
    double near = 0, total = 0;
    for (int t = 2; t < D - 2; ++t) {
        const auto f = frame(c, kImportanceField, t);
        const double e = 20 + 2 * t - 0.5;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const double v = f[std::size_t(y) * W + x];
                ASSERT_GE(v, 0.0);
                total += v;
                // within 3 sigma of all the smoothing, plus the edge's motion over sigma_t
                if (std::fabs(x - e) <= 3 * (o.derivativeSigma + o.spatialSigma) + 2 * 3 * o.temporalSigma) near += v;
            }
    }
    EXPECT_GT(total, 0);
    EXPECT_GT(near / total, 0.99);
    // Far from the edge it is (numerically) zero.
    const auto f = frame(c, kImportanceField, 6);
    EXPECT_LT(f[8 * W + 60], 1e-6);
}

TEST(Orientation, RotatedGratingRecoversItsAngleWithinTwoDegrees)
{
    const int W = 96, H = 96;
    for (double deg : {0.0, 17.0, 45.0, 71.0, 90.0, 133.0, 165.0}) {
        const double a = deg * M_PI / 180;
        // Stripes whose gradient points along a; the stroke runs along the stripes, a + 90.
        auto c = test::greyVideo(W, H, 3, [&](double x, double y, double) {
            return 0.5 + 0.4 * std::sin(2 * M_PI * (x * std::cos(a) + y * std::sin(a)) / 9.0);
        });
        computeOrientation(c);
        const auto ang = frame(c, kOrientationField, 1);
        const auto coh = frame(c, kCoherenceField, 1);
        double worst = 0;
        for (int y = 16; y < H - 16; y += 3)
            for (int x = 16; x < W - 16; x += 3) {
                const std::size_t i = std::size_t(y) * W + x;
                worst = std::max(worst, angleErrorDeg(ang[i], a + M_PI / 2));
                EXPECT_GT(coh[i], 0.9f);
                ASSERT_GE(ang[i], -M_PI / 2 - 1e-6);
                ASSERT_LE(ang[i], M_PI / 2 + 1e-6);
            }
        EXPECT_LT(worst, 2.0) << deg << " degrees";
    }
}

TEST(Orientation, FlatImageSaysUndefinedNotNaN)
{
    auto c = test::greyVideo(20, 10, 2, [](double, double, double) { return 0.3; });
    computeOrientation(c);
    for (float v : frame(c, kCoherenceField, 0)) ASSERT_EQ(v, 0.0f);
    for (float v : frame(c, kOrientationField, 1)) ASSERT_EQ(v, 0.0f);
}

TEST(Fields, DegenerateCubesGiveFiniteResults)
{
    struct Dims { int w, h, d; };
    for (Dims s : {Dims{1, 1, 1}, Dims{17, 1, 5}, Dims{1, 13, 5}, Dims{9, 7, 1}}) {
        auto c = test::greyVideo(s.w, s.h, s.d, [](double x, double y, double t) { return 0.1 * x + 0.05 * y + 0.02 * t; });
        ASSERT_NO_THROW(computeImportance(c)) << s.w << "x" << s.h << "x" << s.d;
        ASSERT_NO_THROW(computeOrientation(c)) << s.w << "x" << s.h << "x" << s.d;
        for (int t = 0; t < s.d; ++t)
            for (const char* f : {kImportanceField, kOrientationField, kCoherenceField})
                for (float v : frame(c, f, t)) ASSERT_TRUE(std::isfinite(v)) << f;
        if (s.w * s.h * s.d > 1) // the ramp varies wherever there is a neighbour
            for (float v : frame(c, kImportanceField, 0)) EXPECT_GT(v, 0.0f);
    }
}

TEST(Fields, OrientationNeedsAColourFieldImportanceTakesAFloatOne)
{
    // Importance is defined for any float field too (issue 14: scalarImportance's frames);
    // orientation needs colour, and a field the cube lacks is refused.
    auto c = test::greyVideo(8, 8, 2, [](double, double, double) { return 1; });
    computeImportance(c);
    FieldOptions o;
    o.field = kImportanceField;
    EXPECT_THROW(computeOrientation(c, o), ValueError);
    EXPECT_THROW(computeImportanceAndOrientation(c, o), ValueError);
    computeImportance(c, o); // the importance of the (constant 0) importance: 0
    for (float v : frame(c, kImportanceField, 1)) EXPECT_EQ(v, 0.0f);
    o.field = "nothing";
    EXPECT_THROW(computeImportance(c, o), ValueError);
}
