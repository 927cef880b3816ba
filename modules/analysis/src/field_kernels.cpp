#include "detail/field_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <immintrin.h>
#include <limits>

namespace cubist::analysis::detail {
namespace {

// Cephes' atan (S. L. Moshier): atan(u) = u + u z P(z) / Q(z), z = u^2, for |u| <= 0.66,
// relative error about 1e-16.
constexpr double kP0 = -8.750608600031904122785e-1, kP1 = -1.615753718733365076637e1,
                 kP2 = -7.500855792314704667340e1, kP3 = -1.228866684490136173410e2,
                 kP4 = -6.485021904942025371773e1;
constexpr double kQ0 = 2.485846490142306297962e1, kQ1 = 1.650270098316988542046e2,
                 kQ2 = 4.328810604912902668951e2, kQ3 = 4.853903996359136964868e2,
                 kQ4 = 1.945506571482613964425e2;
constexpr double kPi = 3.141592653589793238463, kPi2 = 1.570796326794896619231, kPi4 = 0.785398163397448309616;

/// theta of one pixel from atan2's value, exactly as the definition computes it.
inline double thetaOf(double at)
{
    double theta = 0.5 * at + M_PI / 2;
    if (theta > M_PI / 2) theta -= M_PI;
    return theta;
}

inline double clampTo(double v, double lo, double hi) { return std::clamp(v, lo, hi); }

bool haveAvx2()
{
    static const bool yes = __builtin_cpu_supports("avx2");
    return yes;
}

/// All-ones in lane l of entry m where bit l of m is set.
alignas(16) constexpr std::uint32_t kLaneMasks[16][4] = {
    {0, 0, 0, 0}, {~0u, 0, 0, 0}, {0, ~0u, 0, 0}, {~0u, ~0u, 0, 0}, {0, 0, ~0u, 0}, {~0u, 0, ~0u, 0},
    {0, ~0u, ~0u, 0}, {~0u, ~0u, ~0u, 0}, {0, 0, 0, ~0u}, {~0u, 0, 0, ~0u}, {0, ~0u, 0, ~0u}, {~0u, ~0u, 0, ~0u},
    {0, 0, ~0u, ~0u}, {~0u, 0, ~0u, ~0u}, {0, ~0u, ~0u, ~0u}, {~0u, ~0u, ~0u, ~0u}};

/// The vector form of fastAtan2 (no fused multiply-add: the bound does not depend on it).
__attribute__((target("avx2"))) inline __m256d fastAtan2x4(__m256d y, __m256d x)
{
    const __m256d sign = _mm256_set1_pd(-0.0);
    const __m256d ax = _mm256_andnot_pd(sign, x), ay = _mm256_andnot_pd(sign, y);
    const __m256d mx = _mm256_max_pd(ax, ay), mn = _mm256_min_pd(ax, ay);
    const __m256d one = _mm256_set1_pd(1.0);
    const __m256d t = _mm256_div_pd(mn, mx);
    const __m256d big = _mm256_cmp_pd(t, _mm256_set1_pd(0.66), _CMP_GT_OQ);
    const __m256d u = _mm256_blendv_pd(t, _mm256_div_pd(_mm256_sub_pd(t, one), _mm256_add_pd(t, one)), big);
    const __m256d z = _mm256_mul_pd(u, u);
    __m256d p = _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(kP0), z), _mm256_set1_pd(kP1));
    p = _mm256_add_pd(_mm256_mul_pd(p, z), _mm256_set1_pd(kP2));
    p = _mm256_add_pd(_mm256_mul_pd(p, z), _mm256_set1_pd(kP3));
    p = _mm256_add_pd(_mm256_mul_pd(p, z), _mm256_set1_pd(kP4));
    __m256d q = _mm256_add_pd(z, _mm256_set1_pd(kQ0));
    q = _mm256_add_pd(_mm256_mul_pd(q, z), _mm256_set1_pd(kQ1));
    q = _mm256_add_pd(_mm256_mul_pd(q, z), _mm256_set1_pd(kQ2));
    q = _mm256_add_pd(_mm256_mul_pd(q, z), _mm256_set1_pd(kQ3));
    q = _mm256_add_pd(_mm256_mul_pd(q, z), _mm256_set1_pd(kQ4));
    const __m256d r0 = _mm256_add_pd(u, _mm256_div_pd(_mm256_mul_pd(_mm256_mul_pd(u, z), p), q));
    __m256d r = _mm256_add_pd(_mm256_and_pd(big, _mm256_set1_pd(kPi4)), r0);
    r = _mm256_blendv_pd(r, _mm256_sub_pd(_mm256_set1_pd(kPi2), r), _mm256_cmp_pd(ay, ax, _CMP_GT_OQ));
    r = _mm256_blendv_pd(r, _mm256_sub_pd(_mm256_set1_pd(kPi), r), x); // x < 0 (sign bit)
    return _mm256_or_pd(r, _mm256_and_pd(sign, y));                    // y < 0: -r
}

/// Clamp as std::clamp(v, lo, hi) does it: v < lo ? lo : hi < v ? hi : v (NaN stays NaN).
__attribute__((target("avx2"))) inline __m256d clampx4(__m256d v, __m256d lo, __m256d hi)
{
    const __m256d r = _mm256_blendv_pd(v, hi, _mm256_cmp_pd(hi, v, _CMP_LT_OQ));
    return _mm256_blendv_pd(r, lo, _mm256_cmp_pd(v, lo, _CMP_LT_OQ));
}

/// Pixel i's channels [g, a, b, c] from `acc` (four doubles a pixel).
struct FromAcc {
    const double* acc;
    /// Pixels i..i+3, one vector each.
    __attribute__((target("avx2"))) void operator()(std::size_t i, __m256d* p) const
    {
        for (int k = 0; k < 4; ++k) p[k] = _mm256_loadu_pd(acc + 4 * (i + k));
    }
    /// The channels of pixels i..n-1, four doubles a pixel.
    const double* channels(std::size_t i, std::size_t, double*) const { return acc + 4 * i; }
};

/// Pixel i's channels summed over a window: 0 + w0 s0, then + wq sq for q = 1.. in order, each
/// product rounded before its add (as temporalSum does it).
struct FromWindow {
    const double* const* src;
    const double* w;
    std::size_t nsrc, off;
    /// Pixels i..i+m-1 (m <= 4), one vector each.
    __attribute__((target("avx2"))) void operator()(std::size_t i, __m256d* p, int m = 4) const
    {
        const std::size_t at = off + 4 * i;
        const __m256d w0 = _mm256_set1_pd(w[0]);
        for (int k = 0; k < m; ++k)
            p[k] = _mm256_add_pd(_mm256_setzero_pd(), _mm256_mul_pd(w0, _mm256_loadu_pd(src[0] + at + 4 * k)));
        for (std::size_t q = 1; q < nsrc; ++q) {
            const __m256d wq = _mm256_set1_pd(w[q]);
            for (int k = 0; k < m; ++k)
                p[k] = _mm256_add_pd(p[k], _mm256_mul_pd(wq, _mm256_loadu_pd(src[q] + at + 4 * k)));
        }
    }
    /// The sums of pixels i..n-1 (fewer than four), written to `scratch` (four doubles a pixel).
    __attribute__((target("avx2"))) const double* channels(std::size_t i, std::size_t n, double* scratch) const
    {
        __m256d p[4];
        (*this)(i, p, int(n - i));
        for (std::size_t k = i; k < n; ++k) _mm256_storeu_pd(scratch + 4 * (k - i), p[k - i]);
        return scratch;
    }
};

/// finishPixels of pixels i < n whose channels `pixel(i)` gives, four at a time; the last
/// n % 4 by the reference, from pixel.channels (which may write them to `scratch`).
template <typename Pixel>
__attribute__((target("avx2"))) void finishAvx2(const Pixel& pixel, double* scratch, std::size_t n,
                                                double flatTrace, float* imp, float* angle, float* coh)
{
    const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
    const __m256d fmax = _mm256_set1_pd(double(std::numeric_limits<float>::max()));
    const __m256d flat = _mm256_set1_pd(flatTrace), half = _mm256_set1_pd(0.5), pi2 = _mm256_set1_pd(M_PI / 2),
                  pi = _mm256_set1_pd(M_PI), four = _mm256_set1_pd(4.0), two = _mm256_set1_pd(2.0);
    const __m256d eps = _mm256_set1_pd(kFastAtan2Error), inf = _mm256_set1_pd(std::numeric_limits<double>::infinity());
    const __m256d sign = _mm256_set1_pd(-0.0);
    std::size_t i = 0;
    for (; i + 4 <= n; i += 4) {
        // Four pixels' [g, a, b, c], transposed to one vector a channel.
        __m256d p[4];
        pixel(i, p);
        const __m256d p0 = p[0], p1 = p[1], p2 = p[2], p3 = p[3];
        const __m256d t0 = _mm256_unpacklo_pd(p0, p1), t1 = _mm256_unpackhi_pd(p0, p1);
        const __m256d t2 = _mm256_unpacklo_pd(p2, p3), t3 = _mm256_unpackhi_pd(p2, p3);
        const __m256d g = _mm256_permute2f128_pd(t0, t2, 0x20), a = _mm256_permute2f128_pd(t1, t3, 0x20);
        const __m256d b = _mm256_permute2f128_pd(t0, t2, 0x31), c = _mm256_permute2f128_pd(t1, t3, 0x31);
        if (imp) _mm_storeu_ps(imp + i, _mm256_cvtpd_ps(clampx4(g, zero, fmax)));
        if (!angle) continue;
        const __m256d trace = _mm256_add_pd(a, c);
        const __m256d on = _mm256_cmp_pd(trace, flat, _CMP_GT_OQ); // trace > flatTrace
        const __m256d amc = _mm256_sub_pd(a, c);
        const __m256d diff =
            _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(amc, amc), _mm256_mul_pd(_mm256_mul_pd(four, b), b)));
        const __m256d cohv = clampx4(_mm256_div_pd(diff, trace), zero, one);
        const __m256d y = _mm256_mul_pd(two, b);
        const __m256d at = fastAtan2x4(y, amc);
        // theta at both ends of the bound; where they round to one float on one side of the
        // wrap, the definition's value lies between them and rounds to it too.
        __m256d lo = _mm256_add_pd(_mm256_mul_pd(half, _mm256_sub_pd(at, eps)), pi2);
        __m256d hi = _mm256_add_pd(_mm256_mul_pd(half, _mm256_add_pd(at, eps)), pi2);
        const __m256d wlo = _mm256_cmp_pd(lo, pi2, _CMP_GT_OQ), whi = _mm256_cmp_pd(hi, pi2, _CMP_GT_OQ);
        lo = _mm256_blendv_pd(lo, _mm256_sub_pd(lo, pi), wlo);
        hi = _mm256_blendv_pd(hi, _mm256_sub_pd(hi, pi), whi);
        const __m128 flo = _mm256_cvtpd_ps(lo), fhi = _mm256_cvtpd_ps(hi);
        // The fast value serves where both arguments are non-zero and finite.
        const __m256d ay = _mm256_andnot_pd(sign, y), ax = _mm256_andnot_pd(sign, amc);
        const __m256d fine = _mm256_and_pd(
            _mm256_and_pd(_mm256_cmp_pd(ax, zero, _CMP_GT_OQ), _mm256_cmp_pd(ay, zero, _CMP_GT_OQ)),
            _mm256_and_pd(_mm256_cmp_pd(ax, inf, _CMP_LT_OQ), _mm256_cmp_pd(ay, inf, _CMP_LT_OQ)));
        const int same = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(_mm_castps_si128(flo), _mm_castps_si128(fhi))));
        const int onMask = _mm256_movemask_pd(on);
        const int okMask = _mm256_movemask_pd(fine) & same & ~(_mm256_movemask_pd(wlo) ^ _mm256_movemask_pd(whi));
        const __m128 onLanes = _mm_load_ps(reinterpret_cast<const float*>(kLaneMasks[onMask]));
        alignas(16) float av[4], cv[4];
        _mm_store_ps(av, _mm_and_ps(onLanes, flo));
        _mm_store_ps(cv, _mm_and_ps(onLanes, _mm256_cvtpd_ps(cohv)));
        if ((onMask & ~okMask) != 0) { // the definition for the pixels the fast value cannot serve
            alignas(32) double ya[4], xa[4];
            _mm256_store_pd(ya, y);
            _mm256_store_pd(xa, amc);
            for (int l = 0; l < 4; ++l)
                if ((onMask >> l & 1) && !(okMask >> l & 1)) av[l] = float(thetaOf(std::atan2(ya[l], xa[l])));
        }
        _mm_storeu_ps(angle + i, _mm_load_ps(av));
        _mm_storeu_ps(coh + i, _mm_load_ps(cv));
    }
    if (i < n)
        finishPixelsReference(pixel.channels(i, n, scratch), n - i, flatTrace, imp ? imp + i : nullptr,
                              angle ? angle + i : nullptr, coh ? coh + i : nullptr);
}

} // namespace

double fastAtan2(double y, double x)
{
    const double ax = std::fabs(x), ay = std::fabs(y);
    const double mx = std::max(ax, ay), mn = std::min(ax, ay);
    const double t = mn / mx;
    const bool big = t > 0.66;
    const double u = big ? (t - 1.0) / (t + 1.0) : t;
    const double z = u * u;
    double p = kP0 * z + kP1;
    p = p * z + kP2;
    p = p * z + kP3;
    p = p * z + kP4;
    double q = z + kQ0;
    q = q * z + kQ1;
    q = q * z + kQ2;
    q = q * z + kQ3;
    q = q * z + kQ4;
    double r = (big ? kPi4 : 0.0) + (u + u * z * p / q);
    if (ay > ax) r = kPi2 - r;
    if (std::signbit(x)) r = kPi - r;
    return std::signbit(y) ? -r : r;
}

void finishPixelsReference(const double* acc, std::size_t n, double flatTrace, float* imp, float* angle, float* coh)
{
    for (std::size_t i = 0; i < n; ++i) {
        const double* ch = acc + 4 * i;
        // Rounding must not make importance negative; a gradient beyond float (only for fields
        // near FLT_MAX) is held at FLT_MAX rather than written as Inf.
        if (imp) imp[i] = float(clampTo(ch[0], 0.0, double(std::numeric_limits<float>::max())));
        if (!angle) continue;
        const double a = ch[1], bb = ch[2], c = ch[3];
        const double trace = a + c;
        if (!(trace > flatTrace)) {
            angle[i] = 0;
            coh[i] = 0;
            continue;
        }
        const double diff = std::sqrt((a - c) * (a - c) + 4 * bb * bb);
        // Dominant gradient direction, then the edge (stroke) direction across it.
        angle[i] = float(thetaOf(std::atan2(2 * bb, a - c)));
        coh[i] = float(clampTo(diff / trace, 0.0, 1.0));
    }
}

void finishPixels(const double* acc, std::size_t n, double flatTrace, float* imp, float* angle, float* coh)
{
    if (haveAvx2())
        finishAvx2(FromAcc{acc}, nullptr, n, flatTrace, imp, angle, coh);
    else
        finishPixelsReference(acc, n, flatTrace, imp, angle, coh);
}

void temporalSum(double* acc, const double* const* src, const double* w, std::size_t nsrc, std::size_t off,
                 std::size_t len)
{
    if (nsrc == 0) {
        std::fill(acc, acc + len, 0.0);
        return;
    }
    const double w0 = w[0];
    const double* s0 = src[0] + off;
    for (std::size_t i = 0; i < len; ++i) acc[i] = 0.0 + w0 * s0[i];
    for (std::size_t q = 1; q < nsrc; ++q) {
        const double wq = w[q];
        const double* sq = src[q] + off;
        for (std::size_t i = 0; i < len; ++i) acc[i] += wq * sq[i];
    }
}

void finishWindow(const double* const* src, const double* w, std::size_t nsrc, std::size_t off, std::size_t n,
                  double flatTrace, float* imp, float* angle, float* coh, double* acc)
{
    if (haveAvx2() && nsrc > 0) {
        // The sum of each four pixels in registers, straight into their fields: no row of sums
        // written and read back.
        finishAvx2(FromWindow{src, w, nsrc, off}, acc, n, flatTrace, imp, angle, coh);
        return;
    }
    temporalSum(acc, src, w, nsrc, off, 4 * n);
    finishPixelsReference(acc, n, flatTrace, imp, angle, coh);
}

} // namespace cubist::analysis::detail
