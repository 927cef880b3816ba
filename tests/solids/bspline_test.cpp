// B-spline tracks: basis properties, exact reproduction of cubics, smoothing and noise, and
// the extremes (one- and two-frame intervals, more knots than samples, thousands of frames,
// constant tracks).
#include <cubist/core/error.h>
#include <cubist/solids/bspline.h>

#include <cmath>
#include <gtest/gtest.h>
#include <limits>
#include <random>

using namespace cubist;
using namespace cubist::solids;

namespace {
double cubic(double t) { return 3.0 - 0.5 * t + 0.02 * t * t - 1e-4 * t * t * t; }
double cubicDerivative(double t) { return -0.5 + 0.04 * t - 3e-4 * t * t; }
std::vector<double> frames(int n, double (*f)(double))
{
    std::vector<double> y(n);
    for (int i = 0; i < n; ++i) y[i] = f(i);
    return y;
}
} // namespace

TEST(BSpline, WeightsArePositiveAndSumToOne)
{
    const BSplineLayout l(10, 70, 19);
    for (double t = 5; t <= 75; t += 0.37) {
        const auto b = l.weights(t);
        double s = 0;
        for (double w : b.w) {
            EXPECT_GE(w, 0.0);
            s += w;
        }
        EXPECT_NEAR(s, 1.0, 1e-14);
        EXPECT_GE(b.first, 0);
        EXPECT_LE(b.first + 3, l.count() - 1);
        const auto d = l.derivativeWeights(t);
        EXPECT_NEAR(d.w[0] + d.w[1] + d.w[2] + d.w[3], 0.0, 1e-12); // constants have no slope
    }
}

TEST(BSpline, FitReproducesCubicsExactly)
{
    for (int n : {8, 300, 5000}) { // the last: a very long interval
        const Track tr = fitFrames(0, frames(n, cubic), 4.0);
        double worst = 0, worstD = 0;
        for (double t = 0; t <= n - 1; t += (n - 1) / 997.0) {
            worst = std::max(worst, std::fabs(tr.at(t) - cubic(t)));
            worstD = std::max(worstD, std::fabs(tr.derivative(t) - cubicDerivative(t)));
        }
        const double scale = std::fabs(cubic(n - 1)) + 1;
        EXPECT_LT(worst, 1e-9 * scale) << n << " frames";
        EXPECT_LT(worstD, 1e-9 * scale) << n << " frames";
    }
}

TEST(BSpline, SmoothingRemovesHighFrequenciesAndKeepsLowOnes)
{
    const int n = 300;
    auto lo = [](double t) { return std::sin(2 * M_PI * t / 150); };
    auto hi = [](double t) { return 0.3 * std::sin(2 * M_PI * t / 8); };
    std::vector<double> y(n);
    for (int i = 0; i < n; ++i) y[i] = lo(i) + hi(i);
    const Track tr = fitFrames(0, y, 2.0);
    const Track sm = smooth(tr, 16);
    EXPECT_EQ(sm.control.size(), tr.control.size()); // reprojected onto the same layout
    double hiBefore = 0, hiAfter = 0, loBefore = 0, loAfter = 0;
    for (int i = 20; i < n - 20; ++i) {
        hiBefore += tr.at(i) * std::sin(2 * M_PI * i / 8);
        hiAfter += sm.at(i) * std::sin(2 * M_PI * i / 8);
        loBefore += tr.at(i) * std::sin(2 * M_PI * i / 150);
        loAfter += sm.at(i) * std::sin(2 * M_PI * i / 150);
    }
    EXPECT_LT(std::fabs(hiAfter), 0.05 * std::fabs(hiBefore)); // high-frequency energy mostly gone
    EXPECT_NEAR(loAfter, loBefore, 0.03 * std::fabs(loBefore)); // the motion itself kept
}

TEST(BSpline, OneAndTwoFrameIntervals)
{
    const Track one = fitFrames(42, {7.5});
    for (double t : {41.0, 42.0, 42.5, 100.0}) {
        EXPECT_TRUE(std::isfinite(one.at(t)));
        EXPECT_NEAR(one.at(t), 7.5, 1e-9);
        EXPECT_EQ(one.derivative(t), 0.0);
    }
    const Track two = fitFrames(10, {1.0, 3.0});
    EXPECT_NEAR(two.at(10), 1.0, 1e-6);
    EXPECT_NEAR(two.at(11), 3.0, 1e-6);
    EXPECT_NEAR(two.at(10.5), 2.0, 1e-3); // the curvature penalty makes it (nearly) straight
    EXPECT_NEAR(two.at(9), 1.0, 1e-6);    // held outside the interval
    EXPECT_NEAR(two.at(12), 3.0, 1e-6);
}

TEST(BSpline, MoreKnotsThanSamplesStaysFiniteAndFitsTheSamples)
{
    const BSplineLayout l(0, 40, 30);
    const std::vector<double> times = {0, 9, 21, 33, 40};
    const TrackFitter fitter(l, times);
    EXPECT_TRUE(fitter.regularised());
    const std::vector<double> y = {1, -2, 5, 0.5, 3};
    const auto c = fitter.fit(y);
    for (double v : c) ASSERT_TRUE(std::isfinite(v));
    for (std::size_t i = 0; i < times.size(); ++i) EXPECT_NEAR(l.weights(times[i]).apply(c.data()), y[i], 1e-3);
    double maxAbs = 0;
    for (double t = 0; t <= 40; t += 0.25) maxAbs = std::max(maxAbs, std::fabs(l.weights(t).apply(c.data())));
    EXPECT_LT(maxAbs, 20.0); // smooth between samples, no blow-up
}

TEST(BSpline, ConstantTracksStayConstant)
{
    for (double v : {0.0, 1e-300, 1.0, -7.25e12}) {
        const Track tr = fitFrames(0, std::vector<double>(123, v), 4.0);
        for (double t = 0; t <= 122; t += 0.5) ASSERT_NEAR(tr.at(t), v, 1e-12 * std::fabs(v) + 1e-300);
        const Track sm = smooth(tr, 5);
        for (double t = 0; t <= 122; t += 3.5) ASSERT_NEAR(sm.at(t), v, 1e-9 * std::fabs(v) + 1e-300);
    }
}

TEST(BSpline, FitManyEqualsFitOneByOne)
{
    const BSplineLayout l(0, 99, 28);
    std::vector<double> times(100);
    for (int i = 0; i < 100; ++i) times[i] = i;
    const TrackFitter fitter(l, times);
    std::mt19937 rng(5);
    std::normal_distribution<double> g;
    const int T = 1100; // more than one block
    std::vector<double> samples(std::size_t(T) * 100), control(std::size_t(T) * 28);
    for (double& s : samples) s = g(rng);
    fitter.fitMany(samples.data(), T, control.data());
    for (int k : {0, 511, 512, 1099}) {
        const std::vector<double> one(samples.begin() + k * 100, samples.begin() + (k + 1) * 100);
        const auto c = fitter.fit(one);
        for (int j = 0; j < 28; ++j) ASSERT_NEAR(control[std::size_t(k) * 28 + j], c[j], 1e-12) << k;
    }
}

TEST(BSpline, NoiseIsBoundedAndDeterministic)
{
    const Track tr = fitFrames(0, frames(200, cubic), 4.0);
    const Track a = addNoise(tr, 0.5, 12, 99), b = addNoise(tr, 0.5, 12, 99), c = addNoise(tr, 0.5, 12, 100);
    EXPECT_EQ(a.control, b.control);
    EXPECT_NE(a.control, c.control);
    double worst = 0;
    for (double t = 0; t <= 199; t += 0.5) worst = std::max(worst, std::fabs(a.at(t) - tr.at(t)));
    EXPECT_GT(worst, 0.01);
    EXPECT_LE(worst, 0.5 + 1e-6); // a B-spline stays within the hull of its control points
}

TEST(BSpline, BadInputIsAClearError)
{
    EXPECT_THROW(BSplineLayout(0, 10, 3), ValueError);
    EXPECT_THROW(BSplineLayout(10, 0, 8), ValueError);
    EXPECT_THROW(BSplineLayout(0, std::numeric_limits<double>::infinity(), 8), ValueError);
    const BSplineLayout l(0, 10, 6);
    EXPECT_THROW(TrackFitter(l, {}), ValueError);
    EXPECT_THROW(TrackFitter(l, {0, std::nan("")}), ValueError);
    const TrackFitter f(l, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
    EXPECT_THROW(f.fit({1, 2, 3}), ValueError);
    EXPECT_THROW(smooth(fitFrames(0, frames(50, cubic)), 3), ValueError);
    EXPECT_THROW(fitFrames(0, {}), ValueError);
}
