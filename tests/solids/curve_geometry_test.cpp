// Worm trajectories against planes and points: analytic crossings of straight and curved worms
// with axis, time and oblique planes, touching and in-plane worms, nearest points against a
// brute-force search, span boxes against dense sampling, and the extremes (1e-12 and 1e12
// coordinates, normals at any scale, one-frame solids, 4 and 1000 control points).
#include <cubist/core/error.h>
#include <cubist/solids/curve_geometry.h>

#include <algorithm>
#include <cmath>
#include <gtest/gtest.h>
#include <limits>
#include <random>

using namespace cubist;
using namespace cubist::solids;

namespace {

/// q(t) = a0 + a1 u + a2 u^2 + a3 u^3 with u = t - c.
struct Cubic {
    double c = 0, a0 = 0, a1 = 0, a2 = 0, a3 = 0;
    double operator()(double t) const
    {
        const double u = t - c;
        return a0 + u * (a1 + u * (a2 + u * a3));
    }
    double d(double t) const
    {
        const double u = t - c;
        return a1 + u * (2 * a2 + 3 * u * a3);
    }
};

/// The B-spline that is exactly q: control point j is q's polar form (blossom) at the three
/// knots around it, t0 + (j - 2) h, t0 + (j - 1) h, t0 + j h (for a line: q at the Greville
/// abscissa t0 + (j - 1) h).
Track exactTrack(double t0, double t1, int count, const Cubic& q)
{
    Track tr{BSplineLayout(t0, t1, count), std::vector<double>(count)};
    const double h = (t1 - t0) / (count - 3);
    for (int j = 0; j < count; ++j) {
        const double u = t0 + (j - 2) * h - q.c, v = u + h, w = v + h;
        tr.control[j] = q.a0 + q.a1 * (u + v + w) / 3 + q.a2 * (u * v + u * w + v * w) / 3 + q.a3 * u * v * w;
    }
    return tr;
}

Cubic line(double a, double b) { return Cubic{0, a, b, 0, 0}; } // a + b t

Track randomTrack(std::mt19937_64& rng, double t0, double t1, int count, double lo, double hi)
{
    std::uniform_real_distribution<double> u(lo, hi);
    Track tr{BSplineLayout(t0, t1, count), std::vector<double>(count)};
    for (double& c : tr.control) c = u(rng);
    return tr;
}

Vec3 pointAt(const Track& x, const Track& y, double t) { return {x.at(t), y.at(t), t}; }

Vec3 unit(Vec3 n) { return (1.0 / length(n)) * n; }

/// Signed distance of the curve point at t to the plane (unit normal).
double planeDistance(const Track& x, const Track& y, double t, Vec3 o, Vec3 n)
{
    return dot(unit(n), pointAt(x, y, t) - o);
}

/// Intervals [t_i, t_i+1] of a dense sampling where the signed distance changes sign.
std::vector<std::pair<double, double>> sampledSignChanges(const Track& x, const Track& y, double t0, double t1,
                                                          Vec3 o, Vec3 n, int samples)
{
    std::vector<std::pair<double, double>> out;
    double prevT = t0, prev = planeDistance(x, y, t0, o, n);
    for (int i = 1; i <= samples; ++i) {
        const double t = t0 + (t1 - t0) * i / samples, v = planeDistance(x, y, t, o, n);
        if ((v < 0) != (prev < 0)) out.emplace_back(prevT, t);
        prevT = t;
        prev = v;
    }
    return out;
}

double distance2(const Track& x, const Track& y, double t, Vec3 p, double k)
{
    const double dx = x.at(t) - p.x, dy = y.at(t) - p.y, dz = k * (t - p.z);
    return dx * dx + dy * dy + dz * dz;
}

/// Brute force: 200000 samples, then golden-section refinement of every sampled local minimum.
double bruteNearest(const Track& x, const Track& y, double t0, double t1, Vec3 p, double k, int samples = 200000)
{
    std::vector<double> v(samples + 1);
    const auto tAt = [&](int i) { return t0 + (t1 - t0) * i / samples; };
    for (int i = 0; i <= samples; ++i) v[i] = distance2(x, y, tAt(i), p, k);
    double best = *std::min_element(v.begin(), v.end());
    const double g = (std::sqrt(5.0) - 1) / 2;
    for (int i = 0; i <= samples; ++i) {
        const bool leftUp = i == 0 || v[i] < v[i - 1], rightUp = i == samples || v[i] <= v[i + 1];
        if (!leftUp || !rightUp) continue;
        double a = tAt(std::max(i - 1, 0)), b = tAt(std::min(i + 1, samples));
        double c = b - g * (b - a), d = a + g * (b - a);
        double fc = distance2(x, y, c, p, k), fd = distance2(x, y, d, p, k);
        for (int it = 0; it < 120; ++it) {
            if (fc < fd) {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = distance2(x, y, c, p, k);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = distance2(x, y, d, p, k);
            }
        }
        best = std::min({best, fc, fd});
    }
    return best;
}

/// nearestOnCurve against the brute force: never worse than it (it is the global minimum), at
/// most 1e-9 better in distance (relative beyond unit distances: squared distances near
/// 1e16 carry no digits at 1e-9), and consistent with the curve at the t it returns.
void expectNearestMatchesBrute(const Track& x, const Track& y, double t0, double t1, Vec3 p, double k,
                               double scale = 1.0)
{
    const CurvePoint cp = nearestOnCurve(x, y, t0, t1, p, k);
    ASSERT_TRUE(std::isfinite(cp.distance2) && std::isfinite(cp.t));
    EXPECT_GE(cp.t, t0);
    EXPECT_LE(cp.t, t1);
    const double brute = bruteNearest(x, y, t0, t1, p, k);
    const double d = std::sqrt(cp.distance2), db = std::sqrt(brute);
    const double tol = 1e-9 * std::max(scale, db);
    EXPECT_LE(d, db + 1e-13 * std::max(scale, db)) << "worse than brute force; p=" << p.x << "," << p.y << ","
                                                   << p.z << " k=" << k;
    EXPECT_NEAR(d, db, tol) << "p=" << p.x << "," << p.y << "," << p.z << " k=" << k;
    const double here = distance2(x, y, cp.t, p, k);
    EXPECT_NEAR(std::sqrt(here), d, 1e-12 * std::max(scale, d)) << "distance2 is not that of the curve at t";
}

Solid worm(const Track& x, const Track& y, double t0, double t1)
{
    Solid s;
    s.kind = SolidKind::Worm;
    s.t0 = t0;
    s.t1 = t1;
    s.tracks = {{"x", x}, {"y", y}};
    return s;
}

} // namespace

// --- power basis ---------------------------------------------------------------------------

TEST(CurveGeometrySpan, PowerBasisMatchesTrackEvaluation)
{
    std::mt19937_64 rng(11);
    for (int count : {4, 9, 40}) {
        const Track tr = randomTrack(rng, 3, 50, count, -20, 80);
        const double h = (50.0 - 3.0) / (count - 3);
        for (int k = 0; k <= count - 4; ++k) {
            const SpanCubic sc = spanCubic(tr, k);
            EXPECT_NEAR(sc.ta, 3 + k * h, 1e-12);
            EXPECT_NEAR(sc.tb, 3 + (k + 1) * h, 1e-12);
            for (double s = 0; s <= 1.0; s += 1.0 / 64) {
                EXPECT_NEAR(sc.at(s), tr.at(sc.time(s)), 1e-12) << "span " << k << " s " << s;
            }
            if (k + 1 <= count - 4) { // C0 across the knot
                EXPECT_NEAR(sc.at(1), spanCubic(tr, k + 1).at(0), 1e-12);
            }
        }
        EXPECT_EQ(spanCubic(tr, 0).time(0), 3.0);
        EXPECT_EQ(spanCubic(tr, count - 4).time(1), 50.0);
    }
}

TEST(CurveGeometrySpan, PowerBasisIsTheTaylorExpansion)
{
    // A cubic's span coefficients are its Taylor coefficients at the span start, times h^i.
    const Cubic q{7, 2, -0.5, 0.03, -0.002};
    const Track tr = exactTrack(0, 30, 13, q); // h = 3
    const double h = 3;
    for (int k = 0; k < 10; ++k) {
        const SpanCubic sc = spanCubic(tr, k);
        const double u = sc.ta - q.c;
        EXPECT_NEAR(sc.c[0], q(sc.ta), 1e-12);
        EXPECT_NEAR(sc.c[1], q.d(sc.ta) * h, 1e-12);
        EXPECT_NEAR(sc.c[2], (q.a2 + 3 * q.a3 * u) * h * h, 1e-12);
        EXPECT_NEAR(sc.c[3], q.a3 * h * h * h, 1e-12);
    }
    EXPECT_THROW(spanCubic(tr, -1), ValueError);
    EXPECT_THROW(spanCubic(tr, 10), ValueError);
}

// --- plane crossings -------------------------------------------------------------------------

TEST(CurveGeometryCrossings, StraightWormsOnAxisTimeAndObliquePlanes)
{
    // x = 3 + 0.5 t, y = 10 - 0.25 t over frames 5..45: fitted (fitFrames) and exact.
    std::vector<double> xs, ys;
    for (int i = 0; i <= 40; ++i) {
        xs.push_back(3 + 0.5 * (5 + i));
        ys.push_back(10 - 0.25 * (5 + i));
    }
    const Track fx = fitFrames(5, xs), fy = fitFrames(5, ys);
    const Track ex = exactTrack(5, 45, 13, line(3, 0.5)), ey = exactTrack(5, 45, 13, line(10, -0.25));
    struct Case {
        Vec3 origin, normal;
        double t;
    };
    std::vector<Case> cases = {
        {{13, 0, 0}, {1, 0, 0}, 20},                   // y-t plane x = 13
        {{0, 2, 0}, {0, 1, 0}, 32},                    // x-t plane y = 2
        {{0, 0, 17.25}, {0, 0, 1}, 17.25},             // time plane
        {{4, 1, 7}, {1, 2, -3}, 38.0 / 3},             // oblique: f = 38 - 3 t
        {{0, 0, 5}, {0, 0, -2}, 5},                    // the first frame, normal reversed
        {{0, 0, 45}, {0, 0, 1}, 45},                   // the last frame
    };
    std::mt19937_64 rng(5);
    std::normal_distribution<double> gauss;
    std::uniform_real_distribution<double> when(5, 45);
    for (int i = 0; i < 200; ++i) { // random oblique planes through a random point of the line
        const double t = when(rng);
        Vec3 n{gauss(rng), gauss(rng), gauss(rng)};
        if (std::abs(dot(unit(n), unit({0.5, -0.25, 1}))) < 0.05) continue; // nearly parallel
        cases.push_back({{3 + 0.5 * t, 10 - 0.25 * t, t}, n, t});
    }
    for (const auto& [x, y] : {std::pair{fx, fy}, std::pair{ex, ey}}) {
        for (const Case& c : cases) {
            const auto ts = planeCrossings(x, y, 5, 45, c.origin, c.normal);
            ASSERT_EQ(ts.size(), 1u) << "plane through " << c.origin.x << "," << c.origin.y << "," << c.origin.z;
            EXPECT_NEAR(ts[0], c.t, 1e-9);
            EXPECT_NEAR(planeDistance(x, y, ts[0], c.origin, c.normal), 0.0, 1e-6);
        }
        EXPECT_TRUE(planeCrossings(x, y, 5, 45, {0, 0, 45.5}, {0, 0, 1}).empty()); // after the worm
        EXPECT_TRUE(planeCrossings(x, y, 5, 45, {0, 0, 4.5}, {0, 0, 1}).empty());  // before it
        EXPECT_TRUE(planeCrossings(x, y, 5, 45, {40, 0, 0}, {1, 0, 0}).empty());   // x never reaches 40
    }
    // The Solid overload reads the worm's tracks and interval.
    const auto ts = planeCrossings(worm(ex, ey, 5, 45), {13, 0, 0}, {1, 0, 0});
    ASSERT_EQ(ts.size(), 1u);
    EXPECT_NEAR(ts[0], 20, 1e-12);
}

TEST(CurveGeometryCrossings, RootsAtKnotsAndEndsAreReportedOnce)
{
    // h = 4: knots at 0, 4, ..., 40. x = t, so the plane x = c crosses at t = c.
    const Track x = exactTrack(0, 40, 13, line(0, 1)), y = exactTrack(0, 40, 13, line(2, 0.1));
    for (int k = 0; k <= 10; ++k) {
        const double knot = 4.0 * k;
        for (const Vec3& n : {Vec3{0, 0, 1}, Vec3{1, 0, 0}, Vec3{1, 0, 1}}) {
            const auto ts = planeCrossings(x, y, 0, 40, {knot, 0, knot}, n);
            ASSERT_EQ(ts.size(), 1u) << "knot " << knot << " normal " << n.x << "," << n.z;
            EXPECT_NEAR(ts[0], knot, 1e-12);
        }
    }
}

TEST(CurveGeometryCrossings, CurvedWormCrossesTwice)
{
    const Cubic q{10, 2, 0, 0.1, 0}; // y = 2 + 0.1 (t - 10)^2
    const Track x = exactTrack(0, 30, 11, line(1, 0.3)), y = exactTrack(0, 30, 11, q);
    const auto ts = planeCrossings(x, y, 0, 30, {0, 4.5, 0}, {0, 1, 0});
    ASSERT_EQ(ts.size(), 2u);
    EXPECT_NEAR(ts[0], 5, 1e-9);
    EXPECT_NEAR(ts[1], 15, 1e-9);
    // A cubic in x crossing x = 0 three times (t = 4, 11, 23), on an oblique plane as well.
    const Cubic c3{0, -4.0 * 11 * 23 * 1e-3, (4 * 11 + 4 * 23 + 11 * 23) * 1e-3, -(4 + 11 + 23) * 1e-3, 1e-3};
    const Track x3 = exactTrack(0, 30, 11, c3);
    const auto t3 = planeCrossings(x3, y, 0, 30, {0, 0, 0}, {1, 0, 0});
    ASSERT_EQ(t3.size(), 3u);
    EXPECT_NEAR(t3[0], 4, 1e-9);
    EXPECT_NEAR(t3[1], 11, 1e-9);
    EXPECT_NEAR(t3[2], 23, 1e-9);
    // The same roots on an oblique plane: with y constant at 6, (x + y - 6) / sqrt(2) = 0.
    const Track yc = exactTrack(0, 30, 11, line(6, 0));
    const auto t4 = planeCrossings(x3, yc, 0, 30, {0, 6, 0}, {1, 1, 0});
    ASSERT_EQ(t4.size(), 3u);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(t4[i], t3[i], 1e-12);
}

TEST(CurveGeometryCrossings, TouchingWormGivesOneCrossing)
{
    // y = 2 + 0.1 (t - c)^2 touches y = 2 at t = c: inside spans, at knots (h = 3.75) and at
    // the interval ends.
    for (double c : {7.3, 7.5, 11.25, 15.123456, 0.0, 30.0, 29.99, 3.75 + 1e-3}) {
        const Track x = exactTrack(0, 30, 11, line(1, 0.3)), y = exactTrack(0, 30, 11, Cubic{c, 2, 0, 0.1, 0});
        const auto ts = planeCrossings(x, y, 0, 30, {0, 2, 0}, {0, 1, 0});
        ASSERT_EQ(ts.size(), 1u) << "touch at " << c;
        ASSERT_TRUE(std::isfinite(ts[0]));
        EXPECT_NEAR(ts[0], c, 1e-9) << "touch at " << c;
        // A plane just below the worm: no crossing; just inside it: two, symmetric about c.
        EXPECT_TRUE(planeCrossings(x, y, 0, 30, {0, 2 - 1e-6, 0}, {0, 1, 0}).empty()) << c;
        if (c > 1 && c < 29) {
            const auto two = planeCrossings(x, y, 0, 30, {0, 2 + 1e-6, 0}, {0, 1, 0});
            ASSERT_EQ(two.size(), 2u) << c;
            EXPECT_NEAR(two[0], c - std::sqrt(1e-5), 1e-8);
            EXPECT_NEAR(two[1], c + std::sqrt(1e-5), 1e-8);
        }
    }
    // Touching within rounding of a knot: the knot and the vertex are both "on" the plane
    // (|f| ~ 1e-15 against rounding of ~1e-12), still one crossing. Where the curve is this
    // flat its contact is known only to sqrt(2 rounding / f'') ~ 4e-6 frames.
    for (double c : {7.5 + 1e-7, 7.5 - 1e-7, 11.25 + 3e-8, 30 - 1e-7, 1e-7}) {
        const Track x = exactTrack(0, 30, 11, line(1, 0.3)), y = exactTrack(0, 30, 11, Cubic{c, 2, 0, 0.1, 0});
        const auto ts = planeCrossings(x, y, 0, 30, {0, 2, 0}, {0, 1, 0});
        ASSERT_EQ(ts.size(), 1u) << "touch at " << c;
        EXPECT_NEAR(ts[0], c, 4e-6) << "touch at " << c;
    }
    // An oblique plane tangent to a curved worm: n . (point - point(tc)) = 0.05 (t - tc)^2.
    const Track x = exactTrack(0, 40, 14, Cubic{12, 0, 0, 0.05, 0}), y = exactTrack(0, 40, 14, line(3, 0.2));
    for (double tc : {17.3, 4.0, 33.1}) {
        const double slope = 0.1 * (tc - 12);
        const Vec3 n{1, 0.7, -slope - 0.7 * 0.2};
        const auto ts = planeCrossings(x, y, 0, 40, pointAt(x, y, tc), n);
        ASSERT_EQ(ts.size(), 1u) << tc;
        EXPECT_NEAR(ts[0], tc, 1e-9);
    }
    // A triple contact (an inflection on the plane) crosses once. Its position is known only
    // to the cube root of rounding (f ~ 1e-2 (t - c)^3 against rounding of about 1e-12).
    const Track yi = exactTrack(0, 30, 11, Cubic{13.7, 2, 0, 0, 0.01});
    const auto ti = planeCrossings(exactTrack(0, 30, 11, line(1, 0.3)), yi, 0, 30, {0, 2, 0}, {0, 1, 0});
    ASSERT_EQ(ti.size(), 1u);
    EXPECT_NEAR(ti[0], 13.7, 1e-3);
}

TEST(CurveGeometryCrossings, WormParallelToThePlaneNeverCrosses)
{
    // A straight worm along (0.5, -0.25, 1) beside planes that contain that direction.
    const Track x = exactTrack(0, 40, 13, line(3, 0.5)), y = exactTrack(0, 40, 13, line(10, -0.25));
    EXPECT_TRUE(planeCrossings(x, y, 0, 40, {4, 10, 0}, {1, 2, 0}).empty());
    EXPECT_TRUE(planeCrossings(x, y, 0, 40, {3 + 1e-9, 10, 0}, {2, 0, -1}).empty());
    // A curved worm that stays above the plane (y on other knots than x: the general path).
    const Track yq = exactTrack(0, 30, 11, Cubic{10, 2, 0, 0.1, 0});
    EXPECT_TRUE(planeCrossings(x, yq, 0, 30, {0, 1.9, 0}, {0, 1, 0}).empty());
}

TEST(CurveGeometryCrossings, WormInThePlaneGivesTheEndsOfItsRun)
{
    // A worm standing still at x = 5, cut by the y-t plane through its column.
    const Track x5 = exactTrack(0, 40, 13, line(5, 0)), y = exactTrack(0, 40, 13, line(3, 0.2));
    auto ts = planeCrossings(x5, y, 0, 40, {5, 0, 0}, {1, 0, 0});
    ASSERT_EQ(ts.size(), 2u);
    EXPECT_EQ(ts[0], 0.0);
    EXPECT_EQ(ts[1], 40.0);
    // A straight worm lying in an oblique plane (n . direction = 0.5 - 0.5 = 0).
    const Track xl = exactTrack(0, 40, 13, line(2, 0.5)), yl = exactTrack(0, 40, 13, line(3, -0.25));
    ts = planeCrossings(xl, yl, 0, 40, {2, 3, 0}, {1, 2, 0});
    ASSERT_EQ(ts.size(), 2u);
    EXPECT_EQ(ts[0], 0.0);
    EXPECT_EQ(ts[1], 40.0);
    // In the plane only over spans 2..4 (t in [8, 20]): control points 5 there, rising on
    // both sides. The curve meets and leaves the plane with cubic contact (B-splines are C2),
    // so the ends are known to the cube root of rounding.
    Track xp{BSplineLayout(0, 28, 10), {7, 6, 5, 5, 5, 5, 5, 5, 6, 7}};
    const Track yp = exactTrack(0, 28, 10, line(3, 0.2));
    ts = planeCrossings(xp, yp, 0, 28, {5, 0, 0}, {1, 0, 0});
    ASSERT_EQ(ts.size(), 2u);
    EXPECT_NEAR(ts[0], 8, 1e-3);
    EXPECT_NEAR(ts[1], 20, 1e-3);
    // The same worm cut where it is not in the plane: two ordinary crossings of x = 5.5.
    ts = planeCrossings(xp, yp, 0, 28, {5.5, 0, 0}, {1, 0, 0});
    ASSERT_EQ(ts.size(), 2u);
    for (double t : ts) EXPECT_NEAR(xp.at(t), 5.5, 1e-12);
}

TEST(CurveGeometryCrossings, RandomCurvesMatchSampledSignChanges)
{
    std::mt19937_64 rng(2024);
    std::normal_distribution<double> gauss;
    std::uniform_real_distribution<double> u01(0, 1);
    int total = 0;
    for (int count : {4, 10, 40}) {
        for (int rep = 0; rep < 4; ++rep) {
            const Track x = randomTrack(rng, 0, 60, count, 0, 100), y = randomTrack(rng, 0, 60, count, 0, 80);
            for (int p = 0; p < 6; ++p) {
                const Vec3 n{gauss(rng), gauss(rng), gauss(rng)};
                const Vec3 o{100 * u01(rng), 80 * u01(rng), 60 * u01(rng)};
                const auto ts = planeCrossings(x, y, 0, 60, o, n);
                const auto sampled = sampledSignChanges(x, y, 0, 60, o, n, 200000);
                ASSERT_EQ(ts.size(), sampled.size()) << "count " << count;
                for (std::size_t i = 0; i < ts.size(); ++i) {
                    EXPECT_GE(ts[i], sampled[i].first);
                    EXPECT_LE(ts[i], sampled[i].second);
                    EXPECT_NEAR(planeDistance(x, y, ts[i], o, n), 0.0, 1e-9);
                    if (i) {
                        EXPECT_GT(ts[i], ts[i - 1]);
                    }
                }
                total += int(ts.size());
            }
        }
    }
    EXPECT_GT(total, 50); // the planes did cut the curves
}

TEST(CurveGeometryCrossings, DifferentLayoutsAndAnIntervalBeyondThem)
{
    // x and y on different knots, the interval wider than both (the tracks hold outside).
    std::mt19937_64 rng(77);
    std::normal_distribution<double> gauss;
    const Track x = randomTrack(rng, 0, 20, 8, 0, 50), y = randomTrack(rng, 2, 18, 11, 0, 50);
    int total = 0;
    for (int p = 0; p < 30; ++p) {
        const Vec3 n{gauss(rng), gauss(rng), 0.2 * gauss(rng)};
        const Vec3 o{25 + 5 * gauss(rng), 25 + 5 * gauss(rng), 10 + 5 * gauss(rng)};
        const auto ts = planeCrossings(x, y, -3, 25, o, n);
        const auto sampled = sampledSignChanges(x, y, -3, 25, o, n, 200000);
        ASSERT_EQ(ts.size(), sampled.size());
        for (std::size_t i = 0; i < ts.size(); ++i) {
            EXPECT_GE(ts[i], sampled[i].first);
            EXPECT_LE(ts[i], sampled[i].second);
            EXPECT_NEAR(planeDistance(x, y, ts[i], o, n), 0.0, 1e-9);
        }
        total += int(ts.size());
    }
    EXPECT_GT(total, 10);
    EXPECT_EQ(spanBoxes(x, y, -3, 25).size(), 12u); // 11 knots inside (-3, 25): 12 pieces
    // A time plane in the held stretch before the tracks start.
    const auto ts = planeCrossings(x, y, -3, 25, {0, 0, -1.5}, {0, 0, 1});
    ASSERT_EQ(ts.size(), 1u);
    EXPECT_NEAR(ts[0], -1.5, 1e-12);
}

TEST(CurveGeometryCrossings, NormalsAtAnyScale)
{
    const Track x = exactTrack(5, 45, 13, line(3, 0.5)), y = exactTrack(5, 45, 13, line(10, -0.25));
    const Vec3 o{4, 1, 7};
    for (double s : {1e-150, 1e-100, 1e-10, 1.0, 1e10, 1e150, 1e300}) {
        const auto ts = planeCrossings(x, y, 5, 45, o, s * Vec3{1, 2, -3});
        ASSERT_EQ(ts.size(), 1u) << s;
        EXPECT_NEAR(ts[0], 38.0 / 3, 1e-12) << s;
    }
    // Components across the whole range at once: effectively the plane x = 13.
    const auto ts = planeCrossings(x, y, 5, 45, {13, 0, 0}, {1e300, 1e-150, -1e-150});
    ASSERT_EQ(ts.size(), 1u);
    EXPECT_NEAR(ts[0], 20, 1e-12);
    const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
    for (const Vec3& bad : {Vec3{0, 0, 0}, Vec3{-0.0, 0, 0}, Vec3{nan, 0, 1}, Vec3{inf, 0, 0}, Vec3{1, -inf, 0}})
        EXPECT_THROW(planeCrossings(x, y, 5, 45, o, bad), ValueError);
    EXPECT_THROW(planeCrossings(x, y, 5, 45, {nan, 0, 0}, {1, 0, 0}), ValueError);
    EXPECT_THROW(planeCrossings(x, y, 5, 45, {0, 0, inf}, {1, 0, 0}), ValueError);
}

TEST(CurveGeometryCrossings, CoordinatesAtExtremeScales)
{
    for (double s : {1e-12, 1.0, 1e12}) {
        // x = s (3 + 0.5 t), y = s (10 - 0.25 t) over [0, 40].
        const Track x = exactTrack(0, 40, 13, Cubic{0, 3 * s, 0.5 * s, 0, 0});
        const Track y = exactTrack(0, 40, 13, Cubic{0, 10 * s, -0.25 * s, 0, 0});
        struct Case {
            Vec3 origin, normal;
        };
        // All cross at t = 20, where the worm is at s (13, 5).
        const Case cases[] = {{{13 * s, 0, 0}, {1, 0, 0}},
                              {{0, 5 * s, 0}, {0, 1, 0}},
                              {{0, 0, 20}, {0, 0, 1}},
                              {{13 * s, 5 * s, 0}, {1, -1, 0}},
                              {{13 * s, 0, 20}, {1, 0, s}}};
        for (const Case& c : cases) {
            const auto ts = planeCrossings(x, y, 0, 40, c.origin, c.normal);
            ASSERT_EQ(ts.size(), 1u) << "scale " << s;
            EXPECT_NEAR(ts[0], 20, 1e-9) << "scale " << s;
            // On the plane to the precision of the coordinates themselves.
            EXPECT_LE(std::abs(planeDistance(x, y, ts[0], c.origin, c.normal)), 1e-12 * std::max(s, 1.0))
                << "scale " << s;
        }
    }
}

TEST(CurveGeometryCrossings, OneFrameSolid)
{
    const Track x = fitFrames(12, {4.25}), y = fitFrames(12, {7.5}); // t0 == t1 == 12
    ASSERT_EQ(x.layout.t0(), x.layout.t1());
    const double px = x.at(12), py = y.at(12);
    EXPECT_NEAR(px, 4.25, 1e-9);
    auto ts = planeCrossings(x, y, 12, 12, {0, 0, 12}, {0, 0, 1});
    ASSERT_EQ(ts.size(), 1u);
    EXPECT_EQ(ts[0], 12.0);
    ts = planeCrossings(x, y, 12, 12, {px, 0, 0}, {1, 0, 0});
    ASSERT_EQ(ts.size(), 1u);
    EXPECT_EQ(ts[0], 12.0);
    ts = planeCrossings(x, y, 12, 12, {px, py, 12}, {1, -2, 0.5}); // oblique through the point
    ASSERT_EQ(ts.size(), 1u);
    EXPECT_TRUE(planeCrossings(x, y, 12, 12, {0, 0, 12.5}, {0, 0, 1}).empty());
    EXPECT_TRUE(planeCrossings(x, y, 12, 12, {px + 0.01, 0, 0}, {1, 0, 0}).empty());
    const auto boxes = spanBoxes(x, y, 12, 12);
    ASSERT_EQ(boxes.size(), 1u);
    EXPECT_EQ(boxes[0].lo.z, 12.0);
    EXPECT_EQ(boxes[0].hi.z, 12.0);
    EXPECT_LE(boxes[0].lo.x, px);
    EXPECT_GE(boxes[0].hi.x, px);
    const CurvePoint cp = nearestOnCurve(x, y, 12, 12, {1, 3, 10}, 2);
    EXPECT_EQ(cp.t, 12.0);
    EXPECT_NEAR(cp.distance2, (px - 1) * (px - 1) + (py - 3) * (py - 3) + 16, 1e-12);
}

TEST(CurveGeometryCrossings, ThousandControlPoints)
{
    std::mt19937_64 rng(9);
    std::normal_distribution<double> step(0, 2);
    Track x{BSplineLayout(0, 3988, 1000), std::vector<double>(1000)}, y = x; // h = 4
    double px = 300, py = 200;
    for (int j = 0; j < 1000; ++j) {
        x.control[j] = px += step(rng);
        y.control[j] = py += step(rng);
    }
    const auto tt = planeCrossings(x, y, 0, 3988, {0, 0, 1234.5}, {0, 0, 1});
    ASSERT_EQ(tt.size(), 1u);
    EXPECT_NEAR(tt[0], 1234.5, 1e-9);
    const Vec3 o{x.at(2000), 0, 0}, n{1, 0, 0};
    const auto ts = planeCrossings(x, y, 0, 3988, o, n);
    const auto sampled = sampledSignChanges(x, y, 0, 3988, o, n, 2000000);
    ASSERT_EQ(ts.size(), sampled.size());
    ASSERT_GE(ts.size(), 1u);
    for (std::size_t i = 0; i < ts.size(); ++i) {
        EXPECT_GE(ts[i], sampled[i].first);
        EXPECT_LE(ts[i], sampled[i].second);
        EXPECT_NEAR(x.at(ts[i]), o.x, 1e-9);
    }
    EXPECT_EQ(spanBoxes(x, y, 0, 3988).size(), 997u);
}

// --- nearest points ----------------------------------------------------------------------------

TEST(CurveGeometryNearest, MatchesBruteForceOnRandomCurves)
{
    std::mt19937_64 rng(31337);
    std::uniform_real_distribution<double> u01(0, 1);
    std::normal_distribution<double> gauss;
    for (int count : {4, 7, 15}) {
        for (int rep = 0; rep < 2; ++rep) {
            const Track x = randomTrack(rng, 0, 30, count, 0, 100), y = randomTrack(rng, 0, 30, count, 0, 60);
            for (double k : {0.0, 0.5, 1.0, 1e6}) {
                const Vec3 near{100 * u01(rng), 60 * u01(rng), 30 * u01(rng)};
                const Vec3 far{1e4 * gauss(rng), 1e4 * gauss(rng), 30 * u01(rng)};
                const Vec3 onCurve = pointAt(x, y, 30 * u01(rng));
                const Vec3 beforeStart{50, 30, -20};
                for (const Vec3& p : {near, far, onCurve, beforeStart}) expectNearestMatchesBrute(x, y, 0, 30, p, k);
            }
        }
    }
}

TEST(CurveGeometryNearest, ExactOnAKnownCurve)
{
    // x = t, y = 0.1 t^2 (a parabola), p = (0, 10, any) with timeScale 0: the squared distance
    // t^2 + (0.1 t^2 - 10)^2 has derivative 0.04 t^3 - 2 t, so its minima are at t^2 = 50
    // (distance2 50 + 25 = 75; t = 0 gives 100).
    const Track x = exactTrack(-10, 10, 9, line(0, 1)), y = exactTrack(-10, 10, 9, Cubic{0, 0, 0, 0.1, 0});
    const CurvePoint cp = nearestOnCurve(x, y, -10, 10, {0, 10, 123}, 0);
    EXPECT_NEAR(std::abs(cp.t), std::sqrt(50.0), 1e-9);
    EXPECT_NEAR(cp.distance2, 75, 1e-12);
    // On the curve: distance 0 at that t.
    const CurvePoint on = nearestOnCurve(x, y, -10, 10, pointAt(x, y, 3.21), 1);
    EXPECT_NEAR(on.t, 3.21, 1e-9);
    EXPECT_LT(on.distance2, 1e-24);
    // timeScale 1e6: the time term dominates, t is pinned to p.z.
    const CurvePoint pinned = nearestOnCurve(x, y, -10, 10, {40, -30, 2.5}, 1e6);
    EXPECT_NEAR(pinned.t, 2.5, 1e-6);
}

TEST(CurveGeometryNearest, ExtremeScalesAndLayouts)
{
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> u01(0, 1);
    const Track x = randomTrack(rng, 0, 30, 9, 0, 100), y = randomTrack(rng, 0, 30, 9, 0, 60);
    const Vec3 p{37, 21, 11};
    const CurvePoint ref = nearestOnCurve(x, y, 0, 30, p, 0.7);
    for (double s : {1e-12, 1e12}) {
        // Scale space and the time scale together: the same minimiser, distance2 times s^2.
        Track xs = x, ys = y;
        for (double& c : xs.control) c *= s;
        for (double& c : ys.control) c *= s;
        const Vec3 ps{p.x * s, p.y * s, p.z};
        const CurvePoint cp = nearestOnCurve(xs, ys, 0, 30, ps, 0.7 * s);
        EXPECT_NEAR(cp.t, ref.t, 1e-9) << s;
        EXPECT_NEAR(cp.distance2 / (s * s), ref.distance2, 1e-9 * ref.distance2) << s;
        expectNearestMatchesBrute(xs, ys, 0, 30, ps, 0.7 * s, s);
        expectNearestMatchesBrute(xs, ys, 0, 30, {s * 1e4, -s * 5e3, 3}, 0, s); // far away
    }
    // Four control points; different layouts and an interval beyond them.
    const Track x4 = randomTrack(rng, 0, 10, 4, 0, 20), y4 = randomTrack(rng, 0, 10, 4, 0, 20);
    expectNearestMatchesBrute(x4, y4, 0, 10, {10, 10, 5}, 1);
    const Track xa = randomTrack(rng, 0, 20, 8, 0, 50), ya = randomTrack(rng, 2, 18, 11, 0, 50);
    expectNearestMatchesBrute(xa, ya, -3, 25, {25, 25, 10}, 1);
    expectNearestMatchesBrute(xa, ya, -3, 25, {25, 25, -10}, 3); // nearest in the held stretch
    // A thousand control points, random walk.
    std::normal_distribution<double> step(0, 2);
    Track xl{BSplineLayout(0, 3988, 1000), std::vector<double>(1000)}, yl = xl;
    double px = 300, py = 200;
    for (int j = 0; j < 1000; ++j) {
        xl.control[j] = px += step(rng);
        yl.control[j] = py += step(rng);
    }
    expectNearestMatchesBrute(xl, yl, 0, 3988, {xl.at(1500) + 3, yl.at(1700), 1600}, 0.01);
    expectNearestMatchesBrute(xl, yl, 0, 3988, {0, 0, 0}, 0);
    // The Solid overload.
    const CurvePoint viaSolid = nearestOnCurve(worm(x, y, 0, 30), p, 0.7);
    EXPECT_EQ(viaSolid.t, ref.t);
    EXPECT_EQ(viaSolid.distance2, ref.distance2);
}

TEST(CurveGeometryNearest, PreparedSpansAreNearestOnCurveBitForBit)
{
    // nearestOnSpans: the same result as nearestOnCurve; with a cutoff at or above the minimum
    // still the same, below it something beyond the cutoff; over a subset of spans holding
    // the minimiser's span and leaving out only farther spans, the same again.
    std::mt19937_64 rng(77);
    std::uniform_real_distribution<double> u01(0, 1);
    for (int count : {4, 9, 20}) {
        const Track x = randomTrack(rng, 0, 30, count, 0, 100), y = randomTrack(rng, 0, 30, count, 0, 60);
        const CurveSpans cs = curveSpans(x, y, 0, 30);
        const auto boxes = spanBoxes(x, y, 0, 30);
        ASSERT_EQ(cs.spans.size(), boxes.size());
        for (double k : {0.0, 1.0, 3.0}) {
            for (int rep = 0; rep < 40; ++rep) {
                const Vec3 p{120 * u01(rng) - 10, 80 * u01(rng) - 10, 50 * u01(rng) - 10};
                const CurvePoint ref = nearestOnCurve(x, y, 0, 30, p, k);
                const CurvePoint a = nearestOnSpans(cs, p, k);
                EXPECT_EQ(a.t, ref.t);
                EXPECT_EQ(a.distance2, ref.distance2);
                const CurvePoint at = nearestOnSpans(cs, p, k, ref.distance2);
                EXPECT_EQ(at.t, ref.t);
                EXPECT_EQ(at.distance2, ref.distance2);
                if (ref.distance2 > 0) EXPECT_GT(nearestOnSpans(cs, p, k, 0.5 * ref.distance2).distance2, 0.5 * ref.distance2);
                // the spans whose box is within the minimum: every other one is farther
                std::vector<std::uint32_t> near;
                for (std::uint32_t i = 0; i < boxes.size(); ++i)
                    if (boxDistance2(boxes[i], p, k) <= ref.distance2) near.push_back(i);
                ASSERT_FALSE(near.empty());
                const CurvePoint sub = nearestOnSpans(cs, near.data(), near.size(), p, k);
                EXPECT_EQ(sub.t, ref.t);
                EXPECT_EQ(sub.distance2, ref.distance2);
                // a subset without them is never nearer
                std::vector<std::uint32_t> far;
                for (std::uint32_t i = 0; i < boxes.size(); ++i)
                    if (boxDistance2(boxes[i], p, k) > ref.distance2) far.push_back(i);
                if (!far.empty()) EXPECT_GT(nearestOnSpans(cs, far.data(), far.size(), p, k).distance2, ref.distance2);
            }
        }
        const std::uint32_t bad[2] = {1, 0};
        EXPECT_THROW(nearestOnSpans(cs, bad, 2, {1, 1, 1}, 1), ValueError);
        const std::uint32_t out[1] = {std::uint32_t(cs.spans.size())};
        EXPECT_THROW(nearestOnSpans(cs, out, 1, {1, 1, 1}, 1), ValueError);
    }
}

// --- boxes, tangent, errors -----------------------------------------------------------------------

TEST(CurveGeometryBoxes, ContainTheCurveAndAreTight)
{
    std::mt19937_64 rng(123);
    for (int count : {4, 12}) {
        for (double s : {1e-12, 1.0, 1e12}) {
            Track x = randomTrack(rng, 0, 30, count, -50, 100), y = randomTrack(rng, 0, 30, count, 0, 60);
            for (double& c : x.control) c *= s;
            for (double& c : y.control) c *= s;
            const auto boxes = spanBoxes(x, y, 0, 30);
            ASSERT_EQ(boxes.size(), std::size_t(count - 3));
            for (std::size_t b = 0; b < boxes.size(); ++b) {
                const CurveBox& box = boxes[b];
                EXPECT_NEAR(box.lo.z, 30.0 * b / (count - 3), 1e-12);
                EXPECT_NEAR(box.hi.z, 30.0 * (b + 1) / (count - 3), 1e-12);
                double lx = INFINITY, hx = -INFINITY, ly = INFINITY, hy = -INFINITY;
                const int n = 100000;
                for (int i = 0; i <= n; ++i) {
                    const double t = box.lo.z + (box.hi.z - box.lo.z) * i / n;
                    const double vx = x.at(t), vy = y.at(t);
                    ASSERT_GE(vx, box.lo.x);
                    ASSERT_LE(vx, box.hi.x);
                    ASSERT_GE(vy, box.lo.y);
                    ASSERT_LE(vy, box.hi.y);
                    lx = std::min(lx, vx), hx = std::max(hx, vx), ly = std::min(ly, vy), hy = std::max(hy, vy);
                }
                // Tight: the box is the curve's own extent (sampling misses at most ~1e-8 of it),
                // not its control points' hull.
                const double tol = 1e-7 * s;
                EXPECT_NEAR(box.lo.x, lx, tol);
                EXPECT_NEAR(box.hi.x, hx, tol);
                EXPECT_NEAR(box.lo.y, ly, tol);
                EXPECT_NEAR(box.hi.y, hy, tol);
            }
        }
    }
}

TEST(CurveGeometryBoxes, BoxDistanceIsALowerBound)
{
    std::mt19937_64 rng(8);
    std::uniform_real_distribution<double> u01(0, 1);
    const Track x = randomTrack(rng, 0, 30, 10, 0, 100), y = randomTrack(rng, 0, 30, 10, 0, 60);
    const auto boxes = spanBoxes(x, y, 0, 30);
    for (int rep = 0; rep < 20; ++rep) {
        const Vec3 p{150 * u01(rng) - 25, 90 * u01(rng) - 15, 40 * u01(rng) - 5};
        const double k = rep % 2 ? 1.0 : 0.0;
        double least = INFINITY;
        for (const CurveBox& b : boxes) {
            const double lb = boxDistance2(b, p, k);
            least = std::min(least, lb);
            for (int i = 0; i <= 1000; ++i) {
                const double t = b.lo.z + (b.hi.z - b.lo.z) * i / 1000;
                ASSERT_LE(lb, distance2(x, y, t, p, k));
            }
        }
        EXPECT_LE(least, nearestOnCurve(x, y, 0, 30, p, k).distance2);
    }
    const CurveBox b{{0, 0, 0}, {1, 1, 1}};
    EXPECT_EQ(boxDistance2(b, {0.5, 0.5, 0.5}, 1), 0.0);
    EXPECT_EQ(boxDistance2(b, {3, -1, 0.5}, 1), 4.0 + 1.0);
    EXPECT_EQ(boxDistance2(b, {0.5, 0.5, 4}, 2), 36.0);
}

TEST(CurveGeometryTangent, IsTheDerivativeWithUnitTime)
{
    const Cubic qx{7, 2, -0.5, 0.03, -0.002}, qy{3, 1, 0.2, -0.01, 0.001};
    const Track x = exactTrack(0, 30, 13, qx), y = exactTrack(0, 30, 13, qy);
    for (double t : {0.0, 1.3, 7.5, 15.0, 29.9}) {
        const Vec3 tg = curveTangent(x, y, t);
        EXPECT_NEAR(tg.x, qx.d(t), 1e-10);
        EXPECT_NEAR(tg.y, qy.d(t), 1e-10);
        EXPECT_EQ(tg.z, 1.0);
    }
    const Vec3 held = curveTangent(x, y, 40); // held past the end
    EXPECT_EQ(held.x, 0.0);
    EXPECT_EQ(held.z, 1.0);
}

TEST(CurveGeometryErrors, BadInputsAreRefusedByName)
{
    const Track x = exactTrack(0, 30, 8, line(1, 1)), y = exactTrack(0, 30, 8, line(2, 1));
    const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
    Track shortTrack = x;
    shortTrack.control.pop_back();
    Track nanTrack = y;
    nanTrack.control[3] = nan;
    EXPECT_THROW(planeCrossings(shortTrack, y, 0, 30, {}, {1, 0, 0}), ValueError);
    EXPECT_THROW(planeCrossings(x, nanTrack, 0, 30, {}, {1, 0, 0}), ValueError);
    EXPECT_THROW(planeCrossings(x, y, 30, 0, {}, {1, 0, 0}), ValueError);
    EXPECT_THROW(planeCrossings(x, y, nan, 30, {}, {1, 0, 0}), ValueError);
    EXPECT_THROW(nearestOnCurve(x, y, 0, inf, {}, 1), ValueError);
    EXPECT_THROW(nearestOnCurve(x, y, 0, 30, {nan, 0, 0}, 1), ValueError);
    EXPECT_THROW(nearestOnCurve(x, y, 0, 30, {}, -1), ValueError);
    EXPECT_THROW(nearestOnCurve(x, y, 0, 30, {}, nan), ValueError);
    EXPECT_THROW(nearestOnCurve(x, y, 0, 30, {}, inf), ValueError);
    EXPECT_THROW(spanBoxes(x, nanTrack, 0, 30), ValueError);
    EXPECT_THROW(spanCubic(shortTrack, 0), ValueError);
    try {
        planeCrossings(x, nanTrack, 0, 30, {}, {1, 0, 0});
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("track y control point 3"), std::string::npos) << e.what();
    }
    try {
        planeCrossings(x, y, 0, 30, {}, {0, 0, 0});
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("normal"), std::string::npos) << e.what();
    }
}
