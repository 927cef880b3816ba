#include <cubist/render/rasteriser.h>

#include <cubist/draw/sample.h>

#include <cubist/core/error.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <limits>
#include <array>
#include <tbb/parallel_for.h>
#include <type_traits>
#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace cubist::render {

using namespace cubist::draw;

namespace {

/// Tile sizes: cells search sites per 32 x 32 tile (tighter candidate lists); the other layers
/// bin per 64 x 64 tile (small strokes then straddle fewer tiles).
constexpr int kCellTile = 32;
constexpr int kTile = 64;

/// floor and ceil for values well inside int range, without a libm call (the x86-64 baseline
/// has no SSE4.1 round instruction, so std::floor is a function call per texel or row).
inline int ifloor(double v)
{
    const int i = int(v);
    return i - (v < i);
}
inline int iceil(double v)
{
    const int i = int(v);
    return i + (v > i);
}
/// floor and ceil to int of any value, NaN and infinities included (clamped far outside any
/// frame first, so the conversion is defined; NaN goes to the low end).
inline double pxClamp(double v) { return v > -1e8 ? (v < 1e8 ? v : 1e8) : -1e8; }
inline int pxFloor(double v) { return ifloor(pxClamp(v)); }
inline int pxCeil(double v) { return iceil(pxClamp(v)); }

/// Bilinear sample at continuous texel coordinates (draw/sample.h: the rule the per-pixel
/// cuts share).
template <bool Wrap>
inline void sample(const Texture& t, double x, double y, float* out)
{
    draw::sampleBilinear<Wrap>(t, x, y, out);
}

inline float modulation(const Texture* t, float strength, double x, double y)
{
    if (!t) return 1.0f;
    float m[3];
    sample<true>(*t, x, y, m);
    return 1 - strength + strength * m[0];
}

struct Seg {
    double ax, ay, dx, dy, invL2; ///< invL2 = 1 / |b - a|^2, 0 for a point
};
/// In double: any finite float segment, however long, gives finite squared distances.
inline Seg prep(const Cell& c)
{
    const double dx = double(c.bx) - c.ax, dy = double(c.by) - c.ay, L2 = dx * dx + dy * dy;
    return {c.ax, c.ay, dx, dy, L2 > 0 ? 1 / L2 : 0.0};
}
/// Squared distance from p to a segment: the one function both the indexed and the
/// brute-force Voronoi use, so that they agree to the bit.
inline double segDist2(const Seg& c, double px, double py)
{
    const double u = std::clamp(((px - c.ax) * c.dx + (py - c.ay) * c.dy) * c.invL2, 0.0, 1.0);
    const double qx = c.ax + u * c.dx - px, qy = c.ay + u * c.dy - py;
    return qx * qx + qy * qy;
}
/// Distance from a point to a cell's segment in double (for the search bounds).
inline double pointSegD(const Cell& c, double px, double py)
{
    const double dx = double(c.bx) - c.ax, dy = double(c.by) - c.ay, L2 = dx * dx + dy * dy;
    const double u = L2 > 0 ? std::clamp(((px - c.ax) * dx + (py - c.ay) * dy) / L2, 0.0, 1.0) : 0.0;
    return std::hypot(c.ax + u * dx - px, c.ay + u * dy - py);
}

/// One stroke's pixels in a tile, flattened over its rows (structure of arrays): the pixel's
/// byte offset in the RGBA image, 16 (y W + x), float(x), and its row's texel coordinates at
/// x = 0 (Ub, Vb). Each array holds kRunSlack entries more than the tile's pixels: rows are
/// written eight entries at a time, and the last group is padded.
constexpr std::size_t kRunSlack = 16;
struct Run {
    std::vector<std::uint32_t> pix;
    std::vector<float> fx, ub, vb;
    void reserve(std::size_t n)
    {
        if (pix.size() >= n + kRunSlack) return;
        pix.resize(n + kRunSlack);
        fx.resize(n + kRunSlack);
        ub.resize(n + kRunSlack);
        vb.resize(n + kRunSlack);
    }
};

/// The RGBA pixel at a byte offset.
inline float* at(float* px, std::uint32_t offset) { return reinterpret_cast<float*>(reinterpret_cast<char*>(px) + offset); }

/// What a stroke's pixels share: its level's bordered (coverage, modulation) texels, PW texel
/// pairs a row, the texel steps per pixel in x, and its paint.
struct Shade {
    const float* tex;
    int PW;
    float dU, dV, opacity, base, strength, cr, cg, cb;
    std::uint32_t id;
};

/// Composites a run's n pixels (padded to a multiple of 8 past n) into the premultiplied
/// RGBA image px, and with ids (non-null) sets the id where the stroke's alpha is >= 0.5.
/// Every version does per pixel exactly the scalar operations, in the same order (no FMA),
/// so the bits do not depend on the version the CPU runs. This one: the rule, a pixel at a time.
template <bool kId>
void compositeScalar(const std::uint32_t* pix, const float* fx, const float* ub, const float* vb, int n, const Shade& s,
                     float* px, std::uint32_t* ids)
{
    const float* tex = s.tex;
    const int PW = s.PW;
    for (int i = 0; i < n; ++i) {
        const float U = std::max(0.0f, ub[i] + fx[i] * s.dU), V = std::max(0.0f, vb[i] + fx[i] * s.dV);
        const int iu = int(U), iv = int(V);
        const float wu = U - float(iu), wv = V - float(iv);
        const float* p00 = tex + (iv * PW + iu) * 2;
        const float* p01 = p00 + PW * 2;
        const float t0 = p00[0] + wu * (p00[2] - p00[0]), t1 = p01[0] + wu * (p01[2] - p01[0]);
        const float m0 = p00[1] + wu * (p00[3] - p00[1]), m1 = p01[1] + wu * (p01[3] - p01[1]);
        const float alpha = (t0 + wv * (t1 - t0)) * s.opacity;
        const float f = (s.base + s.strength * (m0 + wv * (m1 - m0))) * alpha;
        const float k = 1 - alpha;
        float* dst = at(px, pix[i]);
        dst[0] = s.cr * f + dst[0] * k;
        dst[1] = s.cg * f + dst[1] * k;
        dst[2] = s.cb * f + dst[2] * k;
        dst[3] = alpha + dst[3] * k;
        if constexpr (kId)
            if (alpha >= 0.5f) ids[pix[i] >> 4] = s.id;
    }
}

#if defined(__SSE2__)
/// Four pixels at a time in SSE2 (the x86-64 baseline): the texel pairs of the four gathered
/// and transposed to the coverage and modulation of each corner, then the scalar operations
/// per lane, and R, G, B, A composited as one vector per pixel.
template <bool kId>
void compositeSse2(const std::uint32_t* pix, const float* fx, const float* ub, const float* vb, int n, const Shade& s,
                   float* px, std::uint32_t* ids)
{
    const float* tex = s.tex;
    const int PW = s.PW;
    const __m128 col = _mm_setr_ps(s.cr, s.cg, s.cb, 1.0f);
    const __m128 vdU = _mm_set1_ps(s.dU), vdV = _mm_set1_ps(s.dV), zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f),
                 vop = _mm_set1_ps(s.opacity), vbase = _mm_set1_ps(s.base), vstr = _mm_set1_ps(s.strength),
                 half = _mm_set1_ps(0.5f);
    alignas(16) int au[4], av[4];
    for (int i = 0; i < n; i += 4) {
        const __m128 X = _mm_loadu_ps(fx + i);
        const __m128 U = _mm_max_ps(_mm_add_ps(_mm_loadu_ps(ub + i), _mm_mul_ps(X, vdU)), zero);
        const __m128 V = _mm_max_ps(_mm_add_ps(_mm_loadu_ps(vb + i), _mm_mul_ps(X, vdV)), zero);
        const __m128i iu = _mm_cvttps_epi32(U), iv = _mm_cvttps_epi32(V);
        const __m128 wu = _mm_sub_ps(U, _mm_cvtepi32_ps(iu)), wv = _mm_sub_ps(V, _mm_cvtepi32_ps(iv));
        _mm_store_si128(reinterpret_cast<__m128i*>(au), iu);
        _mm_store_si128(reinterpret_cast<__m128i*>(av), iv);
        const float* q0 = tex + (av[0] * PW + au[0]) * 2;
        const float* q1 = tex + (av[1] * PW + au[1]) * 2;
        const float* q2 = tex + (av[2] * PW + au[2]) * 2;
        const float* q3 = tex + (av[3] * PW + au[3]) * 2;
        __m128 t00 = _mm_loadu_ps(q0), m00 = _mm_loadu_ps(q1), t10 = _mm_loadu_ps(q2), m10 = _mm_loadu_ps(q3);
        __m128 t01 = _mm_loadu_ps(q0 + PW * 2), m01 = _mm_loadu_ps(q1 + PW * 2), t11 = _mm_loadu_ps(q2 + PW * 2),
               m11 = _mm_loadu_ps(q3 + PW * 2);
        _MM_TRANSPOSE4_PS(t00, m00, t10, m10); // upper row: t00 m00 t10 m10 of each pixel
        _MM_TRANSPOSE4_PS(t01, m01, t11, m11); // lower row
        const __m128 t0 = _mm_add_ps(t00, _mm_mul_ps(wu, _mm_sub_ps(t10, t00)));
        const __m128 m0 = _mm_add_ps(m00, _mm_mul_ps(wu, _mm_sub_ps(m10, m00)));
        const __m128 t1 = _mm_add_ps(t01, _mm_mul_ps(wu, _mm_sub_ps(t11, t01)));
        const __m128 m1 = _mm_add_ps(m01, _mm_mul_ps(wu, _mm_sub_ps(m11, m01)));
        const __m128 alpha = _mm_mul_ps(_mm_add_ps(t0, _mm_mul_ps(wv, _mm_sub_ps(t1, t0))), vop);
        const __m128 mw = _mm_add_ps(m0, _mm_mul_ps(wv, _mm_sub_ps(m1, m0)));
        const __m128 f = _mm_mul_ps(_mm_add_ps(vbase, _mm_mul_ps(vstr, mw)), alpha);
        const __m128 k = _mm_sub_ps(one, alpha);
        const __m128 fa0 = _mm_unpacklo_ps(f, alpha), fa1 = _mm_unpackhi_ps(f, alpha);
        const __m128 fac[4] = {_mm_shuffle_ps(fa0, fa0, _MM_SHUFFLE(1, 0, 0, 0)), _mm_shuffle_ps(fa0, fa0, _MM_SHUFFLE(3, 2, 2, 2)),
                               _mm_shuffle_ps(fa1, fa1, _MM_SHUFFLE(1, 0, 0, 0)), _mm_shuffle_ps(fa1, fa1, _MM_SHUFFLE(3, 2, 2, 2))};
        const __m128 ks[4] = {_mm_shuffle_ps(k, k, _MM_SHUFFLE(0, 0, 0, 0)), _mm_shuffle_ps(k, k, _MM_SHUFFLE(1, 1, 1, 1)),
                              _mm_shuffle_ps(k, k, _MM_SHUFFLE(2, 2, 2, 2)), _mm_shuffle_ps(k, k, _MM_SHUFFLE(3, 3, 3, 3))};
        const int lanes = std::min(4, n - i);
        for (int j = 0; j < lanes; ++j) {
            float* dst = at(px, pix[i + j]);
            _mm_storeu_ps(dst, _mm_add_ps(_mm_mul_ps(col, fac[j]), _mm_mul_ps(_mm_loadu_ps(dst), ks[j])));
        }
        if constexpr (kId) {
            const int m = _mm_movemask_ps(_mm_cmpge_ps(alpha, half));
            for (int j = 0; j < lanes; ++j)
                if (m >> j & 1) ids[pix[i + j] >> 4] = s.id;
        }
    }
}

/// Four floats at a and four at b, in the low and the high half.
__attribute__((target("avx2"), always_inline)) inline __m256 loadPair(const float* a, const float* b)
{
    return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(a)), _mm_loadu_ps(b), 1);
}

/// Eight pixels at a time in AVX2 (where the CPU has it): as the SSE2 version, pixels j and
/// j + 4 sharing a register (one in each 128-bit half), so the 4 x 4 transposes and the
/// per-pixel RGBA composite work within the halves.
template <bool kId>
__attribute__((target("avx2"))) void compositeAvx2(const std::uint32_t* pix, const float* fx, const float* ub,
                                                   const float* vb, int n, const Shade& s, float* px, std::uint32_t* ids)
{
    const float* tex = s.tex;
    const int PW2 = s.PW * 2;
    const __m256 col = _mm256_setr_ps(s.cr, s.cg, s.cb, 1.0f, s.cr, s.cg, s.cb, 1.0f);
    const __m256 vdU = _mm256_set1_ps(s.dU), vdV = _mm256_set1_ps(s.dV), zero = _mm256_setzero_ps(),
                 one = _mm256_set1_ps(1.0f), vop = _mm256_set1_ps(s.opacity), vbase = _mm256_set1_ps(s.base),
                 vstr = _mm256_set1_ps(s.strength), half = _mm256_set1_ps(0.5f);
    const __m256i vPW = _mm256_set1_epi32(s.PW);
    alignas(32) int off[8];
    for (int i = 0; i < n; i += 8) {
        const __m256 X = _mm256_loadu_ps(fx + i);
        const __m256 U = _mm256_max_ps(_mm256_add_ps(_mm256_loadu_ps(ub + i), _mm256_mul_ps(X, vdU)), zero);
        const __m256 V = _mm256_max_ps(_mm256_add_ps(_mm256_loadu_ps(vb + i), _mm256_mul_ps(X, vdV)), zero);
        const __m256i iu = _mm256_cvttps_epi32(U), iv = _mm256_cvttps_epi32(V);
        const __m256 wu = _mm256_sub_ps(U, _mm256_cvtepi32_ps(iu)), wv = _mm256_sub_ps(V, _mm256_cvtepi32_ps(iv));
        // (iv PW + iu) 2, as the scalar int arithmetic
        _mm256_store_si256(reinterpret_cast<__m256i*>(off),
                           _mm256_slli_epi32(_mm256_add_epi32(_mm256_mullo_epi32(iv, vPW), iu), 1));
        __m256 c[2][4];
        for (int r = 0; r < 2; ++r) { // the texel pairs of texel row r of pixels j and j + 4
            const float* q = tex + r * PW2;
            const __m256 a0 = loadPair(q + off[0], q + off[4]), a1 = loadPair(q + off[1], q + off[5]),
                         a2 = loadPair(q + off[2], q + off[6]), a3 = loadPair(q + off[3], q + off[7]);
            const __m256 u0 = _mm256_unpacklo_ps(a0, a1), u1 = _mm256_unpacklo_ps(a2, a3);
            const __m256 u2 = _mm256_unpackhi_ps(a0, a1), u3 = _mm256_unpackhi_ps(a2, a3);
            c[r][0] = _mm256_shuffle_ps(u0, u1, _MM_SHUFFLE(1, 0, 1, 0)); // t00 (r 0) or t01 (r 1)
            c[r][1] = _mm256_shuffle_ps(u0, u1, _MM_SHUFFLE(3, 2, 3, 2)); // m00 / m01
            c[r][2] = _mm256_shuffle_ps(u2, u3, _MM_SHUFFLE(1, 0, 1, 0)); // t10 / t11
            c[r][3] = _mm256_shuffle_ps(u2, u3, _MM_SHUFFLE(3, 2, 3, 2)); // m10 / m11
        }
        const __m256 t0 = _mm256_add_ps(c[0][0], _mm256_mul_ps(wu, _mm256_sub_ps(c[0][2], c[0][0])));
        const __m256 m0 = _mm256_add_ps(c[0][1], _mm256_mul_ps(wu, _mm256_sub_ps(c[0][3], c[0][1])));
        const __m256 t1 = _mm256_add_ps(c[1][0], _mm256_mul_ps(wu, _mm256_sub_ps(c[1][2], c[1][0])));
        const __m256 m1 = _mm256_add_ps(c[1][1], _mm256_mul_ps(wu, _mm256_sub_ps(c[1][3], c[1][1])));
        const __m256 alpha = _mm256_mul_ps(_mm256_add_ps(t0, _mm256_mul_ps(wv, _mm256_sub_ps(t1, t0))), vop);
        const __m256 mw = _mm256_add_ps(m0, _mm256_mul_ps(wv, _mm256_sub_ps(m1, m0)));
        const __m256 f = _mm256_mul_ps(_mm256_add_ps(vbase, _mm256_mul_ps(vstr, mw)), alpha);
        const __m256 k = _mm256_sub_ps(one, alpha);
        const __m256 fa0 = _mm256_unpacklo_ps(f, alpha), fa1 = _mm256_unpackhi_ps(f, alpha);
        // pixels (j, j + 4): f f f alpha and k k k k of each, one per half
        const __m256 fac[4] = {_mm256_shuffle_ps(fa0, fa0, _MM_SHUFFLE(1, 0, 0, 0)),
                               _mm256_shuffle_ps(fa0, fa0, _MM_SHUFFLE(3, 2, 2, 2)),
                               _mm256_shuffle_ps(fa1, fa1, _MM_SHUFFLE(1, 0, 0, 0)),
                               _mm256_shuffle_ps(fa1, fa1, _MM_SHUFFLE(3, 2, 2, 2))};
        const __m256 ks[4] = {_mm256_shuffle_ps(k, k, _MM_SHUFFLE(0, 0, 0, 0)), _mm256_shuffle_ps(k, k, _MM_SHUFFLE(1, 1, 1, 1)),
                              _mm256_shuffle_ps(k, k, _MM_SHUFFLE(2, 2, 2, 2)), _mm256_shuffle_ps(k, k, _MM_SHUFFLE(3, 3, 3, 3))};
        const int lanes = std::min(8, n - i);
        for (int j = 0; j < 4; ++j) {
            float* a = at(px, pix[i + j]);
            if (lanes == 8 || j + 4 < lanes) { // a full group takes this branch only
                float* b = at(px, pix[i + j + 4]);
                const __m256 D = loadPair(a, b);
                const __m256 R = _mm256_add_ps(_mm256_mul_ps(col, fac[j]), _mm256_mul_ps(D, ks[j]));
                _mm_storeu_ps(a, _mm256_castps256_ps128(R));
                _mm_storeu_ps(b, _mm256_extractf128_ps(R, 1));
            } else if (j < lanes) {
                const __m128 R = _mm_add_ps(_mm_mul_ps(_mm256_castps256_ps128(col), _mm256_castps256_ps128(fac[j])),
                                            _mm_mul_ps(_mm_loadu_ps(a), _mm256_castps256_ps128(ks[j])));
                _mm_storeu_ps(a, R);
            }
        }
        if constexpr (kId) {
            const int m = _mm256_movemask_ps(_mm256_cmp_ps(alpha, half, _CMP_GE_OQ));
            for (int j = 0; j < lanes; ++j)
                if (m >> j & 1) ids[pix[i + j] >> 4] = s.id;
        }
    }
}
#endif

/// A stroke's rows within a tile: [ya, yb) x [tx0, tx1) and the per-row span rule's terms.
struct StrokeRows {
    float cx, cy, i00, i01, i10, i11, r00, r10, su, sv, dU, dV;
    int ya, yb, tx0, tx1;
    std::uint32_t W;
};

typedef float V8f __attribute__((vector_size(32)));
typedef std::int32_t V8i __attribute__((vector_size(32)));
typedef std::uint32_t V8u __attribute__((vector_size(32)));
#define CUBIST_SPLAT8(v) {v, v, v, v, v, v, v, v}

/// Lays out the stroke's pixels in the tile, row after row (the Run), padded to a group of 8
/// with copies of the last pixel (the padding reads real texels and is never stored); returns
/// their count. Eight rows at a time in GCC's vector types (the target's widest registers,
/// the operations of the scalar rule per lane): a row's span is the x where |a| <= 1 and
/// |b| <= 1 (a, b linear in x) between the pixel centres x + 0.5 in [cx + lo, cx + hi].
/// Inlined into each version, so that it compiles for the version's target. kLanes (the AVX2
/// version, whose shuffles are single instructions): each block of rows is written eight
/// pixels at a time across its rows, not row by row (no branch on a row's length).
template <bool kLanes>
__attribute__((always_inline)) inline int buildRun(const StrokeRows& g, Run& run)
{
    std::uint32_t* __restrict pix = run.pix.data();
    float *__restrict fxs = run.fx.data(), *__restrict ubs = run.ub.data(), *__restrict vbs = run.vb.data();
    const V8i iota = {0, 1, 2, 3, 4, 5, 6, 7};
    const float ks[2] = {g.i00, g.i10}, rks[2] = {g.r00, g.r10}, cs[2] = {g.i01, g.i11};
    const float A = (0.5f - g.cx) * g.dU, B = (0.5f - g.cx) * g.dV;
    const V8f kMin = CUBIST_SPLAT8(-1e30f), kMax = CUBIST_SPLAT8(1e30f), kLow = CUBIST_SPLAT8(-1e8f),
              kHigh = CUBIST_SPLAT8(1e8f);
    const V8i tx0 = CUBIST_SPLAT8(g.tx0), tx1 = CUBIST_SPLAT8(g.tx1);
    const V8u iota16 = {0, 16, 32, 48, 64, 80, 96, 112};
    const V8f iotaF = {0, 1, 2, 3, 4, 5, 6, 7};
    int np = 0;
    for (int y0 = g.ya; y0 < g.yb; y0 += 8) {
        const V8f dy = (__builtin_convertvector(y0 + iota, V8f) + 0.5f) - g.cy;
        V8f lo = kMin, hi = kMax;
        for (int q = 0; q < 2; ++q) { // -1 <= k (x + .5 - cx) + c0 <= 1
            const V8f c0 = cs[q] * dy;
            if (ks[q] == 0) {
                hi = ((c0 < -1.0f) | (c0 > 1.0f)) ? kMin : hi;
                continue;
            }
            const V8f e0 = (-1.0f - c0) * rks[q], e1 = (1.0f - c0) * rks[q];
            const V8i swap = e0 > e1;
            const V8f a = swap ? e1 : e0, b = swap ? e0 : e1;
            lo = lo < a ? a : lo; // std::max(lo, a)
            hi = b < hi ? b : hi; // std::min(hi, b)
        }
        // pxCeil and pxFloor in float: the clamp to +-1e8 and the truncation give what the
        // double versions give for a float
        V8f va = (g.cx + lo) - 0.5f, vb = (g.cx + hi) - 0.5f;
        va = va > kLow ? (va < kHigh ? va : kHigh) : kLow;
        vb = vb > kLow ? (vb < kHigh ? vb : kHigh) : kLow;
        V8i xa = __builtin_convertvector(va, V8i), xb = __builtin_convertvector(vb, V8i);
        xa -= va > __builtin_convertvector(xa, V8f); // ceil: masks are -1
        xb += vb < __builtin_convertvector(xb, V8f); // floor
        xb += 1;
        xa = tx0 < xa ? xa : tx0;
        xb = xb < tx1 ? xb : tx1;
        // U = (a + 1) su - 0.5 + 1 (the border), in [0.5, W + 0.5] up to rounding
        const V8f Ub = ((A + (cs[0] * dy) * g.su) + g.su) + 0.5f, Vb = ((B + (cs[1] * dy) * g.sv) + g.sv) + 0.5f;
        xb = hi >= lo ? xb : xa; // an empty span where the row misses the stroke
        const int nRows = std::min(8, g.yb - y0);
        if constexpr (kLanes) {
            // The block's pixels eight at a time, whatever their rows: lane K (counted from the
            // block's first pixel) lies in the first row r whose pixels end after K (E[r] > K,
            // E the rows' running end), at x = xa[r] + K - (E[r] - len[r]).
            const V8i zero = CUBIST_SPLAT8(0), nr = CUBIST_SPLAT8(nRows);
            const V8i len = (iota < nr) & (xb > xa) ? xb - xa : zero;
            V8i E = len + __builtin_shuffle(len, zero, V8i{8, 0, 1, 2, 3, 4, 5, 6});
            E += __builtin_shuffle(E, zero, V8i{8, 8, 0, 1, 2, 3, 4, 5});
            E += __builtin_shuffle(E, zero, V8i{8, 8, 8, 8, 0, 1, 2, 3});
            const V8i xd = xa - (E - len); // x - K in each row
            const V8u pd = (V8u(y0 + iota) * g.W + V8u(xd)) << 4;
            const int total = E[7];
            const V8i four = CUBIST_SPLAT8(4), two = CUBIST_SPLAT8(2), one = CUBIST_SPLAT8(1), three = CUBIST_SPLAT8(3);
            for (int k = 0; k < total; k += 8) {
                const V8i K = k + iota;
                V8i r = zero; // lower bound of K in E (E[7] > K for a pixel of the block)
                r += __builtin_shuffle(E, r + three) > K ? zero : four;
                r += __builtin_shuffle(E, r + one) > K ? zero : two;
                r += __builtin_shuffle(E, r) > K ? zero : one;
                const V8u p = __builtin_shuffle(pd, V8u(r)) + (V8u(K) << 4);
                const V8f f = __builtin_convertvector(__builtin_shuffle(xd, r) + K, V8f);
                const V8f U = __builtin_shuffle(Ub, r), V = __builtin_shuffle(Vb, r);
                __builtin_memcpy(pix + np + k, &p, sizeof p);
                __builtin_memcpy(fxs + np + k, &f, sizeof f);
                __builtin_memcpy(ubs + np + k, &U, sizeof U);
                __builtin_memcpy(vbs + np + k, &V, sizeof V);
            }
            np += total;
            continue;
        }
        for (int j = 0; j < nRows; ++j) {
            const int x0 = xa[j], x1 = xb[j];
            if (x1 <= x0) continue;
            // 16 (y W + x) and float(x) step by 128 and 8 (exact: x is a pixel of the frame)
            V8u p = ((std::uint32_t(y0 + j) * g.W + std::uint32_t(x0)) << 4) + iota16;
            V8f f = float(x0) + iotaF;
            const V8f U = CUBIST_SPLAT8(Ub[j]), V = CUBIST_SPLAT8(Vb[j]);
            // eight entries at a time: those past the row are overwritten by the next row or
            // the padding (the buffers hold kRunSlack more)
            for (int k = np, e = np + (x1 - x0); k < e; k += 8) {
                __builtin_memcpy(pix + k, &p, sizeof p);
                __builtin_memcpy(fxs + k, &f, sizeof f);
                __builtin_memcpy(ubs + k, &U, sizeof U);
                __builtin_memcpy(vbs + k, &V, sizeof V);
                p += 128;
                f += 8.0f;
            }
            np += x1 - x0;
        }
    }
    if (np == 0) return 0;
    const std::uint32_t lp = pix[np - 1];
    const float lf = fxs[np - 1], lu = ubs[np - 1], lv = vbs[np - 1];
    const V8u pp = CUBIST_SPLAT8(lp);
    const V8f pf = CUBIST_SPLAT8(lf), pu = CUBIST_SPLAT8(lu), pv = CUBIST_SPLAT8(lv);
    __builtin_memcpy(pix + np, &pp, sizeof pp);
    __builtin_memcpy(fxs + np, &pf, sizeof pf);
    __builtin_memcpy(ubs + np, &pu, sizeof pu);
    __builtin_memcpy(vbs + np, &pv, sizeof pv);
    return np;
}
#undef CUBIST_SPLAT8

/// Draws a stroke's pixels in a tile; returns how many.
using StrokeFn = int (*)(const StrokeRows&, Run&, const Shade&, float* px, std::uint32_t* ids);

template <bool kId>
int strokeScalar(const StrokeRows& g, Run& r, const Shade& s, float* px, std::uint32_t* ids)
{
    const int n = buildRun<false>(g, r);
    compositeScalar<kId>(r.pix.data(), r.fx.data(), r.ub.data(), r.vb.data(), n, s, px, ids);
    return n;
}
#if defined(__SSE2__)
template <bool kId>
int strokeSse2(const StrokeRows& g, Run& r, const Shade& s, float* px, std::uint32_t* ids)
{
    const int n = buildRun<false>(g, r);
    compositeSse2<kId>(r.pix.data(), r.fx.data(), r.ub.data(), r.vb.data(), n, s, px, ids);
    return n;
}
template <bool kId>
__attribute__((target("avx2"))) int strokeAvx2(const StrokeRows& g, Run& r, const Shade& s, float* px, std::uint32_t* ids)
{
    const int n = buildRun<true>(g, r);
    compositeAvx2<kId>(r.pix.data(), r.fx.data(), r.ub.data(), r.vb.data(), n, s, px, ids);
    return n;
}
#endif

/// The widest version the CPU runs; the environment's CUBIST_SIMD=sse2 or scalar asks for a
/// narrower one (the tests compare their bits).
StrokeFn strokeFunction(bool withId)
{
    const char* env = std::getenv("CUBIST_SIMD");
    const std::string want = env ? env : "";
    if (want == "scalar") return withId ? strokeScalar<true> : strokeScalar<false>;
#if defined(__SSE2__)
    static const bool avx2 = [] {
        __builtin_cpu_init();
        return __builtin_cpu_supports("avx2") != 0;
    }();
    if (avx2 && want != "sse2") return withId ? strokeAvx2<true> : strokeAvx2<false>;
    return withId ? strokeSse2<true> : strokeSse2<false>;
#else
    return withId ? strokeScalar<true> : strokeScalar<false>;
#endif
}

} // namespace

struct Rasteriser::Impl {
    int W = 0, H = 0, tilesX = 0, tilesY = 0, tile = kTile;
    void setTile(int t)
    {
        tile = t;
        tilesX = (W + t - 1) / t;
        tilesY = (H + t - 1) / t;
    }
    std::vector<float> rgba;         // premultiplied, when the output has an id channel
    float* px = nullptr;             // premultiplied R, G, B, A: rgba, or the output image itself
    float bg[4] = {0, 0, 0, 0};      // the premultiplied background
    // sprites: per-tile lists of sprite indices in list order (binStart: nT + 1 offsets into
    // binItems), binned in parallel by fixed chunks of the list
    std::vector<std::uint32_t> binItems;
    std::vector<std::size_t> binStart, chunkCursor;
    std::vector<std::array<std::int16_t, 4>> spriteTiles; // tx0, tx1, ty0, ty1 (tx0 > tx1: none)
    std::vector<std::uint16_t> spritePair;                 // index into the layer's (mask, mod) pairs
    std::vector<std::vector<std::pair<int, int>>> chunkPairs; // per chunk of sprites: its pairs, first seen first
    std::vector<std::vector<std::uint16_t>> chunkPairIndex;   // per chunk: its pairs' indices in the layer
    std::vector<std::uint32_t> ids;
    std::vector<std::vector<std::uint32_t>> bins;
    std::vector<std::vector<std::uint32_t>> gridBins; // cells by grid bin
    std::vector<std::int64_t> tileTests; // per tile: cells' distance tests, sprites' pixels
    std::vector<Seg> segs;

    template <class F>
    void forTiles(F&& f)
    {
        tbb::parallel_for(tbb::blocked_range<int>(0, tilesX * tilesY, 1), [&](const tbb::blocked_range<int>& r) {
            for (int i = r.begin(); i != r.end(); ++i) {
                const int tx = i % tilesX, ty = i / tilesX;
                f(i, tx * tile, ty * tile, std::min(W, (tx + 1) * tile), std::min(H, (ty + 1) * tile));
            }
        });
    }

    void clearBins()
    {
        bins.resize(std::size_t(tilesX) * tilesY);
        for (auto& b : bins) b.clear();
    }
    /// Adds item i to the tiles its pixel bounding box [x0, x1) x [y0, y1) meets.
    void bin(std::uint32_t i, double x0, double y0, double x1, double y1)
    {
        if (!(x1 > 0 && y1 > 0 && x0 < W && y0 < H)) return;
        const int a = std::max(0, pxFloor(x0) / tile), b = std::min(tilesX - 1, pxCeil(x1) / tile);
        const int c = std::max(0, pxFloor(y0) / tile), d = std::min(tilesY - 1, pxCeil(y1) / tile);
        for (int ty = c; ty <= d; ++ty)
            for (int tx = a; tx <= b; ++tx) bins[std::size_t(ty) * tilesX + tx].push_back(i);
    }

    inline void over(int x, int y, const float* c, float a, std::uint32_t id, bool withId)
    {
        float* d = &px[(std::size_t(y) * W + x) * 4];
        const float k = 1 - a;
        d[0] = c[0] * a + d[0] * k;
        d[1] = c[1] * a + d[1] * k;
        d[2] = c[2] * a + d[2] * k;
        d[3] = a + d[3] * k;
        if (withId && a >= 0.5f) ids[std::size_t(y) * W + x] = id;
    }

    const Texture* tex(const DrawList& d, int i, int channels, const char* what)
    {
        if (i < 0) return nullptr;
        if (i >= int(d.textures.size()) || !d.textures[i])
            throw ValueError(std::string(what) + " names texture " + std::to_string(i) + " but the draw list has " +
                             std::to_string(d.textures.size()));
        const Texture* t = d.textures[i].get();
        if (t->width <= 0 || t->height <= 0 || t->channels < channels ||
            t->data.size() < std::size_t(t->width) * t->height * t->channels)
            throw ValueError(std::string(what) + ": texture " + t->name + " is empty or has too few channels");
        return t;
    }

    void image(const DrawList& d, const ImageLayer& l, bool withId)
    {
        const Texture* t = tex(d, l.texture, 3, "image layer");
        if (!t) return;
        forTiles([&](int, int x0, int y0, int x1, int y1) {
            float c[3];
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    sample<false>(*t, (x + 0.5) * t->width / W, (y + 0.5) * t->height / H, c);
                    over(x, y, c, l.opacity, 0, withId);
                }
        });
    }

    void pixels(const PixelLayer& l, bool withId)
    {
        const std::size_t n = std::size_t(W) * H;
        if (l.colour.size() != n || (!l.opacity.empty() && l.opacity.size() != n) || (!l.id.empty() && l.id.size() != n))
            throw ValueError("pixel layer of " + std::to_string(l.colour.size()) + " colours, " +
                             std::to_string(l.opacity.size()) + " opacities and " + std::to_string(l.id.size()) +
                             " ids for a " + std::to_string(W) + "x" + std::to_string(H) + " frame (expected " +
                             std::to_string(n) + " of each, or none of the last two)");
        forTiles([&](int, int x0, int y0, int x1, int y1) {
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    const std::size_t i = std::size_t(y) * W + x;
                    over(x, y, l.colour[i].data(), l.opacity.empty() ? 1.0f : l.opacity[i], l.id.empty() ? 0 : l.id[i], withId);
                }
        });
    }

    void polygons(const DrawList& d, const PolygonLayer& l, bool withId)
    {
        clearBins();
        std::vector<const Texture*> texs(l.polygons.size()), texs2(l.polygons.size()), mods(l.polygons.size());
        std::vector<std::array<double, 4>> boxes(l.polygons.size()); // x0, y0, x1, y1 of the vertices
        for (std::uint32_t i = 0; i < l.polygons.size(); ++i) {
            const auto& p = l.polygons[i];
            texs[i] = tex(d, p.texture, 3, "polygon");
            texs2[i] = p.texture >= 0 && p.mix > 0 ? tex(d, p.texture2, 3, "polygon second texture") : nullptr;
            mods[i] = tex(d, p.modulate.texture, 1, "polygon modulation");
            if (p.vertices.empty()) continue;
            auto& b = boxes[i];
            b = {1e300, 1e300, -1e300, -1e300};
            for (const auto& v : p.vertices) {
                b[0] = std::min(b[0], v[0]);
                b[1] = std::min(b[1], v[1]);
                b[2] = std::max(b[2], v[0]);
                b[3] = std::max(b[3], v[1]);
            }
            bin(i, b[0] - 1, b[1] - 1, b[2] + 1, b[3] + 1);
        }
        forTiles([&](int tile, int tx0, int ty0, int tx1, int ty1) {
            for (std::uint32_t i : bins[tile]) {
                const Polygon& p = l.polygons[i];
                const double bx0 = boxes[i][0], by0 = boxes[i][1], bx1 = boxes[i][2], by1 = boxes[i][3];
                // pixel centres x + 0.5 in [bx0 - 1, bx1 + 1]: a margin for vertices rounded
                // differently from the half-planes, which decide
                const int xa = std::max(tx0, pxFloor(bx0 - 1)), xb = std::min(tx1, pxCeil(bx1 + 1));
                const int ya = std::max(ty0, pxFloor(by0 - 1)), yb = std::min(ty1, pxCeil(by1 + 1));
                const auto& M = p.texel;
                const auto& N = p.modTexel;
                const Texture* t = texs[i];
                const Texture* t2 = texs2[i];
                const float mix = p.mix;
                const Texture* m = mods[i];
                float c[3];
                for (int y = ya; y < yb; ++y) {
                    const double py = y + 0.5;
                    // The row's span from the planes that are not nearly horizontal; pixels
                    // more than a pixel inside every such plane pass it for certain, so only
                    // the span's ends (and nearly horizontal planes) are tested exactly.
                    double lo = -1e300, hi = 1e300;
                    bool weak = false;
                    for (const auto& h : p.planes) {
                        if (std::abs(h.a) < 1e-3) {
                            weak = true;
                            continue;
                        }
                        const double edge = -(h.b * py + h.c) / h.a;
                        if (h.a > 0) lo = std::max(lo, edge);
                        else hi = std::min(hi, edge);
                    }
                    if (lo > hi + 2) continue;
                    const int xs = std::max(xa, pxFloor(std::max(-1e9, lo) - 0.5) - 1);
                    const int xe = std::min(xb, pxCeil(std::min(1e9, hi) - 0.5) + 2);
                    const double innerLo = lo + 1, innerHi = hi - 1;
                    for (int x = xs; x < xe; ++x) {
                        const double px = x + 0.5;
                        const bool inner = px > innerLo && px < innerHi;
                        bool in = true;
                        if (!inner || weak)
                            for (const auto& h : p.planes) {
                                if (inner && std::abs(h.a) >= 1e-3) continue;
                                if (!h.contains(px, py)) {
                                    in = false;
                                    break;
                                }
                            }
                        if (!in) continue;
                        if (t) {
                            const double u = M[0] * px + M[1] * py + M[2], v = M[3] * px + M[4] * py + M[5];
                            sample<false>(*t, u, v, c);
                            if (t2) {
                                float c2[3];
                                sample<false>(*t2, u, v, c2);
                                for (int k = 0; k < 3; ++k) c[k] += mix * (c2[k] - c[k]);
                            }
                            if (p.saturation != 1) {
                                const Rgb s = saturate({c[0], c[1], c[2]}, p.saturation);
                                c[0] = s[0];
                                c[1] = s[1];
                                c[2] = s[2];
                            }
                            for (int k = 0; k < 3; ++k) c[k] *= p.colour[k];
                        } else {
                            c[0] = p.colour[0];
                            c[1] = p.colour[1];
                            c[2] = p.colour[2];
                        }
                        if (m) {
                            const float f = modulation(m, p.modulate.strength, N[0] * px + N[1] * py + N[2],
                                                       N[3] * px + N[4] * py + N[5]);
                            for (float& v : c) v *= f;
                        }
                        over(x, y, c, p.opacity, p.id, withId);
                    }
                }
            }
        });
    }

    /// A mask and its modulation texture resampled onto the mask's texels as one 2-channel
    /// texture (coverage, modulation), so a stroke pixel costs one bilinear fetch, with a chain
    /// of 2x2 box-filtered levels (mipmaps) so that small strokes read a small, prefiltered copy
    /// (less aliasing, and it stays in cache). Each level has a one-texel border copying its
    /// edge, so sampling needs no clamps. Kept between frames; an entry holds its textures, so
    /// their addresses cannot be reused meanwhile.
    struct Level {
        int W = 1, H = 1;
        std::vector<float> data; // (W + 2) x (H + 2) texels of (coverage, modulation)
    };
    struct Combined {
        TexturePtr mask, mod;
        std::vector<Level> levels;
    };
    std::deque<Combined> combined; // deque: entries stay put while a layer is drawn

    static Level bordered(int W, int H, const std::vector<float>& plain) // plain: W x H x 2
    {
        Level l;
        l.W = W;
        l.H = H;
        l.data.resize(std::size_t(W + 2) * (H + 2) * 2);
        for (int pj = 0; pj < H + 2; ++pj)
            for (int pi = 0; pi < W + 2; ++pi) {
                const int i = std::clamp(pi - 1, 0, W - 1), j = std::clamp(pj - 1, 0, H - 1);
                for (int k = 0; k < 2; ++k)
                    l.data[(std::size_t(pj) * (W + 2) + pi) * 2 + k] = plain[(std::size_t(j) * W + i) * 2 + k];
            }
        return l;
    }

    const Combined& combine(const DrawList& d, int maskIdx, int modIdx)
    {
        const TexturePtr mask = maskIdx >= 0 ? d.textures[maskIdx] : nullptr;
        const TexturePtr mod = modIdx >= 0 ? d.textures[modIdx] : nullptr;
        for (const auto& c : combined)
            if (c.mask == mask && c.mod == mod) return c;
        Combined c;
        c.mask = mask;
        c.mod = mod;
        int W = mask ? mask->width : 1, H = mask ? mask->height : 1;
        std::vector<float> plain(std::size_t(W) * H * 2);
        for (int j = 0; j < H; ++j)
            for (int i = 0; i < W; ++i) {
                float* o = &plain[(std::size_t(j) * W + i) * 2];
                o[0] = mask ? mask->data[(std::size_t(j) * W + i) * mask->channels] : 1.0f;
                o[1] = 1.0f;
                if (mod) sample<false>(*mod, (i + 0.5) / W * mod->width, (j + 0.5) / H * mod->height, &o[1]);
            }
        c.levels.push_back(bordered(W, H, plain));
        while (W > 1 || H > 1) {
            const int w2 = std::max(1, W / 2), h2 = std::max(1, H / 2);
            std::vector<float> next(std::size_t(w2) * h2 * 2, 0.0f);
            for (int j = 0; j < h2; ++j)
                for (int i = 0; i < w2; ++i)
                    for (int k = 0; k < 2; ++k) {
                        float sum = 0;
                        int n = 0;
                        for (int dj = 0; dj < 2; ++dj)
                            for (int di = 0; di < 2; ++di) {
                                const int x = std::min(W - 1, 2 * i + di), y = std::min(H - 1, 2 * j + dj);
                                sum += plain[(std::size_t(y) * W + x) * 2 + k];
                                ++n;
                            }
                        next[(std::size_t(j) * w2 + i) * 2 + k] = sum / n;
                    }
            plain.swap(next);
            W = w2;
            H = h2;
            c.levels.push_back(bordered(W, H, plain));
        }
        combined.push_back(std::move(c));
        return combined.back();
    }

    /// The premultiplied background over pixels [x0, x1) x [y0, y1).
    void fillRect(int x0, int y0, int x1, int y1)
    {
        for (int y = y0; y < y1; ++y) {
            float* p = &px[(std::size_t(y) * W + x0) * 4];
            for (int x = x0; x < x1; ++x, p += 4) {
                p[0] = bg[0];
                p[1] = bg[1];
                p[2] = bg[2];
                p[3] = bg[3];
            }
        }
    }

    /// |(x, y)| as std::hypot gives it for floats (glibc: the double sum's square root,
    /// rounded), without the call.
    static inline float length(float x, float y) { return float(std::sqrt(double(x) * x + double(y) * y)); }

    /// `fill`: the layer is the list's first, and fills each tile with the background before
    /// drawing into it (one pass over the frame instead of two).
    void sprites(const DrawList& d, const SpriteLayer& l, bool withId, RasterStats* stats, bool fill)
    {
        setTile(kTile); // the binning below divides by the constant
        const int nT = tilesX * tilesY;
        tileTests.assign(std::size_t(nT), 0);
        if (combined.size() > 64) combined.clear();
        const std::size_t n = l.sprites.size();
        std::vector<char> checked(d.textures.size(), 0);
        auto use = [&](int t, const char* what) {
            if (t < 0) return;
            if (t >= int(checked.size()) || !checked[t]) {
                tex(d, t, 1, what); // throws for a bad index
                checked[t] = 1;
            }
        };
        // Bin in parallel by fixed chunks of the list (not by thread): count each chunk's
        // sprites per tile, lay the tiles' lists out chunk after chunk, then scatter, so that
        // each tile's list is in list order whatever the threads. The count also lists each
        // chunk's (mask, modulation) pairs in the order they first appear, and numbers each
        // sprite's pair within its chunk (spritePair); the scatter renumbers it in the layer.
        constexpr std::size_t kChunk = 4096; // chunk-local pair numbers fit 16 bits
        const std::size_t nChunks = (n + kChunk - 1) / kChunk;
        spriteTiles.resize(n);
        spritePair.resize(n);
        chunkCursor.assign(nChunks * nT, 0);
        if (chunkPairs.size() < nChunks) chunkPairs.resize(nChunks);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nChunks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t c = r.begin(); c != r.end(); ++c) {
                std::size_t* count = &chunkCursor[c * nT];
                auto& keys = chunkPairs[c];
                keys.clear();
                std::pair<int, int> last{-2, -2};
                std::uint16_t lastK = 0;
                for (std::size_t i = c * kChunk, e = std::min(n, i + kChunk); i < e; ++i) {
                    const Sprite& s = l.sprites[i];
                    const std::pair<int, int> key{s.mask, s.modulate.texture};
                    if (key != last) {
                        std::size_t k = 0;
                        while (k < keys.size() && keys[k] != key) ++k;
                        if (k == keys.size()) keys.push_back(key);
                        last = key;
                        lastK = std::uint16_t(k);
                    }
                    spritePair[i] = lastK;
                    const float ex = std::abs(s.ux) + std::abs(s.vx), ey = std::abs(s.uy) + std::abs(s.vy);
                    // the tiles the pixel box [x0, x1) x [y0, y1) meets, as bin() finds them
                    const double x0 = s.cx - ex, y0 = s.cy - ey, x1 = s.cx + ex, y1 = s.cy + ey;
                    auto& t = spriteTiles[i];
                    if (!(x1 > 0 && y1 > 0 && x0 < W && y0 < H)) {
                        t = {1, 0, 1, 0};
                        continue;
                    }
                    // (by the constant kTile: a shift, where a division by `tile` is four idivs a sprite)
                    t = {std::int16_t(std::max(0, pxFloor(x0) / kTile)), std::int16_t(std::min(tilesX - 1, pxCeil(x1) / kTile)),
                         std::int16_t(std::max(0, pxFloor(y0) / kTile)), std::int16_t(std::min(tilesY - 1, pxCeil(y1) / kTile))};
                    for (int ty = t[2]; ty <= t[3]; ++ty)
                        for (int tx = t[0]; tx <= t[1]; ++tx) ++count[std::size_t(ty) * tilesX + tx];
                }
            }
        });
        // The layer's pairs in the order they first appear in the list: each texture checked
        // once, in list order (so the first bad index is the one reported), and each pair
        // combined once. Strokes mostly share their pair.
        std::vector<std::pair<int, int>> pairs;
        std::vector<const Combined*> pairComb;
        chunkPairIndex.resize(nChunks);
        for (std::size_t c = 0; c < nChunks; ++c) {
            chunkPairIndex[c].clear();
            for (const auto& key : chunkPairs[c]) {
                use(key.first, "sprite mask");
                use(key.second, "sprite modulation");
                std::size_t k = 0;
                while (k < pairs.size() && pairs[k] != key) ++k;
                if (k == pairs.size()) {
                    if (k > 65535) throw ValueError("sprite layer with more than 65536 (mask, modulation) pairs");
                    pairs.push_back(key);
                    pairComb.push_back(&combine(d, key.first, key.second));
                }
                chunkPairIndex[c].push_back(std::uint16_t(k));
            }
        }
        binStart.resize(std::size_t(nT) + 1);
        std::size_t total = 0;
        for (int t = 0; t < nT; ++t) {
            binStart[t] = total;
            for (std::size_t c = 0; c < nChunks; ++c) {
                const std::size_t k = chunkCursor[c * nT + t];
                chunkCursor[c * nT + t] = total;
                total += k;
            }
        }
        binStart[nT] = total;
        binItems.resize(total);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nChunks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t c = r.begin(); c != r.end(); ++c) {
                std::size_t* cursor = &chunkCursor[c * nT];
                const std::uint16_t* layerPair = chunkPairIndex[c].data();
                for (std::size_t i = c * kChunk, e = std::min(n, i + kChunk); i < e; ++i) {
                    spritePair[i] = layerPair[spritePair[i]];
                    const auto& t = spriteTiles[i];
                    for (int ty = t[2]; ty <= t[3]; ++ty)
                        for (int tx = t[0]; tx <= t[1]; ++tx) binItems[cursor[std::size_t(ty) * tilesX + tx]++] = std::uint32_t(i);
                }
            }
        });
        if (std::size_t(W) * H > std::size_t(1) << 28) // the runs' byte offsets are 32-bit
            throw ValueError("sprite layer on a frame of " + std::to_string(W) + "x" + std::to_string(H) +
                             " pixels (at most 2^28 pixels)");
        const StrokeFn stroke = strokeFunction(withId);
        const std::size_t tilePixels = std::size_t(tile) * tile;
        forTiles([&](int tile, int tx0, int ty0, int tx1, int ty1) {
            if (fill) fillRect(tx0, ty0, tx1, ty1);
            thread_local Run run;
            run.reserve(tilePixels);
            std::int64_t composites = 0;
            const std::uint32_t* items = binItems.data() + binStart[tile];
            const std::size_t count = binStart[tile + 1] - binStart[tile];
            for (std::size_t k = 0; k < count; ++k) {
                // the list's sprites are scattered over the frame: fetch a few ahead
                constexpr std::size_t kAhead = 4;
                if (k + kAhead < count) {
                    const char* p = reinterpret_cast<const char*>(&l.sprites[items[k + kAhead]]);
                    __builtin_prefetch(p);
                    __builtin_prefetch(p + sizeof(Sprite) - 1);
                }
                const std::uint32_t i = items[k];
                const Sprite& s = l.sprites[i];
                const float det = s.ux * s.vy - s.vx * s.uy;
                if (!(std::abs(det) > 1e-12f)) continue;
                // (p - c) = a u + b v  =>  [a b] = inverse([u v]) (p - c)
                const float i00 = s.vy / det, i01 = -s.vx / det, i10 = -s.uy / det, i11 = s.ux / det;
                const float ey = std::abs(s.uy) + std::abs(s.vy);
                const int ya = std::max(ty0, pxFloor(s.cy - ey)), yb = std::min(ty1, pxCeil(s.cy + ey));
                // the level whose texels are about one pixel along the stroke's shorter side
                const Combined& cb = *pairComb[spritePair[i]];
                const float lu = length(s.ux, s.uy), lv = length(s.vx, s.vy);
                float ratio = std::min(cb.levels[0].W / (2 * lu + 1e-6f), cb.levels[0].H / (2 * lv + 1e-6f));
                std::size_t li = 0;
                while (ratio >= 2 && li + 1 < cb.levels.size()) {
                    ratio *= 0.5f;
                    ++li;
                }
                const Level& lev = cb.levels[li];
                const float* tx = lev.data.data();
                const int PW = lev.W + 2;
                const float su = 0.5f * lev.W, sv = 0.5f * lev.H;
                const float strength = s.modulate.texture >= 0 ? s.modulate.strength : 0.0f;
                const float base = 1 - strength; // the modulation factor is base + strength * m
                const float opacity = s.opacity, cr = s.colour[0], cg = s.colour[1], cbl = s.colour[2];
                const float r00 = i00 != 0 ? 1 / i00 : 0, r10 = i10 != 0 ? 1 / i10 : 0;
                // texel coordinates in the bordered texture are linear in x along a row
                const float dU = i00 * su, dV = i10 * sv;
                const StrokeRows rows{s.cx, s.cy, i00, i01, i10, i11, r00, r10, su, sv, dU, dV, ya, yb, tx0, tx1, std::uint32_t(W)};
                const Shade sh{tx, PW, dU, dV, opacity, base, strength, cr, cg, cbl, s.id};
                const int np = stroke(rows, run, sh, px, withId ? ids.data() : nullptr);
                composites += np;
            }
            tileTests[tile] = composites;
        });
        if (stats)
            for (auto t : tileTests) stats->composites += t;
    }

    void lines(const LineLayer& l, bool withId)
    {
        clearBins();
        for (std::uint32_t i = 0; i < l.lines.size(); ++i) {
            const Line& s = l.lines[i];
            const float h = s.width / 2;
            bin(i, std::min(s.x0, s.x1) - h - 1, std::min(s.y0, s.y1) - h - 1, std::max(s.x0, s.x1) + h + 1,
                std::max(s.y0, s.y1) + h + 1);
        }
        forTiles([&](int tile, int tx0, int ty0, int tx1, int ty1) {
            for (std::uint32_t i : bins[tile]) {
                const Line& s = l.lines[i];
                const double h = s.width / 2.0;
                double dx = double(s.x1) - s.x0, dy = double(s.y1) - s.y0;
                const double len = std::hypot(dx, dy);
                if (len > 0) {
                    dx /= len;
                    dy /= len;
                } else {
                    dx = 1;
                    dy = 0;
                }
                const int xa = std::max(tx0, pxFloor(std::min(s.x0, s.x1) - h - 1));
                const int xb = std::min(tx1, pxCeil(std::max(s.x0, s.x1) + h + 1));
                const int ya = std::max(ty0, pxFloor(std::min(s.y0, s.y1) - h - 1));
                const int yb = std::min(ty1, pxCeil(std::max(s.y0, s.y1) + h + 1));
                for (int y = ya; y < yb; ++y)
                    for (int x = xa; x < xb; ++x) {
                        const double px = x + 0.5 - s.x0, py = y + 0.5 - s.y0;
                        const double along = px * dx + py * dy, across = -px * dy + py * dx;
                        if (along < -h || along > len + h || across < -h || across >= h) continue;
                        over(x, y, s.colour.data(), s.opacity, 0, false);
                    }
                (void)withId;
            }
        });
    }

    void cells(const DrawList& d, const CellLayer& l, bool withId, RasterStats* stats)
    {
        const auto& cs = l.cells;
        if (cs.empty()) return;
        setTile(kCellTile);
        struct Restore {
            Impl& m;
            ~Restore() { m.setTile(kTile); }
        } restore{*this};
        const Texture* mod = tex(d, l.modulate.texture, 1, "cell modulation");
        const double R = l.radius > 0 ? l.radius : std::numeric_limits<double>::infinity();
        const double R2 = l.radius > 0 ? l.radius * l.radius : std::numeric_limits<double>::infinity();
        // A grid of the cells' bounding boxes, one bin per tile, searched outwards per tile.
        gridBins.resize(std::size_t(tilesX) * tilesY);
        for (auto& b : gridBins) b.clear();
        for (std::uint32_t i = 0; i < cs.size(); ++i) {
            const Cell& c = cs[i];
            const double x0 = std::min(c.ax, c.bx), x1 = std::max(c.ax, c.bx), y0 = std::min(c.ay, c.by), y1 = std::max(c.ay, c.by);
            const int a = std::clamp(pxFloor(x0 / tile), 0, tilesX - 1), b = std::clamp(pxFloor(x1 / tile), 0, tilesX - 1);
            const int e = std::clamp(pxFloor(y0 / tile), 0, tilesY - 1), f = std::clamp(pxFloor(y1 / tile), 0, tilesY - 1);
            for (int ty = e; ty <= f; ++ty)
                for (int tx = a; tx <= b; ++tx) gridBins[std::size_t(ty) * tilesX + tx].push_back(i);
        }
        segs.resize(cs.size());
        for (std::size_t i = 0; i < cs.size(); ++i) segs[i] = prep(cs[i]);
        tileTests.assign(std::size_t(tilesX) * tilesY, 0);
        const double maxRing = std::max(tilesX, tilesY) + 1;
        forTiles([&](int tile, int x0, int y0, int x1, int y1) {
            const int tx = tile % tilesX, ty = tile / tilesX;
            // pixel centres of the tile
            // the tile's pixel centres lie within rt of its centre (tcx, tcy)
            const double tcx = 0.5 * (x0 + x1), tcy = 0.5 * (y0 + y1);
            const double rt = std::hypot(0.5 * (x1 - x0 - 1), 0.5 * (y1 - y0 - 1));
            std::vector<std::uint32_t> seen, cand;
            double bound = R; // no candidate farther than this can win any pixel of the tile
            for (int k = 0; k <= maxRing; ++k) {
                // every bin of ring k lies at least (k - 1) tiles away... a cell not yet seen has
                // all of its points in rings >= k, so at least (k - 1) * tile from the tile
                if ((k - 1) * double(tile) > bound) break;
                for (int by = ty - k; by <= ty + k; ++by) {
                    if (by < 0 || by >= tilesY) continue;
                    const bool edgeRow = by == ty - k || by == ty + k;
                    for (int bx = tx - k; bx <= tx + k; bx += (edgeRow ? 1 : 2 * k)) {
                        if (bx >= 0 && bx < tilesX)
                            for (std::uint32_t i : gridBins[std::size_t(by) * tilesX + bx]) {
                                seen.push_back(i);
                                bound = std::min(bound, (pointSegD(cs[i], tcx, tcy) + rt) * (1 + 1e-5) + 1e-3);
                            }
                        if (k == 0) break;
                    }
                }
            }
            std::sort(seen.begin(), seen.end());
            seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
            for (std::uint32_t i : seen)
                if (pointSegD(cs[i], tcx, tcy) - rt <= bound) cand.push_back(i);
            // Refine per 8 x 8 block: with the block's centre c and the half-diagonal r of its
            // pixel centres, a cell is at most d(c) + r and at least d(c) - r from any of them.
            std::int64_t tests = 0;
            std::vector<std::uint32_t> blk;
            std::vector<double> dc;
            for (int by0 = y0; by0 < y1; by0 += 8)
                for (int bx0 = x0; bx0 < x1; bx0 += 8) {
                    const int bx1 = std::min(x1, bx0 + 8), by1 = std::min(y1, by0 + 8);
                    const double cx = 0.5 * (bx0 + bx1), cy = 0.5 * (by0 + by1);
                    const double r = std::hypot(0.5 * (bx1 - bx0 - 1), 0.5 * (by1 - by0 - 1));
                    dc.resize(cand.size());
                    double ub = R;
                    for (std::size_t k = 0; k < cand.size(); ++k) {
                        dc[k] = pointSegD(cs[cand[k]], cx, cy);
                        ub = std::min(ub, dc[k] + r);
                    }
                    const double keep = ub * (1 + 1e-5) + 1e-3;
                    blk.clear();
                    for (std::size_t k = 0; k < cand.size(); ++k)
                        if (dc[k] - r <= keep) blk.push_back(cand[k]);
                    const std::size_t nb = blk.size();
                    for (int y = by0; y < by1; ++y)
                        for (int x = bx0; x < bx1; ++x) {
                            const double px = x + 0.5, py = y + 0.5;
                            double best = R2;
                            int bi = -1;
                            for (std::size_t k = 0; k < nb; ++k) {
                                const double d2 = segDist2(segs[blk[k]], px, py);
                                if (d2 < best || (d2 == best && bi < 0 && d2 <= R2)) {
                                    best = d2;
                                    bi = int(blk[k]);
                                }
                            }
                            tests += std::int64_t(nb);
                            if (bi < 0) continue;
                            const Cell& c = cs[bi];
                            float col[3] = {c.colour[0], c.colour[1], c.colour[2]};
                            if (mod) {
                                const double mx = (px - 0.5 * (c.ax + c.bx)) * l.modScale + mod->width / 2.0;
                                const double my = (py - 0.5 * (c.ay + c.by)) * l.modScale + mod->height / 2.0;
                                const float f = modulation(mod, l.modulate.strength, mx, my);
                                for (float& v : col) v *= f;
                            }
                            over(x, y, col, 1.0f, c.id, withId);
                        }
                }
            tileTests[tile] = tests;
        });
        if (stats)
            for (auto t : tileTests) stats->tests += t;
    }
};

Rasteriser::Rasteriser() : mImpl(std::make_unique<Impl>()) {}
Rasteriser::~Rasteriser() = default;

void Rasteriser::draw(const DrawList& d, Image& out, const RasterOptions& o, RasterStats* stats)
{
    if (d.width <= 0 || d.height <= 0)
        throw ValueError("draw list of " + std::to_string(d.width) + "x" + std::to_string(d.height) + " pixels (expected a positive size)");
    Impl& m = *mImpl;
    m.W = d.width;
    m.H = d.height;
    m.setTile(kTile);
    const std::size_t n = std::size_t(m.W) * m.H;
    std::vector<std::string> ch = {"R", "G", "B", "A"};
    if (o.idChannel) ch.push_back("id");
    if (out.width != m.W || out.height != m.H || out.channels != ch) out = Image(m.W, m.H, ch);
    // Without ids the output is R, G, B, A interleaved: composite into it, with no copy.
    if (o.idChannel) m.rgba.resize(n * 4);
    m.px = o.idChannel ? m.rgba.data() : out.data.data();
    const float a = d.backgroundAlpha;
    m.bg[0] = d.background[0] * a;
    m.bg[1] = d.background[1] * a;
    m.bg[2] = d.background[2] * a;
    m.bg[3] = a;
    // A first sprite layer fills each tile with the background as it draws it; else fill now.
    const bool fillInSprites = !d.layers.empty() && std::holds_alternative<SpriteLayer>(d.layers[0]);
    if (!fillInSprites)
        tbb::parallel_for(tbb::blocked_range<int>(0, m.H, 16),
                          [&](const tbb::blocked_range<int>& r) { m.fillRect(0, r.begin(), m.W, r.end()); });
    if (o.idChannel) m.ids.assign(n, 0);
    if (stats) *stats = {};
    for (std::size_t k = 0; k < d.layers.size(); ++k)
        std::visit(
            [&](const auto& l) {
                using T = std::decay_t<decltype(l)>;
                if constexpr (std::is_same_v<T, ImageLayer>) m.image(d, l, o.idChannel);
                else if constexpr (std::is_same_v<T, PolygonLayer>) m.polygons(d, l, o.idChannel);
                else if constexpr (std::is_same_v<T, CellLayer>) m.cells(d, l, o.idChannel, stats);
                else if constexpr (std::is_same_v<T, SpriteLayer>) m.sprites(d, l, o.idChannel, stats, k == 0);
                else if constexpr (std::is_same_v<T, PixelLayer>) m.pixels(l, o.idChannel);
                else m.lines(l, o.idChannel);
            },
            d.layers[k]);
    if (!o.idChannel) return;
    const int nc = out.numChannels();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16384), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            for (int k = 0; k < 4; ++k) out.data[i * nc + k] = m.rgba[i * 4 + k];
            out.data[i * nc + 4] = float(m.ids[i]);
        }
    });
}

std::vector<int> nearestCellsBruteForce(const CellLayer& l, int W, int H)
{
    std::vector<int> out(std::size_t(W) * H, -1);
    const double R2 = l.radius > 0 ? l.radius * l.radius : std::numeric_limits<double>::infinity();
    std::vector<Seg> segs;
    for (const auto& c : l.cells) segs.push_back(prep(c));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double best = R2;
            int bi = -1;
            for (std::size_t i = 0; i < l.cells.size(); ++i) {
                const double d2 = segDist2(segs[i], x + 0.5, y + 0.5);
                if (d2 < best || (d2 == best && bi < 0 && d2 <= R2)) {
                    best = d2;
                    bi = int(i);
                }
            }
            out[std::size_t(y) * W + x] = bi;
        }
    return out;
}

} // namespace cubist::render
