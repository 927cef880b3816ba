// The solids module at its numerical extremes: the home of its extreme-value tests.
// Colour tracks are B-spline fits whose curve must stay inside the range of the samples it
// was fitted to (issue 10): a step from black overshoots into negative light otherwise.
#include <cubist/core/error.h>
#include <cubist/solids/bspline.h>

#include <algorithm>
#include <cmath>
#include <gtest/gtest.h>
#include <random>

using namespace cubist;
using namespace cubist::solids;

namespace {

/// Black for `dark` frames, then a texture-like signal in [0.05, 0.95], times `scale`.
std::vector<double> stepFromBlack(int n, int dark, double scale, std::uint32_t seed = 3)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.05, 0.95);
    std::vector<double> s(n);
    for (int i = 0; i < n; ++i) s[i] = i < dark ? 0.0 : scale * u(rng);
    return s;
}

struct Excursion {
    double below = 0, above = 0; ///< how far the dense curve leaves [min, max] of the samples
    double rms = 0;              ///< fit error at the samples
};

Excursion measure(const Track& tr, const std::vector<double>& s)
{
    const auto [lo, hi] = std::minmax_element(s.begin(), s.end());
    Excursion e;
    const double t0 = tr.layout.t0(), t1 = tr.layout.t1();
    for (int k = 0; k <= 20000; ++k) {
        const double v = tr.at(t0 + (t1 - t0) * k / 20000.0);
        e.below = std::max(e.below, *lo - v);
        e.above = std::max(e.above, v - *hi);
    }
    for (std::size_t i = 0; i < s.size(); ++i) e.rms += std::pow(tr.at(t0 + double(i)) - s[i], 2);
    e.rms = std::sqrt(e.rms / double(s.size()));
    return e;
}

} // namespace

TEST(ExtremesTracks, FreeFitsOfAStepFromBlackOvershootIntoNegativeLight)
{
    // The defect issue 10 found, kept as a fact about the unbounded fit: this is why colour
    // is fitted with a bound.
    const auto s = stepFromBlack(45, 15, 1.0);
    const Excursion free = measure(fitFrames(0, s, 4.0, FitBound::None), s);
    EXPECT_GT(free.below, 1e-3);
}

class ExtremesTracksBounded : public ::testing::TestWithParam<double> {};

TEST_P(ExtremesTracksBounded, StayInsideTheSampleRangeAtEveryScale)
{
    const double scale = GetParam();
    for (const double spacing : {2.0, 4.0, 8.0})
        for (const int dark : {1, 5, 15, 30}) {
            const auto s = stepFromBlack(45, dark, scale, std::uint32_t(dark));
            for (const FitBound b : {FitBound::Clamp, FitBound::Bounded}) {
                const Track tr = fitFrames(0, s, spacing, b);
                const Excursion e = measure(tr, s);
                // Rounding of the convex combination only: a few ulps of the range.
                EXPECT_LE(e.below, 1e-14 * scale) << "scale " << scale << " spacing " << spacing << " dark " << dark;
                EXPECT_LE(e.above, 1e-14 * scale) << "scale " << scale << " spacing " << spacing << " dark " << dark;
                for (double c : tr.control) ASSERT_TRUE(std::isfinite(c));
            }
            // The bounded fit is the better of the two bounded ones, and not far from the free
            // fit's error (measured: at most 1.30x, at spacing 2 on white noise after one dark frame).
            const Excursion free = measure(fitFrames(0, s, spacing, FitBound::None), s);
            const Excursion clamp = measure(fitFrames(0, s, spacing, FitBound::Clamp), s);
            const Excursion bounded = measure(fitFrames(0, s, spacing, FitBound::Bounded), s);
            EXPECT_LE(bounded.rms, clamp.rms * (1 + 1e-12)) << "spacing " << spacing << " dark " << dark;
            EXPECT_LE(bounded.rms, free.rms * 1.35) << "spacing " << spacing << " dark " << dark;
        }
}

INSTANTIATE_TEST_SUITE_P(Sweep, ExtremesTracksBounded, ::testing::Values(1e-30, 1e-12, 1.0, 65504.0, 1e19, 1e30));

TEST(ExtremesTracks, AHalfFloatEdgeStaysWithinZeroAnd65504)
{
    // 0/65504 edges once gave colours from -10090 to 70330, which half EXR cannot hold.
    std::vector<double> s(40);
    for (int i = 0; i < 40; ++i) s[i] = (i / 5) % 2 ? 65504.0 : 0.0;
    const Track tr = fitFrames(0, s, 4.0, FitBound::Bounded);
    const Excursion e = measure(tr, s);
    EXPECT_LE(e.below, 0.0);
    EXPECT_LE(e.above, 0.0);
    EXPECT_GT(measure(fitFrames(0, s, 4.0, FitBound::None), s).above, 1000.0);
}

TEST(ExtremesTracks, ABoundedFitOfWhatIsAlreadyInsideIsTheFreeFit)
{
    // Samples of a curve whose control points lie in [0.3, 0.7] and which reaches both ends
    // (three equal points put the curve on them at a knot, and the knots fall on frames):
    // the free fit reproduces those points, so the bound changes nothing.
    const int n = 61; // spacing 4: 15 spans, 18 control points, knots every 4 frames
    const BSplineLayout layout(0, n - 1, 18);
    std::vector<double> c = {0.3, 0.3, 0.3, 0.45, 0.6, 0.5, 0.35, 0.4, 0.55, 0.65, 0.5, 0.42, 0.38, 0.5, 0.6, 0.7, 0.7, 0.7};
    const Track truth{layout, c};
    std::vector<double> s(n);
    for (int i = 0; i < n; ++i) s[i] = truth.at(i);
    ASSERT_NEAR(*std::min_element(s.begin(), s.end()), 0.3, 1e-15);
    ASSERT_NEAR(*std::max_element(s.begin(), s.end()), 0.7, 1e-15);
    const Track free = fitFrames(0, s, 4.0, FitBound::None), bounded = fitFrames(0, s, 4.0, FitBound::Bounded);
    ASSERT_EQ(bounded.control.size(), c.size());
    for (std::size_t j = 0; j < c.size(); ++j) {
        EXPECT_NEAR(free.control[j], c[j], 1e-12);
        EXPECT_NEAR(bounded.control[j], c[j], 1e-12);
    }
}

TEST(ExtremesTracks, TheBoundIsOnControlPointsSoPeaksAndRampEndsMoveALittle)
{
    // What the bound costs, kept honest: the control polygon of a smooth peak, or of a ramp
    // at its ends, lies outside the samples' range although the curve does not, so those
    // points are pulled in. The error stays small against the signal (measured here).
    std::vector<double> ramp(41), peak(57);
    for (int i = 0; i < 41; ++i) ramp[i] = i / 40.0;
    for (int i = 0; i < 57; ++i) peak[i] = 0.5 + 0.3 * std::sin(i / 9.0);
    const Excursion r = measure(fitFrames(0, ramp, 4.0, FitBound::Bounded), ramp);
    const Excursion p = measure(fitFrames(0, peak, 4.0, FitBound::Bounded), peak);
    EXPECT_GT(r.rms, 1e-6); // the free fit is exact on a ramp; this one is not
    EXPECT_LT(r.rms, 0.01);
    EXPECT_LT(p.rms, 0.01);
    EXPECT_LE(r.below, 0.0);
    EXPECT_LE(p.above, 0.0);
}

TEST(ExtremesTracks, ConstantAndTinyTracks)
{
    // A constant track: lo == hi, every control point is that value.
    for (const int n : {1, 2, 3, 4, 7}) {
        const std::vector<double> s(std::size_t(n), 0.25);
        const Track tr = fitFrames(0, s, 4.0, FitBound::Bounded);
        for (double c : tr.control) EXPECT_EQ(c, 0.25) << n;
    }
    // Two samples, a jump: fewer samples than control points (the regularised system).
    const Track tr = fitFrames(0, {0.0, 1.0}, 4.0, FitBound::Bounded);
    const Excursion e = measure(tr, {0.0, 1.0});
    EXPECT_LE(e.below, 0.0);
    EXPECT_LE(e.above, 0.0);
    EXPECT_THROW(fitFrames(0, {0.0, std::nan("")}, 4.0, FitBound::Bounded), ValueError);
    const TrackFitter f(BSplineLayout(0, 9, 5), {0, 1, 2, 3, 4, 5, 6, 7, 8, 9});
    EXPECT_THROW(f.fitBounded(std::vector<double>(10, 0.0), 1.0, 0.0), ValueError);
}
