// The volume module at the extremes of double precision: the home of its extreme-value tests.
// Plane normals and up vectors are directions at any scale: (1e300, 1e300, 1e300) is the same
// plane as (1, 1, 1), and (1e-150, 0, 1e-150) the same as (1, 0, 1).
#include <cubist/core/error.h>
#include <cubist/volume/plane.h>

#include <cmath>
#include <gtest/gtest.h>
#include <limits>

using namespace cubist;
using namespace cubist::volume;

namespace {
CubeInfo cube()
{
    CubeInfo i;
    i.width = 32;
    i.height = 24;
    i.depth = 10;
    return i;
}
void expectSame(const SliceGeometry& a, const SliceGeometry& b)
{
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(a.origin[k], b.origin[k], 1e-9);
        EXPECT_NEAR(a.du[k], b.du[k], 1e-12);
        EXPECT_NEAR(a.dv[k], b.dv[k], 1e-12);
    }
}
const Vec3 kCentre{15.5, 11.5, 4.5};
} // namespace

TEST(ExtremesPlane, HugeAndTinyNormalsAreDirections)
{
    expectSame(resolvePlane(PlaneSpec::pointNormal(kCentre, {1e300, 1e300, 1e300}), cube()),
               resolvePlane(PlaneSpec::pointNormal(kCentre, {1, 1, 1}), cube()));
    expectSame(resolvePlane(PlaneSpec::pointNormal(kCentre, {1e-150, 0, 1e-150}), cube()),
               resolvePlane(PlaneSpec::pointNormal(kCentre, {1, 0, 1}), cube()));
    const double denormal = std::numeric_limits<double>::denorm_min();
    expectSame(resolvePlane(PlaneSpec::pointNormal(kCentre, {0, 0, denormal}), cube()),
               resolvePlane(PlaneSpec::pointNormal(kCentre, {0, 0, 1}), cube()));
    const double big = std::numeric_limits<double>::max();
    expectSame(resolvePlane(PlaneSpec::pointNormal(kCentre, {big, -big, big}), cube()),
               resolvePlane(PlaneSpec::pointNormal(kCentre, {1, -1, 1}), cube()));
}

TEST(ExtremesPlane, HugeAndTinyUpVectorsToo)
{
    expectSame(resolvePlane(PlaneSpec::pointNormal(kCentre, {0, 0, 1}, {0, -1e300, 0}), cube()),
               resolvePlane(PlaneSpec::pointNormal(kCentre, {0, 0, 1}, {0, -1, 0}), cube()));
    expectSame(resolvePlane(PlaneSpec::pointNormal(kCentre, {1, 0, 1}, {1e-200, -1e-200, 0}), cube()),
               resolvePlane(PlaneSpec::pointNormal(kCentre, {1, 0, 1}, {1, -1, 0}), cube()));
    // Parallel stays parallel at any scale.
    EXPECT_THROW(resolvePlane(PlaneSpec::pointNormal(kCentre, {0, 0, 1}, {0, 0, 1e-300}), cube()), ValueError);
}

TEST(ExtremesPlane, OnlyZeroAndNonFiniteAreNotDirections)
{
    const double inf = std::numeric_limits<double>::infinity();
    for (Vec3 n : {Vec3{0, 0, 0}, Vec3{inf, 0, 0}, Vec3{0, std::nan(""), 1}}) {
        try {
            resolvePlane(PlaneSpec::pointNormal(kCentre, n), cube());
            ADD_FAILURE() << n.x << "," << n.y << "," << n.z << " was taken as a direction";
        } catch (const ValueError& e) {
            EXPECT_NE(std::string(e.what()).find("plane normal"), std::string::npos) << e.what();
        }
    }
}
