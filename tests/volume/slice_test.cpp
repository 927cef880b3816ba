// Sampling against analytic volumes: exactness, accuracy order, geometry, determinism.
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include "cube_fixtures.h"

#include <cmath>
#include <gtest/gtest.h>
#include <random>
#include <tbb/global_control.h>

using namespace cubist;
using namespace cubist::volume;

namespace {
/// Options with `interp` and the rest at their defaults.
volume::SliceOptions by(volume::Interp interp)
{
    volume::SliceOptions o;
    o.interp = interp;
    return o;
}
double ramp(double x, double y, double z) { return 0.75 * x - 1.25 * y + 2.0 * z + 10; }
double smooth(double x, double y, double z)
{
    return std::sin(x / 4.0) * std::cos(y / 5.0) + 0.5 * std::sin(z / 3.0);
}
double rmsError(const Cube& c, const SliceGeometry& g, Interp mode, double (*f)(double, double, double))
{
    SliceOptions o;
    o.interp = mode;
    const Image img = sliceCube(c, g, o);
    double se = 0;
    long n = 0;
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) {
            const Vec3 p = g.pixelCenter(i, j);
            // Away from the border, where clamped taps would bias every method.
            if (p.x < 3 || p.y < 3 || p.z < 3 || p.x > c.info.width - 4 || p.y > c.info.height - 4 ||
                p.z > c.info.depth - 4)
                continue;
            const double e = img.at(i, j, 0) - f(p.x, p.y, p.z);
            se += e * e;
            ++n;
        }
    EXPECT_GT(n, 100);
    return std::sqrt(se / n);
}
} // namespace

TEST(Slice, TrilinearReproducesALinearRampExactly)
{
    const Cube c = test::analyticCube(40, 30, 20, ramp);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> ux(0, 39), uy(0, 29), uz(0, 19);
    for (int k = 0; k < 2000; ++k) {
        const Vec3 p{ux(rng), uy(rng), uz(rng)};
        // float voxels and weights: exact to float rounding of values near 60
        EXPECT_NEAR(sampleAt(c, "value", p, Interp::Linear)[0], ramp(p.x, p.y, p.z), 2e-5 * 64);
    }
    const auto g = resolvePlane(PlaneSpec::pointNormal({20, 15, 10}, {0.3, -0.2, 1}), c.info, 64, 48);
    const Image img = sliceCube(c, g, by(Interp::Linear));
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) {
            const Vec3 p = g.pixelCenter(i, j);
            if (p.x < 0 || p.y < 0 || p.z < 0 || p.x > 39 || p.y > 29 || p.z > 19) continue;
            ASSERT_NEAR(img.at(i, j, 0), ramp(p.x, p.y, p.z), 2e-3) << i << "," << j;
        }
}

TEST(Slice, CubicBeatsLinearBeatsNearestOnASmoothField)
{
    const Cube c = test::analyticCube(48, 40, 36, smooth);
    const auto g = resolvePlane(PlaneSpec::pointNormal({24, 20, 18}, {1, 0.5, 1}), c.info, 160, 160);
    const double en = rmsError(c, g, Interp::Nearest, smooth);
    const double el = rmsError(c, g, Interp::Linear, smooth);
    const double ec = rmsError(c, g, Interp::Cubic, smooth);
    EXPECT_LT(el, en);
    EXPECT_LT(ec, el / 3); // third- versus second-order accuracy at this sampling
}

TEST(Slice, NearestReturnsVoxelValuesAndCubicInterpolatesVoxels)
{
    const Cube c = test::analyticCube(10, 10, 10, smooth);
    for (int z : {0, 4, 9})
        for (int x : {0, 5, 9}) {
            const Vec3 p{double(x), 3.0, double(z)};
            const float v = float(smooth(x, 3, z));
            EXPECT_EQ(sampleAt(c, "value", p, Interp::Nearest)[0], v);
            EXPECT_NEAR(sampleAt(c, "value", p, Interp::Linear)[0], v, 1e-6);
            EXPECT_NEAR(sampleAt(c, "value", p, Interp::Cubic)[0], v, 1e-6); // Catmull-Rom interpolates
        }
}

TEST(Slice, ObliquePlaneLandsWhereGeometrySays)
{
    // One bright voxel; a plane through it at an odd angle must show it at the pixel whose
    // centre is nearest to it, and nowhere else.
    const Vec3 hot{13, 17, 9};
    const Cube c = test::analyticCube(32, 32, 24, [&](double x, double y, double z) {
        return (x == hot.x && y == hot.y && z == hot.z) ? 1.0 : 0.0;
    });
    const auto g = resolvePlane(PlaneSpec::pointNormal(hot, {0.4, -0.7, 1}), c.info);
    const Image img = sliceCube(c, g, by(Interp::Nearest));
    int lit = 0;
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) {
            // Lit exactly where the pixel centre falls in the voxel's nearest-neighbour cell.
            const Vec3 p = g.pixelCenter(i, j) - hot;
            const bool inCell = std::abs(p.x) < 0.5 && std::abs(p.y) < 0.5 && std::abs(p.z) < 0.5;
            ASSERT_EQ(img.at(i, j, 0) > 0.5f, inCell) << i << "," << j;
            lit += inCell;
        }
    EXPECT_GE(lit, 1); // the plane passes through the voxel centre, so its pixel is lit
}

TEST(Slice, OutsideIsZeroWithZeroAlphaAndChannelsAreNamed)
{
    Cube c = test::analyticCube(8, 8, 8, [](double, double, double) { return 2.0; }, "density");
    const auto g = resolvePlane(PlaneSpec::threePoints({-8, 0, 4}, {8, 0, 4}, {-8, 8, 4}), c.info, 16, 8);
    SliceOptions o;
    o.alpha = true;
    const Image img = sliceCube(c, g, o);
    ASSERT_EQ(img.channels, (std::vector<std::string>{"density", "A"}));
    EXPECT_EQ(img.at(0, 3, 0), 0.0f); // x = -7.5: outside
    EXPECT_EQ(img.at(0, 3, 1), 0.0f);
    EXPECT_EQ(img.at(15, 3, 0), 2.0f);
    EXPECT_EQ(img.at(15, 3, 1), 1.0f);
}

TEST(Slice, ExtraFieldsBecomeNamedChannels)
{
    Cube c = test::analyticCube(8, 8, 8, ramp, "a");
    const Cube other = test::analyticCube(8, 8, 8, smooth, "b");
    setGrid(c, findGrid(other, "b"));
    SliceOptions o;
    o.field = "a";
    o.extra = {"b"};
    const Image img = sliceCube(c, resolvePlane(PlaneSpec::time(3), c.info), o);
    ASSERT_EQ(img.channels, (std::vector<std::string>{"a", "b"}));
    EXPECT_FLOAT_EQ(img.at(2, 5, 1), float(smooth(2, 5, 3)));
}

TEST(Slice, DeterministicAcrossThreadCounts)
{
    const Cube c = test::analyticCube(64, 48, 32, smooth);
    const auto g = resolvePlane(PlaneSpec::pointNormal({32, 24, 16}, {1, 1, 2}), c.info, 200, 150);
    Image one, many;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = sliceCube(c, g, by(Interp::Cubic));
    }
    many = sliceCube(c, g, by(Interp::Cubic));
    EXPECT_EQ(one.data, many.data);
}

TEST(Slice, WindowCoversEveryTapAndNoMore)
{
    const Cube c = test::analyticCube(32, 32, 64, ramp);
    const auto g = resolvePlane(PlaneSpec::time(40.5), c.info);
    const VoxelBox lin = sliceWindow({g}, c.info, Interp::Linear);
    EXPECT_EQ(lin.min[2], 40);
    EXPECT_EQ(lin.max[2], 41);
    const VoxelBox cub = sliceWindow({g}, c.info, Interp::Cubic);
    EXPECT_EQ(cub.min[2], 39);
    EXPECT_EQ(cub.max[2], 42);
    const VoxelBox nn = sliceWindow({resolvePlane(PlaneSpec::time(40.6), c.info)}, c.info, Interp::Nearest);
    EXPECT_LE(nn.min[2], 41);
    EXPECT_GE(nn.max[2], 41);
}
