// Worm trajectories against planes and points, exactly, span by span in the power basis
// (Klein et al. 2002, section 4, @cite klein2002).
#include <cubist/core/error.h>
#include <cubist/solids/curve_geometry.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>

namespace cubist::solids {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
/// A value within this many ulps of its inputs' magnitude is zero: several times the error of
/// converting control points to the power basis and evaluating the cubic by Horner.
constexpr double kRoundingUlps = 64;

std::string num(double v)
{
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
}

std::string str(const Vec3& v) { return "(" + num(v.x) + ", " + num(v.y) + ", " + num(v.z) + ")"; }

bool finite(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// --- polynomials p(s) = sum_k p[k] s^k on [0, 1], degree <= 6 ---

/// Room for the roots of any polynomial handled here: a degree-n polynomial yields at most
/// (roots of its derivative) + 2 values, so at most 2n - 1 <= 11 even in floating point.
constexpr int kRootRoom = 16;

double horner(const double* p, int n, double s)
{
    double v = p[n];
    for (int k = n - 1; k >= 0; --k) v = v * s + p[k];
    return v;
}

void horner(const double* p, int n, double s, double& v, double& d)
{
    v = p[n];
    d = 0;
    for (int k = n - 1; k >= 0; --k) {
        d = d * s + v;
        v = v * s + p[k];
    }
}

/// The root of p in (lo, hi), where p(lo) has the sign loNegative says and p(hi) the other:
/// Newton steps while they stay inside the bracket and shrink fast, bisection otherwise
/// (Numerical Recipes' rtsafe), to the last bit.
double refineRoot(const double* p, int n, double lo, double hi, bool loNegative)
{
    double x = lo + 0.5 * (hi - lo);
    double step = hi - lo, stepOld = step;
    for (int it = 0; it < 256; ++it) {
        double f, df;
        horner(p, n, x, f, df);
        if (f == 0) return x;
        if ((f < 0) == loNegative)
            lo = x;
        else
            hi = x;
        double xn = x - f / df; // NaN or Inf when df == 0: bisection below
        const bool newton = xn > lo && xn < hi && std::abs(2 * f) <= std::abs(stepOld * df);
        stepOld = step;
        if (!newton) {
            xn = lo + 0.5 * (hi - lo);
            if (!(xn > lo && xn < hi)) return x; // the bracket is two adjacent doubles
        }
        step = xn - x;
        if (std::abs(step) <= 2 * kEps * std::abs(xn)) return xn;
        x = xn;
    }
    return x;
}

/// The roots of p (degree <= n <= 6) in [0, 1], ascending, each once: every sign change, and
/// every end of a monotone piece where p is exactly 0. The monotone pieces are cut at the
/// roots of p', found the same way (recursively down to a linear base case): between
/// consecutive roots of p' the polynomial is monotone, so it has at most one root there and
/// the signs at the two ends bracket it. No leading coefficient is ever divided by, so small
/// ones are harmless. Returns the count; out needs kRootRoom values.
int rootsIn01(const double* p, int n, double* out)
{
    while (n > 0 && p[n] == 0) --n;
    if (n == 0) return 0;
    if (n == 1) {
        const double s = -p[0] / p[1];
        if (s >= 0 && s <= 1) {
            out[0] = s;
            return 1;
        }
        return 0;
    }
    double d[6];
    for (int k = 1; k <= n; ++k) d[k - 1] = k * p[k];
    double crit[kRootRoom];
    const int nc = rootsIn01(d, n - 1, crit);
    double br[kRootRoom + 2], v[kRootRoom + 2];
    int nb = 0;
    br[nb++] = 0;
    for (int i = 0; i < nc; ++i)
        if (crit[i] > br[nb - 1] && crit[i] < 1) br[nb++] = crit[i];
    br[nb++] = 1;
    for (int i = 0; i < nb; ++i) v[i] = horner(p, n, br[i]);
    int count = 0;
    for (int i = 0; i < nb && count < kRootRoom; ++i) {
        if (v[i] == 0) {
            out[count++] = br[i];
        } else if (i + 1 < nb && v[i + 1] != 0 && (v[i] < 0) != (v[i + 1] < 0)) {
            out[count++] = refineRoot(p, n, br[i], br[i + 1], v[i] < 0);
        }
    }
    return count;
}

/// The range of a cubic on [0, 1] from its Bernstein coefficients (convex hull property).
void bernsteinRange(const double* c, double& lo, double& hi)
{
    const double b[4] = {c[0], c[0] + c[1] / 3, c[0] + (2 * c[1] + c[2]) / 3, c[0] + c[1] + c[2] + c[3]};
    lo = std::min({b[0], b[1], b[2], b[3]});
    hi = std::max({b[0], b[1], b[2], b[3]});
}

// --- tracks as pieces of cubics ---

double knotTime(const BSplineLayout& l, int k)
{
    const int n = l.count() - 3;
    if (k <= 0) return l.t0();
    if (k >= n) return l.t1();
    return l.t0() + (l.t1() - l.t0()) * k / n;
}

SpanCubic spanOf(const Track& tr, int k)
{
    SpanCubic sc;
    const double* P = tr.control.data() + k;
    // The uniform cubic B-spline basis matrix, rows by power of s.
    sc.c[0] = (P[0] + 4 * P[1] + P[2]) / 6;
    sc.c[1] = (P[2] - P[0]) / 2;
    sc.c[2] = (P[0] - 2 * P[1] + P[2]) / 2;
    sc.c[3] = (P[3] - P[0] + 3 * (P[1] - P[2])) / 6;
    sc.ta = knotTime(tr.layout, k);
    sc.tb = knotTime(tr.layout, k + 1);
    return sc;
}

double controlMagnitude(const Track& tr, int k)
{
    const double* P = tr.control.data() + k;
    return std::max({std::abs(P[0]), std::abs(P[1]), std::abs(P[2]), std::abs(P[3])});
}

/// A piece of the trajectory on which x and y are single cubics in s in [0, 1].
struct Piece {
    double ta = 0, tb = 0;
    double x[4] = {0, 0, 0, 0}, y[4] = {0, 0, 0, 0};
    double magX = 0, magY = 0; ///< magnitude of the values behind x and y: their rounding scale
    double time(double s) const { return s <= 0.5 ? ta + s * (tb - ta) : tb - (1 - s) * (tb - ta); }
};

/// A track on [a, b] (inside one of its spans, or where it holds) as a cubic in s in [0, 1].
void trackOn(const Track& tr, double a, double b, double* out, double& mag)
{
    const BSplineLayout& l = tr.layout;
    const int n = l.count() - 3;
    const bool flat = l.t1() == l.t0();
    if (flat || b <= l.t0() || a >= l.t1()) { // held at an end value
        const bool atEnd = !flat && a >= l.t1();
        const SpanCubic sc = spanOf(tr, atEnd ? n - 1 : 0);
        out[0] = atEnd ? sc.at(1) : sc.c[0];
        out[1] = out[2] = out[3] = 0;
        mag = controlMagnitude(tr, atEnd ? n - 1 : 0);
        return;
    }
    const double m = a + 0.5 * (b - a);
    int k = std::clamp(int((m - l.t0()) / (l.t1() - l.t0()) * n), 0, n - 1);
    while (k > 0 && m < knotTime(l, k)) --k;
    while (k < n - 1 && m >= knotTime(l, k + 1)) ++k;
    const SpanCubic sc = spanOf(tr, k);
    mag = controlMagnitude(tr, k);
    if (a == sc.ta && b == sc.tb) { // the whole span: the basis-matrix coefficients as they are
        std::copy(sc.c, sc.c + 4, out);
        return;
    }
    // Part of the span: substitute s = sa + d * sigma (a Taylor shift and a scaling).
    const double w = sc.tb - sc.ta, sa = (a - sc.ta) / w, d = (b - a) / w;
    const double* c = sc.c;
    out[0] = c[0] + sa * (c[1] + sa * (c[2] + sa * c[3]));
    out[1] = (c[1] + sa * (2 * c[2] + 3 * c[3] * sa)) * d;
    out[2] = (c[2] + 3 * c[3] * sa) * d * d;
    out[3] = c[3] * d * d * d;
}

Piece pieceOf(const Track& x, const Track& y, double a, double b)
{
    Piece pc;
    pc.ta = a;
    pc.tb = b;
    trackOn(x, a, b, pc.x, pc.magX);
    trackOn(y, a, b, pc.y, pc.magY);
    return pc;
}

/// Calls fn(piece) for the pieces of the trajectory over [t0, t1] in increasing t: the spans
/// themselves when x and y share a layout over exactly [t0, t1], otherwise the intervals
/// between all knots of both layouts inside [t0, t1]. A one-frame interval is one piece with
/// ta == tb.
template <class Fn> void forEachPiece(const Track& x, const Track& y, double t0, double t1, Fn&& fn)
{
    if (t1 == t0) {
        fn(pieceOf(x, y, t0, t0));
        return;
    }
    const BSplineLayout& l = x.layout;
    if (l == y.layout && l.t0() == t0 && l.t1() == t1) {
        for (int k = 0; k < l.count() - 3; ++k) {
            Piece pc;
            const SpanCubic sx = spanOf(x, k), sy = spanOf(y, k);
            pc.ta = sx.ta;
            pc.tb = sx.tb;
            std::copy(sx.c, sx.c + 4, pc.x);
            std::copy(sy.c, sy.c + 4, pc.y);
            pc.magX = controlMagnitude(x, k);
            pc.magY = controlMagnitude(y, k);
            fn(static_cast<const Piece&>(pc));
        }
        return;
    }
    std::vector<double> br{t0, t1};
    const auto knots = [&](const BSplineLayout& k) {
        for (int i = 0; i <= k.count() - 3; ++i) {
            const double t = knotTime(k, i);
            if (t > t0 && t < t1) br.push_back(t);
        }
    };
    knots(x.layout);
    if (!(y.layout == x.layout)) knots(y.layout);
    std::sort(br.begin(), br.end());
    br.erase(std::unique(br.begin(), br.end()), br.end());
    for (std::size_t i = 0; i + 1 < br.size(); ++i) fn(pieceOf(x, y, br[i], br[i + 1]));
}

/// `name`: "track x", "the track", for messages.
void checkTrack(const Track& tr, const char* name, const char* what)
{
    if (tr.control.size() != std::size_t(tr.layout.count()))
        throw ValueError(std::string(what) + ": " + name + " has " + std::to_string(tr.control.size()) +
                         " control points for a layout of " + std::to_string(tr.layout.count()));
    for (std::size_t j = 0; j < tr.control.size(); ++j)
        if (!std::isfinite(tr.control[j]))
            throw ValueError(std::string(what) + ": " + name + " control point " + std::to_string(j) +
                             " is " + num(tr.control[j]) + ", not finite");
}

void checkCurve(const Track& x, const Track& y, double t0, double t1, const char* what)
{
    if (!std::isfinite(t0) || !std::isfinite(t1) || t1 < t0)
        throw ValueError(std::string(what) + ": interval [" + num(t0) + ", " + num(t1) +
                         "] is not a finite interval with t0 <= t1");
    checkTrack(x, "track x", what);
    checkTrack(y, "track y", what);
}

/// A unit vector along a direction given at any scale: divided by its largest component
/// first, so that squaring neither overflows (1e300) nor underflows (1e-150).
Vec3 unitNormal(const Vec3& v)
{
    if (!finite(v)) throw ValueError("plane crossings: normal " + str(v) + " is not finite");
    const double m = std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
    if (!(m > 0)) throw ValueError("plane crossings: normal " + str(v) + " has zero length");
    const Vec3 s{v.x / m, v.y / m, v.z / m};
    return (1.0 / length(s)) * s;
}

/// Zero runs of f along the curve, turned into crossings: a run inside less than one piece
/// (a touch, or a crossing at a knot) is one crossing where |f| is least; a run covering a
/// whole piece (the curve lies in the plane) is its two ends.
class RunCollector {
public:
    explicit RunCollector(std::vector<double>& out) : mOut(out) {}
    struct Event {
        double t;
        int sign;    ///< -1, +1, or 0 when |f| is within rounding
        double absF; ///< |f|
        bool boundary; ///< at a piece boundary (or an interval end)
    };
    void add(const Event& e)
    {
        if (e.sign != 0) {
            close();
            return;
        }
        if (!mActive) {
            mActive = true;
            mFirst = mBest = e.t;
            mBestAbs = e.absF;
            mBoundaries = 0;
        } else if (e.absF < mBestAbs) {
            mBestAbs = e.absF;
            mBest = e.t;
        }
        mLast = e.t;
        if (e.boundary) ++mBoundaries;
    }
    void close()
    {
        if (!mActive) return;
        mActive = false;
        if (mBoundaries >= 2 && mLast > mFirst) {
            mOut.push_back(mFirst);
            mOut.push_back(mLast);
        } else {
            mOut.push_back(mBest);
        }
    }

private:
    std::vector<double>& mOut;
    bool mActive = false;
    double mFirst = 0, mLast = 0, mBest = 0, mBestAbs = 0;
    int mBoundaries = 0;
};

int signWithin(double v, double tol) { return v > tol ? 1 : (v < -tol ? -1 : 0); }

} // namespace

double SpanCubic::time(double s) const { return s <= 0.5 ? ta + s * (tb - ta) : tb - (1 - s) * (tb - ta); }

SpanCubic spanCubic(const Track& tr, int span)
{
    checkTrack(tr, "the track", "span cubic");
    if (span < 0 || span > tr.layout.count() - 4)
        throw ValueError("span cubic: span " + std::to_string(span) + " of a track with " +
                         std::to_string(tr.layout.count() - 3) + " spans (0.." +
                         std::to_string(tr.layout.count() - 4) + ")");
    return spanOf(tr, span);
}

std::vector<double> planeCrossings(const Track& x, const Track& y, double t0, double t1, const Vec3& origin,
                                   const Vec3& normal)
{
    checkCurve(x, y, t0, t1, "plane crossings");
    if (!finite(origin)) throw ValueError("plane crossings: origin " + str(origin) + " is not finite");
    const Vec3 n = unitNormal(normal);
    std::vector<double> out;
    RunCollector runs(out);
    RunCollector::Event pending{0, 0, 0, true}; // the end of the previous piece
    bool first = true;
    forEachPiece(x, y, t0, t1, [&](const Piece& pc) {
        const double w = pc.tb - pc.ta;
        // f(s) = n . (point(s) - origin), the origin subtracted before the products so that
        // a plane through far-away coordinates keeps its digits.
        const double f[4] = {n.x * (pc.x[0] - origin.x) + n.y * (pc.y[0] - origin.y) + n.z * (pc.ta - origin.z),
                             n.x * pc.x[1] + n.y * pc.y[1] + n.z * w, n.x * pc.x[2] + n.y * pc.y[2],
                             n.x * pc.x[3] + n.y * pc.y[3]};
        const double scale = std::abs(n.x) * (pc.magX + std::abs(origin.x)) +
                             std::abs(n.y) * (pc.magY + std::abs(origin.y)) +
                             std::abs(n.z) * (std::max(std::abs(pc.ta), std::abs(pc.tb)) + std::abs(origin.z));
        const double tol = kRoundingUlps * kEps * scale;

        double br[kRootRoom + 2];
        int nb = 0;
        br[nb++] = 0;
        double lo, hi;
        bernsteinRange(f, lo, hi);
        if (lo <= tol && hi >= -tol) { // the hull reaches the plane: cut at the roots of f'
            const double d[3] = {f[1], 2 * f[2], 3 * f[3]};
            double crit[kRootRoom];
            const int nc = rootsIn01(d, 2, crit);
            for (int i = 0; i < nc; ++i)
                if (crit[i] > br[nb - 1] && crit[i] < 1) br[nb++] = crit[i];
        }
        br[nb++] = 1;
        double v[kRootRoom + 2];
        int sg[kRootRoom + 2];
        for (int i = 0; i < nb; ++i) {
            v[i] = horner(f, 3, br[i]);
            sg[i] = signWithin(v[i], tol);
        }
        RunCollector::Event start{pc.ta, sg[0], std::abs(v[0]), true};
        if (!first) { // the same boundary seen from both sides: zero if either side says so
            start.sign = pending.sign == start.sign ? start.sign : 0;
            start.absF = std::min(start.absF, pending.absF);
        }
        first = false;
        runs.add(start);
        for (int i = 0; i + 1 < nb; ++i) {
            if (sg[i] != 0 && sg[i + 1] != 0 && sg[i] != sg[i + 1])
                out.push_back(pc.time(refineRoot(f, 3, br[i], br[i + 1], sg[i] < 0)));
            if (i + 1 < nb - 1) runs.add({pc.time(br[i + 1]), sg[i + 1], std::abs(v[i + 1]), false});
        }
        pending = {pc.tb, sg[nb - 1], std::abs(v[nb - 1]), true};
    });
    if (!first) runs.add(pending);
    runs.close();
    for (double& t : out) t = std::clamp(t, t0, t1);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

std::vector<double> planeCrossings(const Solid& worm, const Vec3& origin, const Vec3& normal)
{
    return planeCrossings(worm.track("x"), worm.track("y"), worm.t0, worm.t1, origin, normal);
}

CurvePoint nearestOnCurve(const Track& x, const Track& y, double t0, double t1, const Vec3& p, double timeScale)
{
    checkCurve(x, y, t0, t1, "nearest point on curve");
    if (!finite(p)) throw ValueError("nearest point on curve: point " + str(p) + " is not finite");
    if (!(timeScale >= 0) || !std::isfinite(timeScale))
        throw ValueError("nearest point on curve: time scale " + num(timeScale) + " must be finite and >= 0");
    const double k = timeScale;
    std::vector<Piece> pieces;
    forEachPiece(x, y, t0, t1, [&](const Piece& pc) { pieces.push_back(pc); });

    // Visit pieces nearest box first; stop at the first whose box is farther than the best.
    std::vector<double> bound(pieces.size());
    for (std::size_t i = 0; i < pieces.size(); ++i) {
        const Piece& pc = pieces[i];
        CurveBox b;
        bernsteinRange(pc.x, b.lo.x, b.hi.x);
        bernsteinRange(pc.y, b.lo.y, b.hi.y);
        const double padX = kRoundingUlps * kEps * pc.magX, padY = kRoundingUlps * kEps * pc.magY;
        b.lo = {b.lo.x - padX, b.lo.y - padY, pc.ta};
        b.hi = {b.hi.x + padX, b.hi.y + padY, pc.tb};
        bound[i] = boxDistance2(b, p, k);
    }
    std::vector<std::size_t> order(pieces.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return bound[a] < bound[b]; });

    CurvePoint best{t0, std::numeric_limits<double>::infinity()};
    for (std::size_t i : order) {
        if (bound[i] > best.distance2) break;
        const Piece& pc = pieces[i];
        // Offsets from p: dX(s) = x(s) - p.x, dY likewise, dZ(s) = k (t(s) - p.z) (linear).
        double dX[4], dY[4];
        std::copy(pc.x, pc.x + 4, dX);
        std::copy(pc.y, pc.y + 4, dY);
        dX[0] -= p.x;
        dY[0] -= p.y;
        const double z0 = k * (pc.ta - p.z), z1 = k * (pc.tb - pc.ta);
        // Half the derivative of the squared distance: dX dX' + dY dY' + dZ dZ' (degree 5).
        const double ddX[3] = {dX[1], 2 * dX[2], 3 * dX[3]}, ddY[3] = {dY[1], 2 * dY[2], 3 * dY[3]};
        double e[6] = {0, 0, 0, 0, 0, 0};
        for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 3; ++b) e[a + b] += dX[a] * ddX[b] + dY[a] * ddY[b];
        e[0] += z0 * z1;
        e[1] += z1 * z1;
        double cand[kRootRoom + 2];
        int nc = rootsIn01(e, 5, cand);
        cand[nc++] = 0;
        cand[nc++] = 1;
        for (int c = 0; c < nc; ++c) {
            const double s = cand[c], t = pc.time(s);
            const double dx = horner(dX, 3, s), dy = horner(dY, 3, s), dz = k * (t - p.z);
            const double d2 = dx * dx + dy * dy + dz * dz;
            if (d2 < best.distance2) best = {t, d2};
        }
    }
    best.t = std::clamp(best.t, t0, t1);
    return best;
}

CurvePoint nearestOnCurve(const Solid& worm, const Vec3& p, double timeScale)
{
    return nearestOnCurve(worm.track("x"), worm.track("y"), worm.t0, worm.t1, p, timeScale);
}

std::vector<CurveBox> spanBoxes(const Track& x, const Track& y, double t0, double t1)
{
    checkCurve(x, y, t0, t1, "span boxes");
    std::vector<CurveBox> out;
    const auto range = [](const double* c, double mag, double& lo, double& hi) {
        const double d[3] = {c[1], 2 * c[2], 3 * c[3]};
        double s[kRootRoom + 2];
        int n = rootsIn01(d, 2, s);
        s[n++] = 0;
        s[n++] = 1;
        lo = hi = c[0];
        for (int i = 0; i < n; ++i) {
            const double v = horner(c, 3, s[i]);
            lo = std::min(lo, v);
            hi = std::max(hi, v);
        }
        const double pad = kRoundingUlps * kEps * mag; // the curve as Track::at evaluates it
        lo -= pad;
        hi += pad;
    };
    forEachPiece(x, y, t0, t1, [&](const Piece& pc) {
        CurveBox b;
        range(pc.x, pc.magX, b.lo.x, b.hi.x);
        range(pc.y, pc.magY, b.lo.y, b.hi.y);
        b.lo.z = pc.ta;
        b.hi.z = pc.tb;
        out.push_back(b);
    });
    return out;
}

double boxDistance2(const CurveBox& b, const Vec3& p, double timeScale)
{
    const auto gap = [](double v, double lo, double hi) { return v < lo ? lo - v : (v > hi ? v - hi : 0.0); };
    const double dx = gap(p.x, b.lo.x, b.hi.x), dy = gap(p.y, b.lo.y, b.hi.y);
    const double dz = timeScale * gap(p.z, b.lo.z, b.hi.z);
    return dx * dx + dy * dy + dz * dz;
}

Vec3 curveTangent(const Track& x, const Track& y, double t) { return {x.derivative(t), y.derivative(t), 1.0}; }

} // namespace cubist::solids
