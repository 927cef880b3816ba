#pragma once
// Exact geometry of worm trajectories (x(t), y(t), t) in index space against planes and points:
// where a worm crosses any cutting plane (not only a time slice), its nearest point to a
// sample, and per-span boxes for pruning. The styles cut worms with a plane passed through the
// video cube (Klein et al. 2002, section 4.1; the Voronoi cones of 4.2, @cite klein2002).
//
// Every function works span by span on the tracks' uniform cubic B-splines in the power basis,
// so results are those of the curve itself, not of sampled or tangent-line approximations.
// x and y may have different layouts and [t0, t1] need not be their interval: the curve is cut
// into pieces on which both tracks are single cubics (outside its interval a track holds its
// end value, as Track::at does). All functions are pure and thread-safe.
#include <cubist/core/vec3.h>
#include <cubist/solids/bspline.h>
#include <cubist/solids/solid.h>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace cubist::solids {

/// One span of a track in the power basis: value(s) = c[0] + c[1] s + c[2] s^2 + c[3] s^3 for
/// the local parameter s in [0, 1], at time t = ta + s (tb - ta) (= t0 + (span + s) h).
struct SpanCubic {
    double ta = 0, tb = 0;
    double c[4] = {0, 0, 0, 0};
    double at(double s) const { return c[0] + s * (c[1] + s * (c[2] + s * c[3])); }
    double time(double s) const;
};

/// Span `span` (0 .. count - 4) of a track, converted exactly from its four control points by
/// the uniform cubic B-spline basis matrix. Throws ValueError for a span out of range or a
/// track whose control points do not match its layout.
SpanCubic spanCubic(const Track&, int span);

/// Every t in [t0, t1] where the trajectory (x(t), y(t), t) meets the plane through `origin`
/// with `normal` (index space), ascending, each crossing once:
/// - each span's cubic f(s) = n . (point - origin) is split at the roots of f' into monotone
///   pieces; a sign change on a piece is one root (Newton safeguarded by bisection, to full
///   precision), so a crossing at a knot or interval end is reported once;
/// - a point is "on" the plane when |f| is within rounding of the coordinates (64 ulps of
///   their magnitude); a curve that only touches the plane (a double root, tangent) gives one
///   crossing, at the point of contact;
/// - a curve lying in the plane (within rounding) over one or more whole spans gives the two
///   ends of that run, where it meets and leaves the plane; a one-frame solid (t0 == t1) on
///   the plane gives t0.
/// The normal is a direction at any scale (normalised through its largest component). Throws
/// ValueError for a zero or non-finite normal, a non-finite origin, a non-finite or backward
/// interval, or a track whose control points are non-finite or do not match its layout.
std::vector<double> planeCrossings(const Track& x, const Track& y, double t0, double t1, const Vec3& origin,
                                   const Vec3& normal);
/// The same for a worm: its tracks "x" and "y" over [worm.t0, worm.t1].
std::vector<double> planeCrossings(const Solid& worm, const Vec3& origin, const Vec3& normal);

/// A point of a trajectory: its time and squared distance to a query.
struct CurvePoint {
    double t = 0;
    double distance2 = 0;
};

/// The global minimum over t in [t0, t1] of
///   (x(t) - p.x)^2 + (y(t) - p.y)^2 + (timeScale (t - p.z))^2   (index units squared).
/// Exact: on each span the squared distance is a degree-6 polynomial whose interior minima are
/// sign changes of its degree-5 derivative; these are all isolated by the roots of the
/// derivative's own derivatives (between consecutive roots of p' a polynomial p is monotone,
/// so it has at most one root there and the signs at the ends bracket it), down to a linear
/// base case. Spans whose box is farther than the best so far are skipped. With timeScale 0
/// (pure spatial distance) t is one minimiser among possibly many. Coordinates must keep
/// squared distances finite (below about 1e150). Throws ValueError for a non-finite point,
/// a negative or non-finite timeScale, and the interval and track errors of planeCrossings.
CurvePoint nearestOnCurve(const Track& x, const Track& y, double t0, double t1, const Vec3& p, double timeScale);
/// The same for a worm.
CurvePoint nearestOnCurve(const Solid& worm, const Vec3& p, double timeScale);

/// An axis-aligned box in index space (x, y, t).
struct CurveBox {
    Vec3 lo, hi;
};

/// One box per piece of the curve over [t0, t1] where both tracks are single cubics (the
/// spans of their shared layout in the usual case), in increasing t: x and y span the exact
/// extremes of the piece (its ends and the roots of the derivative), widened by their
/// rounding; t spans the piece. Each box contains its piece of the curve. A one-frame solid
/// gives one degenerate box. Same errors as planeCrossings for the interval and tracks.
std::vector<CurveBox> spanBoxes(const Track& x, const Track& y, double t0, double t1);

/// A trajectory prepared for many nearest-point queries: its pieces (as spanBoxes cuts them)
/// in the power basis, each with its box. Build it once with curveSpans; nearestOnSpans then
/// allocates nothing for curves of up to 64 pieces. Plain data, safe to share between threads.
struct CurveSpans {
    struct Span {
        double ta = 0, tb = 0;                         ///< the piece's times: s in [0, 1] maps onto them
        double x[4] = {0, 0, 0, 0}, y[4] = {0, 0, 0, 0}; ///< x(s), y(s) in the power basis
        CurveBox box;                                  ///< as spanBoxes gives it
    };
    double t0 = 0, t1 = 0;
    std::vector<Span> spans;
};

/// The pieces of (x(t), y(t), t) over [t0, t1]. Same errors as spanBoxes.
CurveSpans curveSpans(const Track& x, const Track& y, double t0, double t1);

/// nearestOnCurve on prepared spans: for the same curve, point and time scale, the same result
/// bit for bit (nearestOnCurve is this on curveSpans). With a cutoff, spans whose box is
/// farther than it are skipped: when the minimum is <= cutoff the result is still exactly
/// nearestOnCurve's; otherwise its distance2 is > cutoff (infinity when every span was
/// skipped, with t = t0). Throws ValueError for a non-finite point or a bad time scale.
CurvePoint nearestOnSpans(const CurveSpans&, const Vec3& p, double timeScale,
                          double cutoff = std::numeric_limits<double>::infinity());
/// The same over the listed spans only (`count` indices into spans, ascending): the minimum
/// over those spans, visited as the full form visits them. When every span left out is
/// farther than the result would be (a caller's pruning), the result is the full one, bit for
/// bit. Throws ValueError also for indices out of range or not ascending.
CurvePoint nearestOnSpans(const CurveSpans&, const std::uint32_t* which, std::size_t count, const Vec3& p,
                          double timeScale, double cutoff = std::numeric_limits<double>::infinity());

/// The squared distance (metric of nearestOnCurve) from p to the nearest point of a box: a
/// lower bound for every curve point inside it. 0 when p is inside. Inline: nearestOnSpans
/// prunes with exactly this value, so a caller that skips a call when every box is beyond the
/// cutoff by it gets what the call would give.
inline double boxDistance2(const CurveBox& b, const Vec3& p, double timeScale)
{
    const double dx = p.x < b.lo.x ? b.lo.x - p.x : (p.x > b.hi.x ? p.x - b.hi.x : 0.0);
    const double dy = p.y < b.lo.y ? b.lo.y - p.y : (p.y > b.hi.y ? p.y - b.hi.y : 0.0);
    const double dz = timeScale * (p.z < b.lo.z ? b.lo.z - p.z : (p.z > b.hi.z ? p.z - b.hi.z : 0.0));
    return dx * dx + dy * dy + dz * dz;
}

/// The trajectory's tangent at t: (x'(t), y'(t), 1) (index units per frame; x' and y' are 0
/// outside the tracks' intervals, where they hold).
Vec3 curveTangent(const Track& x, const Track& y, double t);

} // namespace cubist::solids
