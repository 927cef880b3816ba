// The solids module at its numerical extremes: the home of its extreme-value tests.
// Colour tracks are B-spline fits whose curve must stay inside the range of the samples it
// was fitted to (issue 10): a step from black overshoots into negative light otherwise.
#include <cubist/core/error.h>
#include <cubist/solids/bspline.h>
#include <cubist/solids/solids_file.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <unistd.h>
#include <gtest/gtest.h>
#include <random>

using namespace cubist;
using namespace cubist::solids;
namespace fs = std::filesystem;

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
            for (const FitBound b : {FitBound::ClampControl, FitBound::BoundControl, FitBound::ClampValue}) {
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
            const Excursion clamp = measure(fitFrames(0, s, spacing, FitBound::ClampControl), s);
            const Excursion bounded = measure(fitFrames(0, s, spacing, FitBound::BoundControl), s);
            const Excursion value = measure(fitFrames(0, s, spacing, FitBound::ClampValue), s);
            EXPECT_LE(bounded.rms, clamp.rms * (1 + 1e-12)) << "spacing " << spacing << " dark " << dark;
            // Clamping values moves them towards samples that lie inside the range: never worse.
            EXPECT_LE(value.rms, free.rms) << "spacing " << spacing << " dark " << dark;
            EXPECT_LE(bounded.rms, free.rms * 1.35) << "spacing " << spacing << " dark " << dark;
        }
}

INSTANTIATE_TEST_SUITE_P(Sweep, ExtremesTracksBounded, ::testing::Values(1e-30, 1e-12, 1.0, 65504.0, 1e19, 1e30));

TEST(ExtremesTracks, AHalfFloatEdgeStaysWithinZeroAnd65504)
{
    // 0/65504 edges once gave colours from -10090 to 70330, which half EXR cannot hold.
    std::vector<double> s(40);
    for (int i = 0; i < 40; ++i) s[i] = (i / 5) % 2 ? 65504.0 : 0.0;
    for (const FitBound b : {FitBound::BoundControl, FitBound::ClampValue}) {
        const Excursion e = measure(fitFrames(0, s, 4.0, b), s);
        EXPECT_LE(e.below, 0.0);
        EXPECT_LE(e.above, 0.0);
    }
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
    const Track free = fitFrames(0, s, 4.0, FitBound::None), bounded = fitFrames(0, s, 4.0, FitBound::BoundControl);
    const Track value = fitFrames(0, s, 4.0, FitBound::ClampValue);
    ASSERT_EQ(bounded.control.size(), c.size());
    for (std::size_t j = 0; j < c.size(); ++j) {
        EXPECT_NEAR(free.control[j], c[j], 1e-12);
        EXPECT_NEAR(bounded.control[j], c[j], 1e-12);
        EXPECT_EQ(value.control[j], free.control[j]);
    }
    EXPECT_EQ(value.lo, *std::min_element(s.begin(), s.end()));
    EXPECT_EQ(value.hi, *std::max_element(s.begin(), s.end()));
}

TEST(ExtremesTracks, TheControlPointBoundMovesPeaksAndRampEndsAndTheValueClampDoesNot)
{
    // What bounding control points costs, and why colour uses the value clamp instead: the control polygon of a smooth peak, or of a ramp
    // at its ends, lies outside the samples' range although the curve does not, so those
    // points are pulled in. The error stays small against the signal (measured here).
    std::vector<double> ramp(41), peak(57);
    for (int i = 0; i < 41; ++i) ramp[i] = i / 40.0;
    for (int i = 0; i < 57; ++i) peak[i] = 0.5 + 0.3 * std::sin(i / 9.0);
    const Excursion r = measure(fitFrames(0, ramp, 4.0, FitBound::BoundControl), ramp);
    const Excursion p = measure(fitFrames(0, peak, 4.0, FitBound::BoundControl), peak);
    EXPECT_GT(r.rms, 1e-6); // the free fit is exact on a ramp; this one is not
    EXPECT_LT(r.rms, 0.01);
    EXPECT_LT(p.rms, 0.01);
    EXPECT_LE(r.below, 0.0);
    EXPECT_LE(p.above, 0.0);
    // The value clamp keeps the free fit, exact on the ramp, and changes the peak only
    // where the free curve leaves the samples' range.
    const Excursion rv = measure(fitFrames(0, ramp, 4.0, FitBound::ClampValue), ramp);
    const Excursion pv = measure(fitFrames(0, peak, 4.0, FitBound::ClampValue), peak);
    EXPECT_LT(rv.rms, 1e-12);
    EXPECT_LE(pv.rms, measure(fitFrames(0, peak, 4.0, FitBound::None), peak).rms);
    EXPECT_LT(pv.rms, p.rms);
    EXPECT_LE(rv.below, 0.0);
    EXPECT_LE(pv.above, 0.0);
}

TEST(ExtremesTracks, AClampedTrackIsFlatWhereTheRangeHoldsIt)
{
    const auto s = stepFromBlack(45, 15, 1.0);
    const Track tr = fitFrames(0, s, 4.0, FitBound::ClampValue);
    int held = 0;
    for (int k = 0; k <= 4400; ++k) {
        const double t = k / 100.0;
        const double raw = tr.layout.weights(t).apply(tr.control.data());
        if (raw < tr.lo || raw > tr.hi) {
            ++held;
            EXPECT_EQ(tr.derivative(t), 0.0) << t;
            EXPECT_EQ(tr.at(t), raw < tr.lo ? tr.lo : tr.hi);
        } else {
            EXPECT_EQ(tr.at(t), raw);
        }
    }
    EXPECT_GT(held, 0); // the free curve does overshoot here
    // smooth() keeps the range.
    const Track sm = smooth(tr, 5);
    EXPECT_EQ(sm.lo, tr.lo);
    EXPECT_EQ(sm.hi, tr.hi);
}

TEST(ExtremesTracks, ConstantAndTinyTracks)
{
    // A constant track: lo == hi, every control point is that value.
    for (const int n : {1, 2, 3, 4, 7}) {
        const std::vector<double> s(std::size_t(n), 0.25);
        const Track tr = fitFrames(0, s, 4.0, FitBound::BoundControl);
        for (double c : tr.control) EXPECT_EQ(c, 0.25) << n;
    }
    // Two samples, a jump: fewer samples than control points (the regularised system).
    const Track tr = fitFrames(0, {0.0, 1.0}, 4.0, FitBound::BoundControl);
    const Excursion e = measure(tr, {0.0, 1.0});
    EXPECT_LE(e.below, 0.0);
    EXPECT_LE(e.above, 0.0);
    EXPECT_THROW(fitFrames(0, {0.0, std::nan("")}, 4.0, FitBound::BoundControl), ValueError);
    const TrackFitter f(BSplineLayout(0, 9, 5), {0, 1, 2, 3, 4, 5, 6, 7, 8, 9});
    EXPECT_THROW(f.fitBounded(std::vector<double>(10, 0.0), 1.0, 0.0), ValueError);
}

TEST(ExtremesTracks, TheRangeSurvivesTheSolidsFileAndVersionOneFilesStillRead)
{
    const auto s = stepFromBlack(45, 15, 1.0);
    SolidsFile f;
    Solid so;
    so.t0 = 0;
    so.t1 = 44;
    so.tracks.emplace_back("r", fitFrames(0, s, 4.0, FitBound::ClampValue));
    so.tracks.emplace_back("x", fitFrames(0, s, 4.0, FitBound::None));
    f.solids.push_back(so);
    const fs::path dir = fs::temp_directory_path() / ("cubist-extremes-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    writeSolids(f, (dir / "s.cbs").string());
    const SolidsFile back = readSolids((dir / "s.cbs").string());
    fs::remove_all(dir);
    ASSERT_EQ(back.solids.size(), 1u);
    const Track& r = back.solids[0].track("r");
    EXPECT_EQ(r.lo, 0.0);
    EXPECT_EQ(r.hi, *std::max_element(s.begin(), s.end()));
    EXPECT_FALSE(back.solids[0].track("x").bounded());
    for (int k = 0; k <= 440; ++k) EXPECT_EQ(r.at(k / 10.0), so.tracks[0].second.at(k / 10.0));
}
