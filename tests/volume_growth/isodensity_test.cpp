// Growing along fields of constant density (issue 14, items 2 and 3): the constant-density
// flow against analytic volumes, worms coloured by a scalar through a colour map, and the
// errors that name a missing field.
#include <cubist/analysis/cache.h>
#include <cubist/analysis/flow.h>
#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/growth/field.h>
#include <cubist/growth/grower.h>
#include <cubist/volume/frames.h>
#include <cubist/pipeline/colour_map.h>
#include <cubist/pipeline/recipes.h>
#include <cubist/pipeline/sweep.h>
#include <cubist/volume/slice.h>

#include "cube_fixtures.h"
#include "test_support.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <gtest/gtest.h>

using namespace cubist;

namespace {

analysis::FlowOptions iso(const std::string& field, double eps)
{
    analysis::FlowOptions o;
    o.method = analysis::FlowMethod::IsoDensity;
    o.field = field;
    o.eps = eps;
    return o;
}

std::vector<growth::Curve> growAlongFlow(const volume::Cube& cube, double separation)
{
    auto f = growth::gridField(cube, analysis::kFlowField);
    growth::GrowOptions g;
    g.separation = separation;
    g.minFrames = 2;
    return growth::growCurves(*f, g);
}

using cubist::test::errorOf;

} // namespace

// rho = |p - c| with the centre below the cube: every slice cuts each sphere in a circle that
// shrinks as z advances, and a worm must stay on the sphere it starts on. The circle's radius
// r shrinks at (z - cz) / r voxels a slice, without bound near the pole, and one step a slice
// cannot follow that: the tolerance, 0.015 voxels of radius (0.0087 measured), holds while a
// worm's speed has stayed at most 2 voxels a slice since its start.
TEST(IsoDensityFlow, ConcentricSpheresWormsStayOnTheirSphere)
{
    const double cx = 31.5, cy = 31.5, cz = -24;
    auto rho = [&](double x, double y, double z) { return std::sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz)); };
    volume::Cube cube = test::analyticCube(64, 64, 32, rho, "density");
    analysis::computeIsoDensityFlow(cube, iso("density", 0));
    const auto curves = growAlongFlow(cube, 4);
    ASSERT_GT(curves.size(), 100u);
    double worst = 0;
    std::size_t checked = 0;
    for (const auto& c : curves) {
        const double r0 = rho(c.xy[0][0], c.xy[0][1], c.t0);
        for (std::size_t i = 0; i < c.xy.size(); ++i) {
            const double z = c.t0 + double(i);
            const double speed = (z - cz) / std::hypot(c.xy[i][0] - cx, c.xy[i][1] - cy);
            if (speed > 2) break; // nearer the pole: the rest of the worm is not held to it
            worst = std::max(worst, std::fabs(rho(c.xy[i][0], c.xy[i][1], z) - r0));
            checked += i > 0;
        }
    }
    EXPECT_GT(checked, 3000u);
    EXPECT_LT(worst, 0.015) << "the largest |rho(curve) - rho(start)|, voxels";
    // Worms do move: the circles shrink by several voxels over the cube.
    double moved = 0;
    for (const auto& c : curves)
        moved = std::max(moved, std::hypot(c.xy.back()[0] - c.xy[0][0], c.xy.back()[1] - c.xy[0][1]));
    EXPECT_GT(moved, 5.0);
}

// Level keeping (GrowOptions::level) moves each worm back onto its level of the sampled field
// after every step, also where one step a slice cannot follow the flow (speeds up to 5 voxels
// a slice): within 0.01 voxels of the analytic sphere (0.0072 measured; what is left is the
// trilinear sampling's own error, about 1 / (8 r)), where the flow alone drifts by more than
// 0.03 (0.055 measured).
TEST(IsoDensityFlow, LevelKeepingHoldsWormsWhereTheFlowAloneDrifts)
{
    const double cx = 31.5, cy = 31.5, cz = -24;
    auto rho = [&](double x, double y, double z) { return std::sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz)); };
    volume::Cube cube = test::analyticCube(64, 64, 32, rho, "density");
    analysis::computeIsoDensityFlow(cube, iso("density", 0));
    double worst[2] = {0, 0};
    for (int keep = 0; keep < 2; ++keep) {
        auto f = growth::gridField(cube, analysis::kFlowField);
        growth::GrowOptions g;
        g.separation = 4;
        if (keep) {
            g.level = &cube;
            g.levelField = "density";
        }
        for (const auto& c : growth::growCurves(*f, g)) {
            const double r0 = rho(c.xy[0][0], c.xy[0][1], c.t0);
            for (std::size_t i = 0; i < c.xy.size(); ++i) {
                const double z = c.t0 + double(i);
                if ((z - cz) / std::hypot(c.xy[i][0] - cx, c.xy[i][1] - cy) > 5) break;
                worst[keep] = std::max(worst[keep], std::fabs(rho(c.xy[i][0], c.xy[i][1], z) - r0));
            }
        }
    }
    EXPECT_GT(worst[0], 0.03) << "the flow alone";
    EXPECT_LT(worst[1], 0.01) << "with level keeping";
}

// A ramp along the sweep (rho = z) has no in-plane gradient: no motion at any eps, and the
// flow is exactly (0, 0, 1). So is a ramp across it (rho = x: nothing changes along z).
TEST(IsoDensityFlow, LinearRampsGiveNoMotion)
{
    for (const auto& [name, f] : std::vector<std::pair<std::string, std::function<double(double, double, double)>>>{
             {"along the sweep", [](double, double, double z) { return 0.5 * z; }},
             {"across the sweep", [](double x, double, double) { return 2.0 * x - 3; }}})
        for (double eps : {0.0, 1e-3, 1.0}) {
            volume::Cube cube = test::analyticCube(24, 20, 12, f, "rho");
            analysis::computeIsoDensityFlow(cube, iso("rho", eps));
            for (int z : {0, 5, 11})
                for (double y : {0.0, 7.0, 19.0})
                    for (double x : {0.0, 11.0, 23.0}) {
                        const auto v = volume::sampleAt(cube, analysis::kFlowField, {x, y, double(z)}, volume::Interp::Nearest);
                        EXPECT_EQ(v[0], 0.0f) << name << " eps " << eps;
                        EXPECT_EQ(v[1], 0.0f) << name << " eps " << eps;
                        EXPECT_EQ(v[2], 1.0f) << name << " eps " << eps;
                    }
            const auto curves = growAlongFlow(cube, 4);
            ASSERT_FALSE(curves.empty());
            for (const auto& c : curves)
                for (const auto& p : c.xy) {
                    ASSERT_EQ(p[0], c.xy[0][0]) << name;
                    ASSERT_EQ(p[1], c.xy[0][1]) << name;
                }
        }
}

// rho = (p - c) . n(w z): a ramp whose level lines turn by w per slice about c. Its normal
// flow has a closed form: a point starting at c + a n(0) + b t(0) is at c + a n(w z) +
// (b - a w z) t(w z) at slice z (it stays on its level line a, and slides along it), so a
// point on the line through c (a = 0) turns about c by exactly w z at a constant radius.
TEST(IsoDensityFlow, RotatingRampTurnsWormsByTheExactAngle)
{
    const double cx = 24.5, cy = 24.5, w = 0.02; // radians per slice
    const int D = 40;
    auto rho = [&](double x, double y, double z) { return (x - cx) * std::cos(w * z) + (y - cy) * std::sin(w * z); };
    volume::Cube cube = test::analyticCube(50, 50, D, rho, "rho");
    analysis::computeIsoDensityFlow(cube, iso("rho", 0));
    const auto curves = growAlongFlow(cube, 4);
    ASSERT_GT(curves.size(), 50u);
    double worst = 0, worstAngle = 0;
    int onAxis = 0;
    for (const auto& c : curves) {
        if (c.t0 != 0) continue;
        const double a = c.xy[0][0] - cx, b = c.xy[0][1] - cy; // n(0) = x, t(0) = y
        for (std::size_t i = 1; i < c.xy.size(); ++i) {
            const double th = w * double(i);
            const double px = cx + a * std::cos(th) - (b - a * w * double(i)) * std::sin(th);
            const double py = cy + a * std::sin(th) + (b - a * w * double(i)) * std::cos(th);
            worst = std::max(worst, std::hypot(c.xy[i][0] - px, c.xy[i][1] - py));
            if (a == 0 && std::fabs(b) >= 4) { // on the line through c: the angle itself
                const double turned = std::atan2(c.xy[i][1] - cy, c.xy[i][0] - cx) - std::atan2(b, a);
                worstAngle = std::max(worstAngle, std::fabs(turned - th));
                ++onAxis;
            }
        }
    }
    EXPECT_GT(onAxis, 100);
    EXPECT_LT(worst, 0.01) << "voxels from the closed form";
    EXPECT_LT(worstAngle, 1e-3) << "radians from w z";
}

// The regulariser shrinks the flow by |grad|^2 / (|grad|^2 + (eps range)^2): on a ramp
// rho = x + z (range R over the cube) the flow is exactly -1 / (1 + (eps R)^2) voxels a slice.
TEST(IsoDensityFlow, EpsShrinksTheFlowAsStated)
{
    volume::Cube cube = test::analyticCube(16, 8, 8, [](double x, double, double z) { return x + z; }, "rho");
    const double R = 15 + 7; // x + z over 0..15, 0..7
    for (double eps : {0.0, 0.01, 0.1}) {
        analysis::computeIsoDensityFlow(cube, iso("rho", eps));
        const auto v = volume::sampleAt(cube, analysis::kFlowField, {7, 3, 4}, volume::Interp::Nearest);
        EXPECT_NEAR(v[0], -1.0 / (1.0 + eps * R * eps * R), 1e-6) << eps;
        EXPECT_EQ(v[1], 0.0f);
    }
}

TEST(IsoDensityFlow, AMissingFieldIsNamedWithTheFieldsThatExist)
{
    volume::Cube cube = test::analyticCube(8, 8, 4, [](double x, double, double) { return x; }, "Density");
    const std::string e = errorOf([&] { analysis::computeIsoDensityFlow(cube, iso("Temperature", 1e-3)); });
    EXPECT_NE(e.find("'Temperature'"), std::string::npos) << e;
    EXPECT_NE(e.find("fields: Density"), std::string::npos) << e;
    // through computeFlow, as the cache and the CLI reach it
    const std::string viaFlow = errorOf([&] { analysis::computeFlow(cube, iso("Temperature", 1e-3)); });
    EXPECT_EQ(viaFlow, e);
    const std::string badEps = errorOf([&] { analysis::computeIsoDensityFlow(cube, iso("Density", -1)); });
    EXPECT_NE(badEps.find("FlowOptions::eps"), std::string::npos) << badEps;
}

TEST(IsoDensityFlow, CachedUnderItsOwnKey)
{
    volume::Cube cube = test::analyticCube(8, 8, 4, [](double x, double, double z) { return x + z; }, "rho");
    analysis::AnalysisRequest a = analysis::parseFieldList("flow"), b = a, c = a;
    a.flowOptions = iso("rho", 1e-3);
    b.flowOptions = iso("rho", 1e-2);
    c.flowOptions.field = "rho"; // DIS of the same field
    const std::string ka = analysis::cacheKey(cube, "x.vdb", "flow", a);
    EXPECT_NE(ka, analysis::cacheKey(cube, "x.vdb", "flow", b));
    EXPECT_NE(ka, analysis::cacheKey(cube, "x.vdb", "flow", c));
    const auto back = analysis::requestFromParams("flow field=rho method=isodensity eps=0.01 algorithm=2");
    EXPECT_EQ(back.flowOptions.method, analysis::FlowMethod::IsoDensity);
    EXPECT_EQ(back.flowOptions.eps, 0.01);
}

TEST(ColourMap, KnownValuesGiveKnownColours)
{
    auto v = pipeline::ColourMap::named("viridis");
    v.setRange(10, 20);
    // matplotlib's entries 0, 128 and 255 are control points, met exactly
    const pipeline::Rgb3 lo{0.267004, 0.004874, 0.329415}, mid{0.127568, 0.566949, 0.550556},
        hi{0.993248, 0.906157, 0.143936};
    for (int k = 0; k < 3; ++k) {
        EXPECT_DOUBLE_EQ(v.srgb(10)[k], lo[k]);
        EXPECT_DOUBLE_EQ(v.srgb(15)[k], mid[k]);
        EXPECT_DOUBLE_EQ(v.srgb(20)[k], hi[k]);
        EXPECT_DOUBLE_EQ(v.srgb(-1e9)[k], lo[k]) << "clamped below";
        EXPECT_DOUBLE_EQ(v.srgb(1e9)[k], hi[k]) << "clamped above";
        EXPECT_DOUBLE_EQ(v.linear(15)[k], srgbToLinear(mid[k]));
    }
    // halfway between entries 0 and 8 (u = 4/255 of the way... is 1/64 of the range)
    EXPECT_NEAR(v.srgb(10 + 10.0 / 64)[1], 0.5 * (0.004874 + 0.050344), 1e-12);
    v.nanColour = {0.25, 0.5, 1};
    EXPECT_EQ(v.linear(std::nan("")), (pipeline::Rgb3{0.25, 0.5, 1}));
    auto g = pipeline::ColourMap::named("grey");
    g.setRange(0, 4);
    EXPECT_DOUBLE_EQ(g.srgb(1)[0], 0.25);
    EXPECT_DOUBLE_EQ(g.linear(1)[2], srgbToLinear(0.25));
    EXPECT_NE(errorOf([] { pipeline::ColourMap::named("jet"); }).find("expected viridis, grey"), std::string::npos);
    EXPECT_NE(errorOf([&] { g.setRange(1, 1); }).find("expected finite lo < hi"), std::string::npos);
}

// Worms on a scalar volume without colour: grown along its constant-density field, they record
// the field's value and are coloured by it through the map.
TEST(ValueWorms, RecordTheValueAndItsColour)
{
    volume::Cube cube = test::analyticCube(32, 32, 16, [](double x, double y, double z) { return 0.1 * x + 0.05 * y + 0.02 * z; }, "Density");
    pipeline::WormRecipe r;
    r.field = "isodensity:Density";
    r.eps = 0;
    r.colour = "grey:Density";
    r.separation = 6;
    r.spacing = 1; // control points every frame: the tracks interpolate their samples
    pipeline::BuildReport rep;
    const auto worms = pipeline::buildWorms(cube, "", r, {}, &rep);
    ASSERT_GT(worms.size(), 10u);
    const double lo = 0, hi = 0.1 * 31 + 0.05 * 31 + 0.02 * 15;
    for (const auto& s : worms) {
        ASSERT_TRUE(s.hasTrack("value"));
        for (int t = int(s.t0); t <= int(s.t1); ++t) {
            const double x = s.track("x").at(t), y = s.track("y").at(t);
            if (x < 0 || y < 0 || x > 31 || y > 31) continue; // beyond the last samples: held at the edge
            const double v = 0.1 * x + 0.05 * y + 0.02 * t;
            EXPECT_NEAR(s.track("value").at(t), v, 1e-4);
            EXPECT_NEAR(s.track("value").at(t), s.track("value").at(s.t0), 1e-3) << "constant density";
            EXPECT_NEAR(s.track("r").at(t), srgbToLinear((v - lo) / (hi - lo)), 1e-4);
        }
    }
}

TEST(ValueWorms, RecipeColourIsFieldOrMapAndField)
{
    using pipeline::colourOf;
    pipeline::WormRecipe r;
    r.colour = "Temperature";
    EXPECT_EQ(colourOf(r).map, "viridis");
    EXPECT_EQ(colourOf(r).field, "Temperature");
    r.colour = "grey:Temperature";
    EXPECT_EQ(colourOf(r).map, "grey");
    EXPECT_EQ(colourOf(r).field, "Temperature");
    EXPECT_NE(errorOf([] { pipeline::wormRecipeFromJson(R"({"colour": "jet:T"})", "r.json"); }).find("viridis, grey"),
              std::string::npos);
    EXPECT_NE(errorOf([] { pipeline::wormRecipeFromJson(R"({"field": "isodensity:"})", "r.json"); }).find("isodensity:NAME"),
              std::string::npos);
}

TEST(ValueWorms, AVolumeWithoutColourNeedsAColourField)
{
    volume::Cube cube = test::analyticCube(16, 16, 4, [](double x, double, double) { return x; }, "Density");
    volume::Cube two = test::analyticCube(16, 16, 4, [](double, double y, double) { return y; }, "Pressure");
    volume::setGrid(cube, volume::findGrid(two, "Pressure"));
    pipeline::WormRecipe r;
    r.field = "isodensity:Density";
    const std::string none = errorOf([&] { pipeline::buildWorms(cube, "", r, {}); });
    EXPECT_NE(none.find("WormRecipe colour"), std::string::npos) << none;
    EXPECT_NE(none.find("Density, Pressure"), std::string::npos) << none;
    r.colour = "Temperature";
    const std::string missing = errorOf([&] { pipeline::buildWorms(cube, "", r, {}); });
    EXPECT_NE(missing.find("'Temperature'"), std::string::npos) << missing;
    EXPECT_NE(missing.find("Density, Pressure"), std::string::npos) << missing;
    r.colour = "viridis:Pressure";
    r.field = "isodensity:Temperature";
    const std::string flow = errorOf([&] { pipeline::buildWorms(cube, "", r, {}); });
    EXPECT_NE(flow.find("'Temperature'"), std::string::npos) << flow;
    EXPECT_NE(flow.find("Density, Pressure"), std::string::npos) << flow;
}

// Sweep axes (issue 14, item 1): a volume turned so that x (or y) is its depth holds the
// source's voxels at the cyclically permuted index, with the spacing and origin of the
// source axis each came from; growing along the same field of the turned volume and of a
// volume made turned gives the same solids, bit for bit.
TEST(SweepAxis, TurnsTheVolumeAndGrowsTheSameSolids)
{
    auto f = [](double x, double y, double z) { return std::sqrt((x - 9.5) * (x - 9.5) + 2 * (y - 6) * (y - 6) + (z + 12) * (z + 12)) + 0.1 * x; };
    const int W = 20, H = 14, D = 10;
    volume::Cube src = test::analyticCube(W, H, D, f, "Density");
    src.info.spacing = {1, 1, 1.5};
    src.info.origin = {10, 20, 30};
    for (const auto& [axis, name] : {std::pair{pipeline::SweepAxis::X, "x"}, std::pair{pipeline::SweepAxis::Y, "y"}}) {
        const volume::Cube turned = pipeline::sweepCube(src, axis);
        // (i', j', k') = (j, k, i) for x, (k, i, j) for y
        auto source = [&](int i, int j, int k) {
            return axis == pipeline::SweepAxis::X ? std::array<int, 3>{k, i, j} : std::array<int, 3>{j, k, i};
        };
        const auto n = source(turned.info.width, turned.info.height, turned.info.depth);
        EXPECT_EQ(n, (std::array<int, 3>{W, H, D})) << name;
        const double sp[3] = {1, 1, 1.5}, og[3] = {10, 20, 30};
        const int from = axis == pipeline::SweepAxis::X ? 0 : 1; // the source axis that is the depth
        EXPECT_EQ(turned.info.spacing.z, sp[from]) << name;
        EXPECT_EQ(turned.info.origin.z, og[from]) << name;
        EXPECT_EQ(turned.info.spacing.x, sp[(from + 1) % 3]) << name;
        for (int k = 0; k < turned.info.depth; k += 3)
            for (int j = 0; j < turned.info.height; j += 2)
                for (int i = 0; i < turned.info.width; i += 2) {
                    const auto s = source(i, j, k);
                    ASSERT_EQ(volume::sampleAt(turned, "Density", {double(i), double(j), double(k)}, volume::Interp::Nearest)[0],
                              float(f(s[0], s[1], s[2])))
                        << name;
                }
        // the same volume made turned: the same worms
        volume::Cube made = test::analyticCube(turned.info.width, turned.info.height, turned.info.depth,
                                               [&](double i, double j, double k) {
                                                   const auto s = source(int(i), int(j), int(k));
                                                   return f(s[0], s[1], s[2]);
                                               },
                                               "Density");
        pipeline::WormRecipe r;
        r.field = "isodensity:Density";
        r.colour = "Density";
        r.separation = 3;
        volume::Cube t2 = turned;
        const auto a = pipeline::buildWorms(t2, "", r, {});
        const auto b = pipeline::buildWorms(made, "", r, {});
        ASSERT_EQ(a.size(), b.size()) << name;
        ASSERT_GT(a.size(), 5u) << name;
        for (std::size_t w = 0; w < a.size(); ++w)
            for (const char* tr : {"x", "y", "value"})
                EXPECT_EQ(a[w].track(tr).control, b[w].track(tr).control) << name << " worm " << w << " " << tr;
    }
    EXPECT_NE(errorOf([] { pipeline::parseSweepAxis("w", "--sweep"); }).find("--sweep 'w': expected x, y or z"),
              std::string::npos);
}

namespace {
/// A vec3 field v(x, y, z) (world components) added to `cube` as `name`.
void addVectorField(volume::Cube& cube, const std::string& name, const std::function<Vec3(double, double, double)>& v)
{
    const int W = cube.info.width, H = cube.info.height;
    volume::FieldWriter w(cube.info, 3, name);
    std::vector<float> s(std::size_t(W) * H * 3);
    for (int z = 0; z < cube.info.depth; ++z) {
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const Vec3 a = v(x, y, z);
                float* p = s.data() + 3 * (std::size_t(y) * W + x);
                p[0] = float(a.x), p[1] = float(a.y), p[2] = float(a.z);
            }
        w.add(s.data());
    }
    w.finishInto(cube);
}
} // namespace

TEST(ProjectedField, ADatasetsVelocityMovesWormsInThePlaneAtTheChosenSpeed)
{
    // A uniform velocity in world units with a negative component along the sweep (which a
    // flow grid may not have) and anisotropic spacing: in voxels (2/2, 0.5/0.5) = (1, 1) a
    // unit, normalised so that the fastest in-plane motion is `speed` voxels a slice.
    volume::Cube cube = test::analyticCube(40, 30, 10, [](double, double, double) { return 1.0; }, "density");
    cube.info.spacing = {2, 0.5, 1};
    addVectorField(cube, "velocity", [](double, double, double) { return Vec3{2, 0.5, -3}; });
    for (const double speed : {1.0, 0.25}) {
        auto f = growth::projectedField(cube, "velocity", speed);
        const Vec3 v = f->at({10.3, 7.7, 4.5});
        EXPECT_NEAR(v.x, speed / std::sqrt(2.0), 1e-12);
        EXPECT_NEAR(v.y, speed / std::sqrt(2.0), 1e-12);
        EXPECT_EQ(v.z, 1.0);
        growth::GrowOptions o;
        o.separation = 6;
        const auto curves = growth::growCurves(*f, o);
        ASSERT_FALSE(curves.empty());
        for (const auto& c : curves)
            for (std::size_t i = 1; i < c.xy.size(); ++i) {
                ASSERT_NEAR(c.xy[i][0] - c.xy[i - 1][0], speed / std::sqrt(2.0), 1e-5);
                ASSERT_NEAR(c.xy[i][1] - c.xy[i - 1][1], speed / std::sqrt(2.0), 1e-5);
            }
    }
    // A turned cube (sweep x: index axes (y, z, x)) takes the world components of its own
    // plane's axes: here world y and z.
    volume::Cube turned = test::analyticCube(8, 8, 8, [](double, double, double) { return 1.0; }, "density");
    turned.info.axes = {1, 2, 0};
    addVectorField(turned, "velocity", [](double, double, double) { return Vec3{5, 0, 0.5}; });
    const Vec3 t = growth::projectedField(turned, "velocity", 1.0)->at({3, 3, 3});
    EXPECT_NEAR(t.x, 0.0, 1e-12);
    EXPECT_NEAR(t.y, 1.0, 1e-12);
}

TEST(ProjectedField, ARotationGivesCirclesAndZeroStandsStill)
{
    // v = (-(y - c), x - c) about the centre: worms turn on circles (RK2, step 1/8 of a slice).
    const double c = 31.5;
    volume::Cube cube = test::analyticCube(64, 64, 40, [](double, double, double) { return 1.0; }, "density");
    addVectorField(cube, "velocity", [&](double x, double y, double) { return Vec3{-(y - c), x - c, 0}; });
    auto f = growth::projectedField(cube, "velocity", 1.0);
    growth::GrowOptions o;
    o.separation = 8;
    o.step = 0.125;
    const auto curves = growth::growCurves(*f, o);
    ASSERT_FALSE(curves.empty());
    for (const auto& cv : curves) {
        const double r0 = std::hypot(cv.xy[0][0] - c, cv.xy[0][1] - c);
        for (const auto& p : cv.xy) EXPECT_NEAR(std::hypot(p[0] - c, p[1] - c), r0, 0.02 * std::max(r0, 1.0));
    }
    volume::Cube still = test::analyticCube(8, 8, 4, [](double, double, double) { return 1.0; }, "density");
    addVectorField(still, "velocity", [](double, double, double) { return Vec3{0, 0, 0}; });
    const Vec3 z = growth::projectedField(still, "velocity")->at({2, 2, 1});
    EXPECT_EQ(z.x, 0.0);
    EXPECT_EQ(z.y, 0.0);
    EXPECT_EQ(z.z, 1.0);
}

TEST(ProjectedField, RefusesWhatItCannotProject)
{
    volume::Cube cube = test::analyticCube(8, 8, 4, [](double, double, double) { return 1.0; }, "density");
    addVectorField(cube, "velocity", [](double, double, double) { return Vec3{1, 0, 0}; });
    EXPECT_NE(test::errorOf([&] { growth::projectedField(cube, "density"); }).find("a float field (expected a vec3 field"), std::string::npos);
    EXPECT_NE(test::errorOf([&] { growth::projectedField(cube, "velocity", 0.0); }).find("speed 0 (expected more than 0"), std::string::npos);
    EXPECT_NE(test::errorOf([&] { growth::projectedField(cube, "nothing"); }).find("nothing"), std::string::npos);
}
