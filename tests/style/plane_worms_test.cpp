// Paint and Voronoi on cutting planes other than time planes (issue 11, item 3): strokes where
// the trajectories cross the plane, cells of the nearest trajectory in 3D.
#include "style_fixtures.h"

#include <cubist/core/error.h>
#include <cubist/solids/curve_geometry.h>
#include <cubist/style/styles.h>
#include <cubist/volume/plane.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <variant>

namespace cubist {
namespace {

using test::sceneOf;
using test::worm;

constexpr int kW = 64, kH = 48, kD = 20;

/// x-t plane at row y: pixel (i, j) shows (i, y, j).
volume::SliceGeometry xtPlane(double y)
{
    volume::SliceGeometry g;
    g.origin = {-0.5, y, -0.5};
    g.du = {1, 0, 0};
    g.dv = {0, 0, 1};
    g.width = kW;
    g.height = kD;
    return g;
}

/// The oblique plane of normal (1, 0, 1) through c, one voxel a pixel: du = (1, 0, -1) / sqrt 2, dv = +y.
volume::SliceGeometry obliquePlane(Vec3 c = {32, 24, 10}, int W = 48, int H = 48)
{
    const double s = 1 / std::sqrt(2.0);
    volume::SliceGeometry g;
    g.du = {s, 0, -s};
    g.dv = {0, 1, 0};
    g.origin = c - (W / 2.0) * g.du - (H / 2.0) * g.dv;
    g.width = W;
    g.height = H;
    return g;
}

/// Draw coordinates (a, b) of an index-space point on the plane (du, dv orthogonal here).
std::array<double, 2> planeCoords(const volume::SliceGeometry& g, Vec3 p)
{
    const Vec3 q = p - g.origin;
    return {dot(q, g.du) / dot(g.du, g.du), dot(q, g.dv) / dot(g.dv, g.dv)};
}

style::StyleParams paintParams()
{
    style::StyleParams p;
    p.style = style::StyleKind::Paint;
    p.paint.sizeJitter = 0;
    p.paint.importanceScale = 1;
    p.paint.fadeFrames = 0;
    return p;
}

const std::vector<draw::Sprite>& sprites(const draw::DrawList& d)
{
    return std::get<draw::SpriteLayer>(d.layers.at(0)).sprites;
}

TEST(PlanePaint, XtPlaneStrokeOnTheCrossing)
{
    // x = 4 + 0.5 t, y = 10 + t: the row y = 20.3 is crossed at t = 10.3, x = 9.15
    const std::vector<solids::Solid> s{worm(1, 0, kD - 1, [](double t) { return std::array<double, 2>{4 + 0.5 * t, 10 + t}; })};
    auto st = style::makeStyle(paintParams(), sceneOf(s, kW, kH, kD));
    draw::DrawList d;
    const auto g = xtPlane(20.3);
    st->frame(g, 0, d);
    EXPECT_EQ(d.width, kW);
    EXPECT_EQ(d.height, kD);
    ASSERT_EQ(sprites(d).size(), 1u);
    const auto& sp = sprites(d)[0];
    const auto e = planeCoords(g, {4 + 0.5 * 10.3, 20.3, 10.3});
    EXPECT_NEAR(sp.cx, e[0], 1e-6);
    EXPECT_NEAR(sp.cy, e[1], 1e-6);
    EXPECT_NEAR(e[0], 9.65, 1e-12); // x + 0.5
    EXPECT_NEAR(e[1], 10.8, 1e-12); // t + 0.5
    // orientation 0 is +x, which the x-t plane shows as its own x axis, one voxel a pixel
    EXPECT_NEAR(sp.ux, 7, 1e-5);
    EXPECT_NEAR(sp.uy, 0, 1e-6);
    EXPECT_NEAR(sp.vx, 0, 1e-6);
    EXPECT_NEAR(sp.vy, 2.5, 1e-5);
    EXPECT_EQ(sp.id, 1u);
    EXPECT_NEAR(sp.colour[0], 0.5, 1e-6);
}

TEST(PlanePaint, ObliquePlaneStrokesOnTheCrossings)
{
    // straight constant-velocity worms; the plane (x - 32) + (t - 10) = 0
    struct Path {
        double x0, vx, y0, vy;
    };
    // each through a chosen point of the plane (x*, y*, t*) at velocity (vx, vy), so that the
    // strokes land below 16 pixels, where a float sprite coordinate holds 1e-6 (half an ulp
    // is 4.8e-7 there)
    const double cross[4][5] = {{30, 22, 12, 0.5, 0.8}, {33, 26, 9, -0.3, -0.2}, {35, 20, 7, 0.1, 1.5}, {29, 28, 13, -1.5, 0}};
    std::vector<Path> paths;
    for (const auto& c : cross) paths.push_back({c[0] - c[3] * c[2], c[3], c[1] - c[4] * c[2], c[4]});
    std::vector<solids::Solid> s;
    for (std::size_t k = 0; k < paths.size(); ++k) {
        const Path q = paths[k];
        s.push_back(worm(k + 1, 0, kD - 1, [q](double t) { return std::array<double, 2>{q.x0 + q.vx * t, q.y0 + q.vy * t}; }));
    }
    auto st = style::makeStyle(paintParams(), sceneOf(s, kW, kH, kD));
    draw::DrawList d;
    const auto g = obliquePlane({32, 24, 10}, 16, 16);
    st->frame(g, 0, d);
    ASSERT_EQ(sprites(d).size(), paths.size());
    for (std::size_t k = 0; k < paths.size(); ++k) {
        const Path q = paths[k];
        const double t = (32 - q.x0 + 10) / (q.vx + 1); // x(t) - 32 + t - 10 = 0
        ASSERT_GE(t, 0);
        ASSERT_LE(t, kD - 1);
        const auto e = planeCoords(g, {q.x0 + q.vx * t, q.y0 + q.vy * t, t});
        const auto& sp = sprites(d)[k]; // the same order as the solids: equal sizes, then by id
        EXPECT_EQ(sp.id, k + 1);
        EXPECT_NEAR(t, cross[k][2], 1e-12);
        EXPECT_LT(std::max(e[0], e[1]), 16);
        EXPECT_NEAR(sp.cx, e[0], 1e-6) << k;
        EXPECT_NEAR(sp.cy, e[1], 1e-6) << k;
        // +x projects onto du with length 1/sqrt 2 along one pixel of du (a unit vector):
        // the stroke lies along the plane's x axis, 7 pixels half-length
        EXPECT_NEAR(sp.ux, 7, 1e-5);
        EXPECT_NEAR(sp.uy, 0, 1e-5);
    }
}

TEST(PlanePaint, TwoCrossingsGiveTwoStrokes)
{
    // y = 5 + 0.25 (t - 10)^2 (reproduced exactly by the cubic fit) meets y = 14 at t = 4 and 16
    const std::vector<solids::Solid> s{
        worm(7, 0, kD - 1, [](double t) { return std::array<double, 2>{3 + 0.5 * t, 5 + 0.25 * (t - 10) * (t - 10)}; })};
    auto st = style::makeStyle(paintParams(), sceneOf(s, kW, kH, kD));
    draw::DrawList d;
    const auto g = xtPlane(14);
    st->frame(g, 0, d);
    ASSERT_EQ(sprites(d).size(), 2u);
    for (int k = 0; k < 2; ++k) {
        const double t = k == 0 ? 4 : 16;
        const auto e = planeCoords(g, {3 + 0.5 * t, 14, t});
        EXPECT_NEAR(sprites(d)[k].cx, e[0], 1e-6);
        EXPECT_NEAR(sprites(d)[k].cy, e[1], 1e-6);
    }
}

TEST(PlanePaint, TangentWormAndVanishingAxisStayFinite)
{
    // touches y = 14 at t = 10 only (a double root): one stroke, at the contact point; its
    // orientation (+y) is along the x-t plane's normal, so the axis falls back to the
    // projected motion tangent (x', y', 1) = (0.5, 0, 1)
    const std::vector<solids::Solid> s{worm(
        3, 0, kD - 1, [](double t) { return std::array<double, 2>{3 + 0.5 * t, 14 + 0.25 * (t - 10) * (t - 10)}; },
        {0.5, 0.2, 0.1}, M_PI / 2)};
    auto st = style::makeStyle(paintParams(), sceneOf(s, kW, kH, kD));
    draw::DrawList d;
    const auto g = xtPlane(14);
    st->frame(g, 0, d);
    ASSERT_EQ(sprites(d).size(), 1u);
    const auto& sp = sprites(d)[0];
    for (float v : {sp.cx, sp.cy, sp.ux, sp.uy, sp.vx, sp.vy, sp.opacity}) EXPECT_TRUE(std::isfinite(v));
    const auto e = planeCoords(g, {8, 14, 10});
    EXPECT_NEAR(sp.cx, e[0], 1e-4); // a double root: accurate to about the square root of rounding
    EXPECT_NEAR(sp.cy, e[1], 1e-4);
    EXPECT_NEAR(std::hypot(sp.ux, sp.uy), 7, 1e-4);
    EXPECT_NEAR(sp.ux * 1.0 - sp.uy * 0.5, 0, 1e-4); // along (0.5, 1)

    // a straight worm lying in the plane y = 14: its two ends, finite
    const std::vector<solids::Solid> s2{worm(4, 2, 12, [](double t) { return std::array<double, 2>{3 + 0.5 * t, 14}; })};
    auto st2 = style::makeStyle(paintParams(), sceneOf(s2, kW, kH, kD));
    st2->frame(g, 0, d);
    for (const auto& q : sprites(d))
        for (float v : {q.cx, q.cy, q.ux, q.uy, q.vx, q.vy, q.opacity}) EXPECT_TRUE(std::isfinite(v));
}

TEST(PlanePaint, TimePlaneIsTheTimePath)
{
    const std::vector<solids::Solid> s{worm(1, 0, kD - 1, [](double t) { return std::array<double, 2>{4 + 0.5 * t, 10 + t}; })};
    auto st = style::makeStyle(paintParams(), sceneOf(s, kW, kH, kD));
    volume::SliceGeometry g;
    g.origin = {-0.5, -0.5, 6};
    g.du = {1, 0, 0};
    g.dv = {0, 1, 0};
    g.width = kW;
    g.height = kH;
    draw::DrawList a, b;
    st->frame(g, 0, a);
    st->frameAtTime(6, 0, b);
    ASSERT_EQ(sprites(a).size(), 1u);
    EXPECT_EQ(sprites(a)[0].cx, sprites(b)[0].cx);
    EXPECT_EQ(sprites(a)[0].cy, sprites(b)[0].cy);
    EXPECT_NEAR(sprites(a)[0].cx, 4 + 3, 1e-5);
}

// --- Voronoi ---------------------------------------------------------------------------------

std::vector<solids::Solid> voronoiWorms()
{
    std::vector<solids::Solid> s;
    for (int k = 0; k < 14; ++k) {
        const double x0 = 4 + 4.3 * k, y0 = 6 + std::fmod(17.0 * k, 36), vx = 0.7 * std::sin(1.3 * k),
                     vy = 0.9 * std::cos(0.7 * k);
        const int t0 = k % 3 == 0 ? 0 : k % 5, t1 = kD - 1 - k % 4;
        s.push_back(worm(100 + k, t0, t1, [=](double t) { return std::array<double, 2>{x0 + vx * t, y0 + vy * t}; },
                         {0.05 * k, 0.5, 1 - 0.05 * k}));
        // red changes along the worm's life, so that the colour's time is checked
        std::vector<double> r;
        for (int t = t0; t <= t1; ++t) r.push_back(0.05 * k + 0.03 * t);
        for (auto& [name, track] : s.back().tracks)
            if (name == "r") track = solids::fitFrames(t0, r);
    }
    return s;
}

/// Brute force: every worm's exact nearest point, the lowest index winning ties; the cell's
/// colour is its worm's at the pixel's time, held beyond the worm's life.
void expectBruteForce(const std::vector<solids::Solid>& s, const style::StyleParams& p, const volume::SliceGeometry& g,
                      double dt = 0)
{
    auto st = style::makeStyle(p, sceneOf(s, kW, kH, kD));
    draw::DrawList d;
    st->frame(g, 0, d);
    ASSERT_EQ(d.width, g.width);
    ASSERT_EQ(d.height, g.height);
    ASSERT_EQ(d.layers.size(), 1u);
    const auto& l = std::get<draw::PixelLayer>(d.layers[0]);
    const double R2 = p.voronoi.radius > 0 ? p.voronoi.radius * p.voronoi.radius : std::numeric_limits<double>::infinity();
    int covered = 0, empty = 0;
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) {
            Vec3 q = g.pixelCenter(i, j);
            q.z += dt;
            double best = std::numeric_limits<double>::infinity(), bestT = 0;
            int bi = -1;
            for (std::size_t k = 0; k < s.size(); ++k) {
                const auto c = solids::nearestOnCurve(s[k], q, p.voronoi.timeScale);
                if (c.distance2 <= R2 && c.distance2 < best) best = c.distance2, bestT = c.t, bi = int(k);
            }
            const std::size_t at = std::size_t(j) * g.width + i;
            if (bi < 0) {
                ++empty;
                EXPECT_EQ(l.id[at], 0u) << i << "," << j;
                EXPECT_EQ(l.opacity[at], 0.0f);
                continue;
            }
            ++covered;
            ASSERT_EQ(l.id[at], std::uint32_t(bi + 1)) << "pixel " << i << "," << j;
            EXPECT_EQ(l.opacity[at], 1.0f);
            (void)bestT;
            const double tc = std::clamp(q.z, s[bi].t0, s[bi].t1);
            EXPECT_FLOAT_EQ(l.colour[at][0], float(s[bi].track("r").at(tc))) << "pixel " << i << "," << j;
        }
    if (p.voronoi.radius > 0)
        EXPECT_GT(empty, 0);
    else
        EXPECT_EQ(empty, 0);
    EXPECT_GT(covered, 0);
}

style::StyleParams voronoiParams()
{
    style::StyleParams p;
    p.style = style::StyleKind::Voronoi;
    p.voronoi.jitter = 0; // the brute force takes the worms as they are
    return p;
}

TEST(PlaneVoronoi, ObliqueEqualsBruteForceNearestCurve)
{
    const auto s = voronoiWorms();
    expectBruteForce(s, voronoiParams(), obliquePlane({30, 24, 9}, 56, 48));
}

TEST(PlaneVoronoi, ObliqueWithRadiusAndTimeScale)
{
    const auto s = voronoiWorms();
    auto p = voronoiParams();
    p.voronoi.radius = 5;
    p.voronoi.timeScale = 3;
    expectBruteForce(s, p, obliquePlane({30, 24, 9}, 56, 48));
    p.voronoi.radius = 0;
    p.voronoi.timeScale = 0.2;
    expectBruteForce(s, p, obliquePlane({30, 24, 9}, 56, 48));
}

TEST(PlaneVoronoi, XtPlaneEqualsBruteForce)
{
    const auto s = voronoiWorms();
    expectBruteForce(s, voronoiParams(), xtPlane(23.5));
}

TEST(PlaneVoronoi, FinePixelsEqualBruteForce)
{
    // Pixels much finer than a time-scaled unit (as the benchmark's x-t plane, 480 rows over
    // 64 frames): most take their owner from the bounds of pixels a unit apart along the tile,
    // widened by the distance between them; near every cell boundary they must not.
    const auto s = voronoiWorms();
    auto p = voronoiParams();
    volume::SliceGeometry xt = xtPlane(23.5);
    xt.dv = {0, 0, 0.125};
    xt.height = 8 * kD;
    expectBruteForce(s, p, xt);
    xt.du = {0.125, 0, 0}; // the fine axis along rows
    xt.dv = {0, 0, 1};
    xt.width = 8 * kW;
    xt.height = kD;
    expectBruteForce(s, p, xt);
    volume::SliceGeometry ob = obliquePlane({30, 24, 9}, 56, 48);
    ob.du = 0.2 * ob.du;
    ob.origin = Vec3{30, 24, 9} - (56 * 5 / 2.0) * ob.du - 24.0 * ob.dv;
    ob.width = 56 * 5;
    expectBruteForce(s, p, ob);
    p.voronoi.radius = 4;
    p.voronoi.timeScale = 3;
    expectBruteForce(s, p, ob);
}

TEST(PlaneVoronoi, TimeShiftMovesTheSitesInTime)
{
    // transform.time_shift 2: plane time t shows the worms at t + 2
    const auto s = voronoiWorms();
    auto p = voronoiParams();
    p.transform.timeShift = 2;
    expectBruteForce(s, p, obliquePlane({30, 24, 9}, 56, 48), 2);
}

TEST(PlaneVoronoi, PlaneBeyondTheWormsLifetimesEqualsBruteForce)
{
    // A wide oblique plane reaching far before and after every worm's life (t from about -40
    // to 60 across it): most nearest points are the worms' ends, where the tiles' pruning by
    // the slab of times and the corner test does most of its work; with and without a radius.
    const auto s = voronoiWorms();
    auto p = voronoiParams();
    expectBruteForce(s, p, obliquePlane({32, 24, 9}, 140, 48));
    p.voronoi.radius = 30;
    p.voronoi.timeScale = 2;
    expectBruteForce(s, p, obliquePlane({32, 24, 9}, 140, 48));
    // a plane wholly after every worm (time_shift 40): the cells of their end points
    p.voronoi.radius = 0;
    p.voronoi.timeScale = 1;
    p.transform.timeShift = 40;
    expectBruteForce(s, p, xtPlane(23.5), 40);
}

TEST(PlaneVoronoi, TimePlaneKeepsTheTangentCells)
{
    const auto s = voronoiWorms();
    auto st = style::makeStyle(voronoiParams(), sceneOf(s, kW, kH, kD));
    volume::SliceGeometry g;
    g.origin = {-0.5, -0.5, 7};
    g.du = {1, 0, 0};
    g.dv = {0, 1, 0};
    g.width = kW;
    g.height = kH;
    draw::DrawList a, b;
    st->frame(g, 0, a);
    st->frameAtTime(7, 0, b);
    ASSERT_TRUE(std::holds_alternative<draw::CellLayer>(a.layers.at(0)));
    const auto& ca = std::get<draw::CellLayer>(a.layers[0]).cells;
    const auto& cb = std::get<draw::CellLayer>(b.layers[0]).cells;
    ASSERT_EQ(ca.size(), cb.size());
    for (std::size_t k = 0; k < ca.size(); ++k) EXPECT_EQ(ca[k].ax, cb[k].ax);
}

TEST(PlaneVoronoi, TimeScaleKeyIsValidated)
{
    auto p = style::StyleParams{};
    EXPECT_EQ(p.voronoi.timeScale, 1);
    EXPECT_THROW(style::parseStyleParams(R"({"style": "voronoi", "voronoi": {"time_scale": 0}})", "t.json"), Error);
    EXPECT_NO_THROW(style::parseStyleParams(R"({"style": "voronoi", "voronoi": {"time_scale": 1e6}})", "t.json"));
    EXPECT_THROW(style::parseStyleParams(R"({"style": "voronoi", "voronoi": {"time_scale": 1.5e6}})", "t.json"), Error);
}

// Beyond a worm's life its nearest point is often its end (or start): the style takes that
// end's distance as exact where the trajectory's speed bound puts every other point farther
// (the cone of that slope from the end). The worms and planes here reach that certificate's
// edges: a fast hairpin whose nearest point to pixels just past its end is its turning point,
// a still pair whose ends tie exactly on x = 25, one-frame worms, short and long lives.

std::vector<solids::Solid> farWorms()
{
    std::vector<solids::Solid> s;
    const auto add = [&](int t0, int t1, std::function<std::array<double, 2>(double)> f) {
        s.push_back(worm(200 + s.size(), t0, t1, std::move(f), {0.1 + 0.05 * double(s.size()), 0.5, 0.5}));
        std::vector<double> r; // red changes along the life: the colour's time is checked
        for (int t = t0; t <= t1; ++t) r.push_back(0.1 + 0.05 * double(s.size()) + 0.02 * t);
        for (auto& [name, track] : s.back().tracks)
            if (name == "r") track = solids::fitFrames(t0, r);
    };
    // x from 12 out to 52 and back over t 2..14 (about 10 px a frame at its fastest)
    add(2, 14, [](double t) { return std::array<double, 2>{12 + 40 * std::sin(M_PI * (t - 2) / 12), 10}; });
    add(3, 9, [](double) { return std::array<double, 2>{20, 40}; }); // the tie pair
    add(3, 9, [](double) { return std::array<double, 2>{30, 40}; });
    add(6, 6, [](double) { return std::array<double, 2>{44, 30}; }); // one frame each
    add(12, 12, [](double) { return std::array<double, 2>{18, 24}; });
    for (int k = 0; k < 7; ++k) { // slow worms, lives of 3 to 19 frames
        const double x0 = 6 + 8.3 * k, y0 = 4 + std::fmod(13.0 * k, 40), vx = 0.4 * std::sin(2.1 * k), vy = 0.3 * std::cos(1.1 * k);
        add(k % 4, std::min(kD - 1, 2 + k % 4 + 2 * k + (k % 2) * 5),
            [=](double t) { return std::array<double, 2>{x0 + vx * t + 0.8 * std::sin(0.9 * t), y0 + vy * t}; });
    }
    return s;
}

/// A plane whose rows step `dt` frames and `dx` pixels in x (nearly parallel to t when dx is
/// small), one pixel in y a row; centred on c.
volume::SliceGeometry steepPlane(Vec3 c, double dx, double dt, int W, int H)
{
    volume::SliceGeometry g;
    g.du = {dx, 0, dt};
    g.dv = {0, 1, 0};
    g.origin = c - (W / 2.0) * g.du - (H / 2.0) * g.dv;
    g.width = W;
    g.height = H;
    return g;
}

TEST(PlaneVoronoi, BeyondTheLivesEndsAreExactOnlyWhereTheyAreNearest)
{
    const auto s = farWorms();
    auto p = voronoiParams();
    // t from about -40 to 60 across it: most pixels beyond most lives
    expectBruteForce(s, p, obliquePlane({32, 24, 9}, 140, 48));
    // just past the hairpin's end, beside its turning point (x 52 at t 8): the turning point
    // is nearer than the end until about t 90, the end beyond
    expectBruteForce(s, p, steepPlane({50, 12, 40}, 0.02, 1.2, 120, 8));
    // nearly parallel to t through the tie pair's bisector x = 25 (and a pixel of each row on it)
    expectBruteForce(s, p, xtPlane(40));
    expectBruteForce(s, p, steepPlane({25, 40, 6}, 0, 0.9, 100, 12));
    expectBruteForce(s, p, steepPlane({25.3, 40, 6}, 0.004, 0.9, 100, 12));
    // with a radius: the cells end
    p.voronoi.radius = 12;
    expectBruteForce(s, p, obliquePlane({32, 24, 9}, 140, 48));
}

TEST(PlaneVoronoi, PastEveryLifeTheEndsDecideThePixels)
{
    // time_shift 20: every pixel of the x-t plane lies past every worm's life (by 1 to 39
    // frames), and most of the oblique one's (worm times 15 to 85), so that the sites of most
    // tiles are all bounded by their ends, exactly, and their pixels are owned from those
    // distances alone (no blocks): ties on the tie pair's bisector x = 25 go to the exact
    // search, and a radius ends the cells inside such tiles.
    const auto s = farWorms();
    auto p = voronoiParams();
    p.transform.timeShift = 20;
    for (const double radius : {0.0, 12.0, 30.0}) {
        SCOPED_TRACE("radius " + std::to_string(radius));
        p.voronoi.radius = radius;
        expectBruteForce(s, p, xtPlane(40), 20);
        expectBruteForce(s, p, obliquePlane({32, 24, 30}, 100, 48), 20);
    }
}

TEST(PlaneVoronoi, BeyondAStraightWormsEndTheConeIsTight)
{
    // A straight worm at speed V, x = 30 + V (t - 10) over t 0..10: past its end, the end is
    // nearest exactly where V (30 - x) <= time_scale^2 (t - 10). Just outside, its line is
    // nearer than its end, by up to a few tenths of a pixel here. A still worm a little ahead
    // of the end (x = 30 + 0.85 V) and one frame longer is nearer than that end but farther
    // than the line across a band there: an end taken as nearest a little too far out hands
    // that band to the wrong worm.
    for (const double V : {1.0, 2.0})
        for (const double k : {1.0, 0.8}) {
            SCOPED_TRACE("speed " + std::to_string(V) + ", time_scale " + std::to_string(k));
            std::vector<solids::Solid> s;
            s.push_back(worm(400, 0, 10, [V](double t) { return std::array<double, 2>{30 + V * (t - 10), 24}; }));
            s.push_back(worm(401, 0, 11, [V](double) { return std::array<double, 2>{30 + 0.85 * V, 24}; }, {0.9, 0.1, 0.1}));
            volume::SliceGeometry g; // x-t at y = 24, a quarter pixel by half a frame, after the end
            g.origin = {-30, 24, 10.2};
            g.du = {0.25, 0, 0};
            g.dv = {0, 0, 0.5};
            g.width = 280;
            g.height = 80;
            auto p = voronoiParams();
            p.voronoi.timeScale = k;
            expectBruteForce(s, p, g);
        }
}

TEST(PlaneVoronoi, BeyondTheLivesAtExtremeTimeScales)
{
    const auto s = farWorms();
    auto p = voronoiParams();
    for (double k : {1e-3, 0.05, 20.0, 1e6}) {
        SCOPED_TRACE("time_scale " + std::to_string(k));
        p.voronoi.timeScale = k;
        expectBruteForce(s, p, obliquePlane({32, 24, 9}, 140, 48));
        expectBruteForce(s, p, steepPlane({25.3, 40, 6}, 0.004, 0.9, 100, 12));
    }
}

TEST(PlaneVoronoi, OneFrameWormsAlone)
{
    // only points: every pixel's nearest is a worm's single point, ties on the bisectors
    std::vector<solids::Solid> s;
    for (int k = 0; k < 6; ++k)
        s.push_back(worm(300 + k, 2 + 3 * k, 2 + 3 * k, [k](double) { return std::array<double, 2>{16.0 + 8 * (k % 3), 16.0 + 16 * (k / 3)}; },
                         {0.1 * k, 0.5, 0.5}));
    auto p = voronoiParams();
    expectBruteForce(s, p, obliquePlane({32, 24, 9}, 140, 48));
    expectBruteForce(s, p, xtPlane(24));
    p.voronoi.timeScale = 0.1;
    expectBruteForce(s, p, obliquePlane({32, 24, 9}, 140, 48));
}

TEST(PlaneVoronoi, TilesSharingTheirCoarseTilesSearchEqualBruteForce)
{
    // Tiles (about 8 units) take their sites from their coarse tile's one search (2 x 2
    // tiles). Odd tile counts leave coarse tiles of one and two tiles at the edges; a radius
    // of 2.5 leaves coarse tiles and tiles with no site, and tiles whose previous tile's owner
    // is not among their coarse tile's boxes; a wide plane reaches past the lives, where a
    // coarse tile's boxes are mostly whole worms' ends.
    const auto s = voronoiWorms();
    auto p = voronoiParams();
    p.voronoi.radius = 2.5;
    expectBruteForce(s, p, obliquePlane({30, 24, 9}, 73, 57));
    p.voronoi.radius = 0;
    p.voronoi.timeScale = 4;
    expectBruteForce(s, p, obliquePlane({30, 24, 9}, 73, 57));
    p.voronoi.timeScale = 1;
    expectBruteForce(s, p, obliquePlane({32, 24, 9}, 171, 41));
}

} // namespace
} // namespace cubist
