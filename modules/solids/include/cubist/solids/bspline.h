#pragma once
// Tracks: uniform cubic B-splines over a solid's time interval, the paper's representation of
// every parameter of a rendering solid (Klein et al. 2002, section 4.1, @cite klein2002).
// All tracks with the same knot layout and sample times share one factorised least-squares
// system; evaluating at t computes four basis weights once and reuses them for every
// parameter of every solid with that layout.
#include <algorithm>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace cubist::solids {

/// The four non-zero basis weights at one time and the first control point they apply to.
struct BasisWeights {
    int first = 0;
    double w[4] = {0, 0, 0, 0};
    /// sum_k w[k] * control[first + k]
    double apply(const double* control) const
    {
        return w[0] * control[first] + w[1] * control[first + 1] + w[2] * control[first + 2] +
               w[3] * control[first + 3];
    }
};

/// A uniform cubic B-spline layout: `count` >= 4 control points, knots spaced
/// h = (t1 - t0) / (count - 3) over [t0, t1] (t1 >= t0). Outside [t0, t1] the curve is held at
/// its end values. t1 == t0 (a one-frame solid) is a constant.
class BSplineLayout {
public:
    BSplineLayout(double t0, double t1, int count);
    double t0() const { return mT0; }
    double t1() const { return mT1; }
    int count() const { return mCount; }
    /// Weights of the curve at t (clamped to [t0, t1]); partition of unity, all >= 0.
    BasisWeights weights(double t) const;
    /// Weights of the curve's derivative d/dt at t (0 outside the interval).
    BasisWeights derivativeWeights(double t) const;
    bool operator==(const BSplineLayout& o) const
    {
        return mT0 == o.mT0 && mT1 == o.mT1 && mCount == o.mCount;
    }

private:
    double mT0, mT1, mInvH;
    int mCount;
    double local(double t, int& span) const;
};

/// Least-squares fitting of many tracks sampled at the same times to one layout: one
/// factorisation (sparse LDLT of the banded normal matrix), many right-hand sides.
/// Well-posed systems (at least `count` distinct sample times over the interval) are solved
/// exactly, so cubic polynomials are reproduced to rounding. With fewer samples than control
/// points the system is closed by a small second-difference (curvature) penalty plus a
/// tiny ridge: no NaN, no blow-up, the smoothest curve through the samples.
class TrackFitter {
public:
    /// Throws ValueError for no samples, non-finite times, or count < 4.
    TrackFitter(const BSplineLayout& layout, std::vector<double> sampleTimes);
    ~TrackFitter();
    TrackFitter(TrackFitter&&) noexcept;
    TrackFitter& operator=(TrackFitter&&) noexcept;

    const BSplineLayout& layout() const { return mLayout; }
    const std::vector<double>& sampleTimes() const { return mTimes; }
    /// Control points of one track from its samples (one per sample time).
    std::vector<double> fit(const std::vector<double>& samples) const;
    /// Control points of `tracks` tracks at once: samples[k * n + i] is track k at time i,
    /// control[k * count + j] receives its control point j. Parallel over tracks (TBB-free:
    /// Eigen's blocked solve), deterministic.
    void fitMany(const double* samples, std::int64_t tracks, double* control) const;
    /// Control points of one track whose curve stays inside [lo, hi] (lo <= hi): least squares
    /// subject to every control point in [lo, hi], which by the convex-hull property of the
    /// basis (weights >= 0, summing to 1) bounds the whole curve. Solved by an active set:
    /// points that leave the box are fixed on its face and the rest refitted, until none
    /// leaves (at most `count` rounds; a point once fixed stays fixed, so the result is
    /// feasible and near-optimal rather than the exact constrained optimum). The free fit
    /// when it is already inside.
    std::vector<double> fitBounded(const std::vector<double>& samples, double lo, double hi) const;
    /// True when the normal matrix needed the curvature penalty (fewer samples than points).
    bool regularised() const { return mRegularised; }

private:
    BSplineLayout mLayout;
    std::vector<double> mTimes;
    bool mRegularised = false;
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// One parameter track: a layout, its control points and the range its values are held in.
/// The range (infinite by default) clamps evaluation: a colour fitted to samples in [lo, hi]
/// never leaves it (issue 10), while inside it the curve is the free least-squares fit.
struct Track {
    BSplineLayout layout{0, 0, 4};
    std::vector<double> control; ///< layout.count() values
    double lo = -std::numeric_limits<double>::infinity();
    double hi = std::numeric_limits<double>::infinity();

    double at(double t) const { return std::clamp(layout.weights(t).apply(control.data()), lo, hi); }
    /// d/dt of at(t): 0 where the range holds the value.
    double derivative(double t) const
    {
        const double v = layout.weights(t).apply(control.data());
        return v < lo || v > hi ? 0.0 : layout.derivativeWeights(t).apply(control.data());
    }
    bool bounded() const { return lo > -std::numeric_limits<double>::infinity() || hi < std::numeric_limits<double>::infinity(); }
};

/// How a fit is kept inside the range of its samples (colour must not overshoot into
/// negative light or beyond the brightest sample: Klein et al.'s tracks are unbounded).
enum class FitBound {
    None,          ///< plain least squares: a step overshoots by about 10-20% of its height
    ClampControl,  ///< plain least squares, then control points clamped to the samples' range
    BoundControl,  ///< least squares with control points in the samples' range (fitBounded)
    ClampValue,    ///< plain least squares, evaluated clamped to the samples' range (Track::lo/hi)
};

/// The bound of every colour (and importance) track that cubist fits: worms, shards and
/// kd-tree cells. Measured in README, "Colour tracks: bounds against fit error".
inline constexpr FitBound kColourFit = FitBound::ClampValue;

/// Fits a track to samples at the integer frames t0, t0 + 1, ..., t0 + n - 1 with control
/// points every `spacing` frames (at least 4 points, and no more than n when n >= 4).
/// With a bound other than None the track stays within [min, max] of the samples at every t.
/// Convenience over TrackFitter.
Track fitFrames(double t0, const std::vector<double>& samples, double spacing = 4.0,
                FitBound bound = FitBound::None);

/// The paper's smoothing: fit the track to a layout with `fewer` control points (>= 4), then
/// reproject onto the track's own layout, so its control points keep their count.
Track smooth(const Track&, int fewer);

/// Noise added the same way: a random curve on `knots` control points (>= 4), values uniform
/// in [-amplitude, amplitude], reprojected onto the track's layout and added. Deterministic
/// for a seed.
Track addNoise(const Track&, double amplitude, int knots, std::uint64_t seed);

} // namespace cubist::solids
