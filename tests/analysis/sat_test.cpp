// The summed-area table against direct compensated sums, at the extremes the issue names:
// far-corner one-voxel boxes, values from 1e-6 to 1e6, constant and all-zero fields, and a
// 1920x1080x3000 volume (coarse: a full-resolution table of it needs 50 GB).
#include <cubist/analysis/sat.h>
#include <cubist/core/error.h>

#include "cube_fixtures.h"

#include <cmath>
#include <gtest/gtest.h>
#include <random>
#include <tbb/parallel_for.h>

using namespace cubist;
using namespace cubist::analysis;

namespace {

const double kDecades[13] = {1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6};

/// Values spanning 1e-6..1e6, log-uniform by a hash of the voxel.
inline float extremeValue(int x, int y, int t)
{
    std::uint32_t h = std::uint32_t(x) * 73856093u ^ std::uint32_t(y) * 19349663u ^ std::uint32_t(t) * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return float(kDecades[h % 13]);
}

/// Direct sum of the inclusive box, in long double with Kahan compensation.
template <typename F>
long double directSum(const F& f, int x0, int y0, int t0, int x1, int y1, int t1)
{
    long double s = 0, c = 0;
    for (int t = t0; t <= t1; ++t)
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                const long double yv = (long double)f(x, y, t) - c;
                const long double n = s + yv;
                c = (n - s) - yv;
                s = n;
            }
    return s;
}

template <typename T>
struct NaivePrefix { // the textbook table, for comparison
    int W, H, D;
    std::vector<T> p;
    template <typename F>
    NaivePrefix(int w, int h, int d, const F& f) : W(w), H(h), D(d), p(std::size_t(w + 1) * (h + 1) * (d + 1), T(0))
    {
        for (int t = 1; t <= D; ++t)
            for (int y = 1; y <= H; ++y)
                for (int x = 1; x <= W; ++x)
                    at(x, y, t) = T(f(x - 1, y - 1, t - 1)) + at(x - 1, y, t) + at(x, y - 1, t) + at(x, y, t - 1) -
                                  at(x - 1, y - 1, t) - at(x - 1, y, t - 1) - at(x, y - 1, t - 1) + at(x - 1, y - 1, t - 1);
    }
    T& at(int x, int y, int t) { return p[(std::size_t(t) * (H + 1) + y) * (W + 1) + x]; }
    T box(int x0, int y0, int t0, int x1, int y1, int t1)
    {
        ++x1, ++y1, ++t1;
        return at(x1, y1, t1) - at(x0, y1, t1) - at(x1, y0, t1) - at(x1, y1, t0) + at(x0, y0, t1) + at(x0, y1, t0) +
               at(x1, y0, t0) - at(x0, y0, t0);
    }
};

SummedAreaTable fromFunction(int W, int H, int D, float (*f)(int, int, int), SatOptions o = {})
{
    return SummedAreaTable::build(W, H, D, [&](int t, float* out) {
        tbb::parallel_for(0, H, [&](int y) {
            for (int x = 0; x < W; ++x) out[std::size_t(y) * W + x] = f(x, y, t);
        });
    }, o);
}

} // namespace

TEST(Sat, FarCornerOneVoxelBoxesHoldTheBoundWhereFloatAndDoubleFail)
{
    const int N = 128;
    const auto sat = fromFunction(N, N, N, extremeValue);
    NaivePrefix<double> dbl(N, N, N, extremeValue);
    NaivePrefix<float> flt(N, N, N, extremeValue);
    double worstOurs = 0, worstDouble = 0, worstFloat = 0;
    for (int t = N - 4; t < N; ++t)
        for (int y = N - 4; y < N; ++y)
            for (int x = N - 4; x < N; ++x) {
                const double exact = extremeValue(x, y, t);
                const double ours = sat.voxelSum(x, y, t, x, y, t);
                ASSERT_LE(std::fabs(ours - exact), sat.errorBound(1)) << x << "," << y << "," << t;
                worstOurs = std::max(worstOurs, std::fabs(ours - exact));
                worstDouble = std::max(worstDouble, std::fabs(dbl.box(x, y, t, x, y, t) - exact));
                worstFloat = std::max(worstFloat, std::fabs(double(flt.box(x, y, t, x, y, t)) - exact));
            }
    std::cout << "far-corner one-voxel error: int64 fixed point " << worstOurs << " (bound " << sat.errorBound(1)
              << "), double prefix " << worstDouble << ", float prefix " << worstFloat << "\n";
    EXPECT_GT(worstDouble, sat.errorBound(1)); // double prefix sums do not hold the bound
    EXPECT_GT(worstFloat, 1e3);                 // float prefix sums lose everything
}

TEST(Sat, RandomBoxesMatchDirectCompensatedSums)
{
    const int W = 40, H = 30, D = 50;
    const auto sat = fromFunction(W, H, D, extremeValue);
    std::mt19937 rng(3);
    for (int k = 0; k < 300; ++k) {
        int a[3], b[3];
        const int dims[3] = {W, H, D};
        for (int i = 0; i < 3; ++i) {
            std::uniform_int_distribution<int> u(0, dims[i] - 1);
            a[i] = u(rng);
            b[i] = u(rng);
            if (a[i] > b[i]) std::swap(a[i], b[i]);
        }
        const long double exact = directSum(extremeValue, a[0], a[1], a[2], b[0], b[1], b[2]);
        const std::int64_t n = std::int64_t(b[0] - a[0] + 1) * (b[1] - a[1] + 1) * (b[2] - a[2] + 1);
        // the bound, plus the final conversion of the result to double
        const double tol = sat.errorBound(n) + 4e-16 * double(std::fabs(exact));
        ASSERT_LE(std::fabs(double(sat.voxelSum(a[0], a[1], a[2], b[0], b[1], b[2]) - exact)), tol) << k;
    }
}

TEST(Sat, ConstantAndZeroFieldsAreExact)
{
    const auto zero = fromFunction(33, 17, 21, [](int, int, int) { return 0.0f; });
    EXPECT_EQ(zero.voxelSum(0, 0, 0, 32, 16, 20), 0.0);
    EXPECT_EQ(zero.voxelSum(32, 16, 20, 32, 16, 20), 0.0);
    EXPECT_EQ(zero.total(), 0.0);
    const auto ones = fromFunction(33, 17, 21, [](int, int, int) { return 1.0f; });
    EXPECT_EQ(ones.total(), 33.0 * 17 * 21);
    EXPECT_EQ(ones.voxelSum(32, 16, 20, 32, 16, 20), 1.0);
    EXPECT_EQ(ones.voxelSum(5, 6, 7, 9, 9, 9), 5.0 * 4 * 3);
    const auto big = fromFunction(33, 17, 21, [](int, int, int) { return 1e6f; });
    EXPECT_EQ(big.voxelSum(32, 16, 20, 32, 16, 20), 1e6);
    const auto tiny = fromFunction(33, 17, 21, [](int, int, int) { return 1e-6f; });
    EXPECT_NEAR(tiny.voxelSum(32, 16, 20, 32, 16, 20), double(1e-6f), tiny.errorBound(1));
    EXPECT_LT(tiny.errorBound(1), 1e-6 * 1e-6); // relative to the value, 1e-6 or better
}

TEST(Sat, FractionalBoxesInterpolateWithinAVoxel)
{
    const auto ones = fromFunction(10, 10, 10, [](int, int, int) { return 2.0f; });
    EXPECT_NEAR(ones.boxSum(0.5, 0, 0, 3.25, 1, 1), 2.0 * 2.75, 1e-5);
    EXPECT_NEAR(ones.boxSum(-5, -5, -5, 50, 50, 50), 2000.0, 1e-9); // clipped to the volume
    EXPECT_EQ(ones.boxSum(3, 3, 3, 3, 9, 9), 0.0);                  // empty
}

TEST(Sat, CoarseTableIsExactOnCellBoundaries)
{
    SatOptions o;
    o.coarsen = 4;
    const auto sat = fromFunction(37, 21, 18, extremeValue, o); // sizes not multiples of 4
    EXPECT_EQ(sat.memoryBytes(), std::size_t(11) * 7 * 6 * 8);
    const long double exact = directSum(extremeValue, 4, 8, 0, 35, 20, 15);
    EXPECT_LE(std::fabs(double(sat.voxelSum(4, 8, 0, 35, 20, 15) - exact)),
              sat.errorBound(32 * 13 * 16) + 4e-16 * double(exact));
    const long double all = directSum(extremeValue, 0, 0, 0, 36, 20, 17);
    EXPECT_LE(std::fabs(double(sat.total() - all)), sat.errorBound(37 * 21 * 18) + 4e-16 * double(all));
}

// 1920 x 1080 x 3000 = 6.2e9 voxels: at 8 bytes a voxel a full table needs 50 GB, so this
// builds it with 8^3 cells (97 MB) from frames generated on the fly, and checks one-cell boxes
// at the far corner against direct sums.
TEST(Sat, FullHdThreeThousandFramesFarCorner)
{
    SatOptions o;
    o.coarsen = 8;
    o.sumAbsBound = 1920.0 * 1080 * 3000 * 1e6; // every voxel at most 1e6: skips the first pass
    const auto sat = fromFunction(1920, 1080, 3000, extremeValue, o);
    for (int c = 0; c < 3; ++c) {
        const int x0 = 1920 - 8 * (c + 1), y0 = 1080 - 8, t0 = 3000 - 8;
        const long double exact = directSum(extremeValue, x0, y0, t0, x0 + 7, y0 + 7, t0 + 7);
        EXPECT_LE(std::fabs(double(sat.voxelSum(x0, y0, t0, x0 + 7, y0 + 7, t0 + 7) - exact)),
                  sat.errorBound(512) + 4e-16 * double(exact));
    }
    std::cout << "1920x1080x3000 coarse table: quantum " << sat.quantum() << ", one-cell bound " << sat.errorBound(512)
              << ", " << sat.memoryBytes() / 1048576.0 << " MiB\n";
}

// The same volume at full resolution, where it matters for one-voxel boxes. A full table is
// 50 GB, but the arithmetic at the far corner depends only on the quantum, which follows from
// sum |v| of the whole volume: a table of the far-corner 64^3 block built with the whole
// volume's bound uses exactly the quantum, and so the error, of the full table there
// (prefix sums are exact integers and cannot overflow, wherever they are).
TEST(Sat, FullHdThreeThousandFramesFarCornerFullResolutionQuantum)
{
    const int x0 = 1920 - 64, y0 = 1080 - 64, t0 = 3000 - 64;
    SatOptions o;
    o.sumAbsBound = 1920.0 * 1080 * 3000 * 1e6;
    const auto sat = SummedAreaTable::build(64, 64, 64, [&](int t, float* out) {
        for (int y = 0; y < 64; ++y)
            for (int x = 0; x < 64; ++x) out[y * 64 + x] = extremeValue(x0 + x, y0 + y, t0 + t);
    }, o);
    double worst = 0;
    for (int t = 60; t < 64; ++t)
        for (int y = 60; y < 64; ++y)
            for (int x = 60; x < 64; ++x) {
                const double exact = extremeValue(x0 + x, y0 + y, t0 + t);
                const double err = std::fabs(sat.voxelSum(x, y, t, x, y, t) - exact);
                ASSERT_LE(err, sat.errorBound(1));
                worst = std::max(worst, err);
            }
    // What double prefix sums would err by there: 8 corner values near the volume's total.
    const double doubleScale = 8 * 0x1p-53 * 1920.0 * 1080 * 3000 * 1e6 / 13 * 1.2;
    std::cout << "1920x1080x3000 far corner, full-resolution quantum " << sat.quantum() << ": worst one-voxel error "
              << worst << " (bound " << sat.errorBound(1) << "; double prefix sums err by about " << doubleScale << ")\n";
    EXPECT_LT(sat.errorBound(1), doubleScale / 100);
}

TEST(Sat, FromACubeFieldAndBadInput)
{
    const auto cube = test::analyticCube(12, 10, 8, [](double x, double y, double t) { return x + y + t; });
    const auto sat = SummedAreaTable::build(cube, "value");
    EXPECT_DOUBLE_EQ(sat.voxelSum(11, 9, 7, 11, 9, 7), 27);
    EXPECT_THROW(SummedAreaTable::build(0, 5, 5, [](int, float*) {}), ValueError);
    SatOptions o;
    o.coarsen = 0;
    EXPECT_THROW(SummedAreaTable::build(5, 5, 5, [](int, float* f) { std::fill(f, f + 25, 1.0f); }, o), ValueError);
    EXPECT_THROW(SummedAreaTable::build(3, 3, 3, [](int t, float* f) {
                     std::fill(f, f + 9, 1.0f);
                     if (t == 2) f[4] = std::nanf("");
                 }),
                 ValueError);
    o.coarsen = 1;
    o.sumAbsBound = 5; // the data exceed it
    EXPECT_THROW(SummedAreaTable::build(3, 3, 3, [](int, float* f) { std::fill(f, f + 9, 1.0f); }, o), ValueError);
}
