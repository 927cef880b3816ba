// Worm trajectories against planes and points, exactly, span by span in the power basis
// (Klein et al. 2002, section 4, @cite klein2002).
#include <cubist/core/error.h>
#include <cubist/solids/curve_geometry.h>

#include <algorithm>
#include <cstdint>
#include <utility>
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
    return nearestOnSpans(curveSpans(x, y, t0, t1), p, timeScale);
}

CurvePoint nearestOnCurve(const Solid& worm, const Vec3& p, double timeScale)
{
    return nearestOnCurve(worm.track("x"), worm.track("y"), worm.t0, worm.t1, p, timeScale);
}

CurveSpans curveSpans(const Track& x, const Track& y, double t0, double t1)
{
    checkCurve(x, y, t0, t1, "span boxes");
    CurveSpans out;
    out.t0 = t0;
    out.t1 = t1;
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
        CurveSpans::Span sp;
        sp.ta = pc.ta;
        sp.tb = pc.tb;
        std::copy(pc.x, pc.x + 4, sp.x);
        std::copy(pc.y, pc.y + 4, sp.y);
        range(pc.x, pc.magX, sp.box.lo.x, sp.box.hi.x);
        range(pc.y, pc.magY, sp.box.lo.y, sp.box.hi.y);
        sp.box.lo.z = pc.ta;
        sp.box.hi.z = pc.tb;
        out.spans.push_back(sp);
    });
    return out;
}

std::vector<CurveBox> spanBoxes(const Track& x, const Track& y, double t0, double t1)
{
    const CurveSpans cs = curveSpans(x, y, t0, t1);
    std::vector<CurveBox> out;
    out.reserve(cs.spans.size());
    for (const auto& sp : cs.spans) out.push_back(sp.box);
    return out;
}

namespace {

/// The candidates for the minimum of the squared distance on one span (the ends and the
/// interior roots of its derivative), folded into best.
void nearestOnSpan(const CurveSpans::Span& sp, const Vec3& p, double k, CurvePoint& best)
{
    // Offsets from p: dX(s) = x(s) - p.x, dY likewise, dZ(s) = k (t(s) - p.z) (linear).
    double dX[4], dY[4];
    std::copy(sp.x, sp.x + 4, dX);
    std::copy(sp.y, sp.y + 4, dY);
    dX[0] -= p.x;
    dY[0] -= p.y;
    const double z0 = k * (sp.ta - p.z), z1 = k * (sp.tb - sp.ta);
    // Half the derivative of the squared distance: dX dX' + dY dY' + dZ dZ' (degree 5).
    const double ddX[3] = {dX[1], 2 * dX[2], 3 * dX[3]}, ddY[3] = {dY[1], 2 * dY[2], 3 * dY[3]};
    double e[6] = {0, 0, 0, 0, 0, 0};
    for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 3; ++b) e[a + b] += dX[a] * ddX[b] + dY[a] * ddY[b];
    e[0] += z0 * z1;
    e[1] += z1 * z1;
    double cand[kRootRoom + 2];
    int nc = 0;
    // Its Bernstein coefficients on [0, 1]: with every one clear of its rounding, their sign
    // changes bound the roots in (0, 1) with the same parity (Descartes' rule in the Bernstein
    // basis), so none or one sign change settles the roots without the recursive isolation.
    const double b[6] = {e[0],
                         e[0] + e[1] / 5,
                         e[0] + 2 * e[1] / 5 + e[2] / 10,
                         e[0] + 3 * e[1] / 5 + 3 * e[2] / 10 + e[3] / 10,
                         e[0] + 4 * e[1] / 5 + 6 * e[2] / 10 + 4 * e[3] / 10 + e[4] / 5,
                         e[0] + e[1] + e[2] + e[3] + e[4] + e[5]};
    const double ae[6] = {std::abs(e[0]), std::abs(e[1]), std::abs(e[2]), std::abs(e[3]), std::abs(e[4]), std::abs(e[5])};
    const double mag[6] = {ae[0],
                           ae[0] + ae[1] / 5,
                           ae[0] + 2 * ae[1] / 5 + ae[2] / 10,
                           ae[0] + 3 * ae[1] / 5 + 3 * ae[2] / 10 + ae[3] / 10,
                           ae[0] + 4 * ae[1] / 5 + 6 * ae[2] / 10 + 4 * ae[3] / 10 + ae[4] / 5,
                           ae[0] + ae[1] + ae[2] + ae[3] + ae[4] + ae[5]};
    bool clear = true;
    int changes = 0;
    for (int i = 0; i < 6; ++i) {
        if (!(std::abs(b[i]) > 16 * kEps * mag[i])) clear = false;
        if (i > 0 && (b[i] < 0) != (b[i - 1] < 0)) ++changes;
    }
    if (clear && changes == 0) {
        // monotone: the ends only
    } else if (clear && changes == 1) {
        cand[nc++] = refineRoot(e, 5, 0, 1, b[0] < 0);
    } else {
        nc = rootsIn01(e, 5, cand);
    }
    cand[nc++] = 0;
    cand[nc++] = 1;
    for (int c = 0; c < nc; ++c) {
        const double s = cand[c], t = s <= 0.5 ? sp.ta + s * (sp.tb - sp.ta) : sp.tb - (1 - s) * (sp.tb - sp.ta);
        const double dx = horner(dX, 3, s), dy = horner(dY, 3, s), dz = k * (t - p.z);
        const double d2 = dx * dx + dy * dy + dz * dz;
        if (d2 < best.distance2) best = {t, d2};
    }
}

} // namespace

namespace {

/// nearestOnSpans over the spans which(0) .. which(count - 1) (ascending indices).
template <class Which>
CurvePoint nearestOver(const CurveSpans& cs, Which which, std::size_t count, const Vec3& p, double timeScale,
                       double cutoff)
{
    if (!finite(p)) throw ValueError("nearest point on curve: point " + str(p) + " is not finite");
    if (!(timeScale >= 0) || !std::isfinite(timeScale))
        throw ValueError("nearest point on curve: time scale " + num(timeScale) + " must be finite and >= 0");
    const double k = timeScale;
    // Visit spans nearest box first (ties in span order); stop at the first whose box is
    // farther than the best so far. Spans beyond the cutoff are never visited.
    // (a trivial type, so that the local array is not zeroed on every call: that was half
    // of this function's time in a Voronoi plane)
    struct Ranked {
        double first;
        std::uint32_t second;
        bool operator<(const Ranked& o) const { return first < o.first || (first == o.first && second < o.second); }
    };
    constexpr std::size_t kLocal = 64;
    Ranked local[kLocal];
    std::vector<Ranked> heap;
    Ranked* order = local;
    if (count > kLocal) {
        heap.resize(count);
        order = heap.data();
    }
    std::size_t n = 0;
    for (std::size_t j = 0; j < count; ++j) {
        const std::uint32_t i = which(j);
        const double bound = boxDistance2(cs.spans[i].box, p, k);
        if (bound <= cutoff) order[n++] = {bound, i};
    }
    if (n <= kLocal) { // insertion sort: few spans, mostly in order
        for (std::size_t i = 1; i < n; ++i) {
            const auto v = order[i];
            std::size_t j = i;
            for (; j > 0 && v < order[j - 1]; --j) order[j] = order[j - 1];
            order[j] = v;
        }
    } else {
        std::sort(order, order + n);
    }
    CurvePoint best{cs.t0, std::numeric_limits<double>::infinity()};
    for (std::size_t i = 0; i < n; ++i) {
        if (order[i].first > best.distance2) break;
        const CurveSpans::Span& sp = cs.spans[order[i].second];
        nearestOnSpan(sp, p, k, best);
    }
    best.t = std::clamp(best.t, cs.t0, cs.t1);
    return best;
}

} // namespace

CurvePoint nearestOnSpans(const CurveSpans& cs, const Vec3& p, double timeScale, double cutoff)
{
    return nearestOver(cs, [](std::size_t j) { return std::uint32_t(j); }, cs.spans.size(), p, timeScale, cutoff);
}

CurvePoint nearestOnSpans(const CurveSpans& cs, const std::uint32_t* which, std::size_t count, const Vec3& p,
                          double timeScale, double cutoff)
{
    for (std::size_t j = 0; j < count; ++j)
        if (which[j] >= cs.spans.size() || (j > 0 && which[j] <= which[j - 1]))
            throw ValueError("nearest point on spans: span indices must be ascending and below " +
                             std::to_string(cs.spans.size()));
    return nearestOver(cs, [which](std::size_t j) { return which[j]; }, count, p, timeScale, cutoff);
}

Vec3 curveTangent(const Track& x, const Track& y, double t) { return {x.derivative(t), y.derivative(t), 1.0}; }

} // namespace cubist::solids
