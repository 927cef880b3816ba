#include <cubist/core/error.h>
#include <cubist/volume/plane.h>

#include "test_support.h"

#include <fstream>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::volume;

namespace {
CubeInfo dims(int w, int h, int d)
{
    CubeInfo i;
    i.width = w;
    i.height = h;
    i.depth = d;
    return i;
}
void expectNear(Vec3 a, Vec3 b, double tol = 1e-9)
{
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}
} // namespace

TEST(Plane, TimeSliceHitsVoxelCentres)
{
    const auto g = resolvePlane(PlaneSpec::time(7), dims(32, 24, 10));
    EXPECT_EQ(g.width, 32);
    EXPECT_EQ(g.height, 24);
    expectNear(g.pixelCenter(0, 0), {0, 0, 7});
    expectNear(g.pixelCenter(31, 23), {31, 23, 7});
    const auto half = resolvePlane(PlaneSpec::time(7), dims(32, 24, 10), 16, 0);
    EXPECT_EQ(half.height, 12); // square pixels kept
    expectNear(half.pixelCenter(0, 0), {0.5, 0.5, 7});
}

TEST(Plane, XtAndYtSlicesPutTimeWhereDocumented)
{
    const auto xt = resolvePlane(PlaneSpec::xt(5), dims(32, 24, 10));
    EXPECT_EQ(xt.width, 32);
    EXPECT_EQ(xt.height, 10);
    expectNear(xt.pixelCenter(3, 9), {3, 5, 9}); // x across, t down
    const auto yt = resolvePlane(PlaneSpec::yt(6), dims(32, 24, 10));
    EXPECT_EQ(yt.width, 10);
    EXPECT_EQ(yt.height, 24);
    expectNear(yt.pixelCenter(9, 4), {6, 4, 9}); // t across, y down
}

TEST(Plane, PointNormalAxesAreRightHandedAndFitTheCube)
{
    // The normal (0,0,1) with the default up gives the ordinary frame.
    const auto g = resolvePlane(PlaneSpec::pointNormal({15.5, 11.5, 3}, {0, 0, 1}), dims(32, 24, 10));
    EXPECT_EQ(g.width, 32);
    EXPECT_EQ(g.height, 24);
    expectNear(g.pixelCenter(0, 0), {0, 0, 3});
    // An oblique plane: every pixel centre lies on the plane, and pixels are square and unit.
    const Vec3 c{16, 12, 5}, n{1, 0, 1};
    const auto o = resolvePlane(PlaneSpec::pointNormal(c, n), dims(32, 24, 10));
    for (int j : {0, o.height - 1})
        for (int i : {0, o.width - 1}) EXPECT_NEAR(dot(o.pixelCenter(i, j) - c, n), 0.0, 1e-9);
    EXPECT_NEAR(length(o.du), length(o.dv), 0.05);
    EXPECT_NEAR(dot(o.du, o.dv), 0.0, 1e-12);
    EXPECT_GT(dot(cross(o.du, o.dv), n), 0); // right x down = normal
    EXPECT_NEAR(o.dv.y, length(o.dv), 1e-12); // default up is -y, so down is +y
    EXPECT_THROW(resolvePlane(PlaneSpec::pointNormal(c, {0, 0, 0}), dims(4, 4, 4)), ValueError);
    EXPECT_THROW(resolvePlane(PlaneSpec::pointNormal(c, {0, 0, 1}, {0, 0, 5}), dims(4, 4, 4)), ValueError);
}

TEST(Plane, ThreePointsSpanTheOutputCorners)
{
    const Vec3 p0{0, 0, 0}, p1{10, 0, 10}, p2{0, 8, 0};
    const auto g = resolvePlane(PlaneSpec::threePoints(p0, p1, p2), dims(32, 24, 10), 20, 16);
    expectNear(g.origin, p0);
    expectNear(g.origin + 20.0 * g.du, p1);
    expectNear(g.origin + 16.0 * g.dv, p2);
    EXPECT_THROW(resolvePlane(PlaneSpec::threePoints(p0, {1, 1, 1}, {2, 2, 2}), dims(4, 4, 4)), ValueError);
}

TEST(Plane, KeysInterpolateLinearlyAndHoldOutside)
{
    test::TempDir d;
    {
        std::ofstream(d / "k.json") << R"({"frames": 12, "keys": [
            {"frame": 8, "time": 9},
            {"frame": 2, "time": 1}]})";
    }
    int frames = 0;
    const auto keys = readPlaneKeys(d / "k.json", frames);
    EXPECT_EQ(frames, 12);
    ASSERT_EQ(keys.size(), 2u);
    EXPECT_EQ(keys[0].frame, 2); // sorted
    const CubeInfo di = dims(16, 12, 10);
    EXPECT_NEAR(interpolatePlane(keys, 0, di, 0, 0).pixelCenter(0, 0).z, 1, 1e-9);
    EXPECT_NEAR(interpolatePlane(keys, 5, di, 0, 0).pixelCenter(0, 0).z, 5, 1e-9);
    EXPECT_NEAR(interpolatePlane(keys, 11, di, 0, 0).pixelCenter(0, 0).z, 9, 1e-9);
    const auto mid = interpolatePlane(keys, 5, di, 0, 0);
    const auto direct = resolvePlane(PlaneSpec::time(5), di);
    for (int j : {0, 11})
        for (int i : {0, 15}) {
            EXPECT_NEAR(mid.pixelCenter(i, j).x, direct.pixelCenter(i, j).x, 1e-9);
            EXPECT_NEAR(mid.pixelCenter(i, j).y, direct.pixelCenter(i, j).y, 1e-9);
        }
}

TEST(Plane, KeyFileErrorsNameTheKey)
{
    test::TempDir d;
    int frames = 0;
    { std::ofstream(d / "a.json") << "{\"keys\": []}"; }
    EXPECT_THROW(readPlaneKeys(d / "a.json", frames), ValueError);
    { std::ofstream(d / "b.json") << "{\"keys\": [{\"frame\": 0, \"center\": [1,2], \"normal\": [0,0,1]}]}"; }
    try {
        readPlaneKeys(d / "b.json", frames);
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("key 0 center"), std::string::npos) << e.what();
    }
    { std::ofstream(d / "c.json") << "{not json"; }
    EXPECT_THROW(readPlaneKeys(d / "c.json", frames), IoError);
    EXPECT_THROW(readPlaneKeys(d / "missing.json", frames), IoError);
}
