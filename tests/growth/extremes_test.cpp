// The grower at the extremes of its parameters: the home of the growth module's extremes tests.
// Separations and steps near zero once ran away (1e-15 grew 350,669 worms in 1 GB on a
// 64x48x30 cube; a step of 1e-9 was still running after a minute); now they are refused by
// name, and the work of what is allowed is estimated against the memory budget first.
#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/growth/grower.h>

#include <cmath>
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
