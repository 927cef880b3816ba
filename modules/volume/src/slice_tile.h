#pragma once
// sliceCube's plane rows through OpenVDB leaves (slice.cpp, the one file that includes this).
// Per 16x16-pixel tile, a table of the buffers of every leaf its samples may read; a sample
// finds its leaf by index arithmetic, and one whose taps all lie in one leaf reads them at
// fixed offsets from one pointer. The taps and the float operations, in their order, are
// GridSampler's, so the results are the same bits; a sample whose taps clamp at the cube's
// edges is GridSampler's own.
#include "slice_sampler.h"

#include <cmath>
#include <type_traits>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace cubist::volume::detail {

template <typename GridT>
class TileSampler {
public:
    using V = typename GridT::ValueType;
    using L = Lanes<V>;
    using T = typename L::T;
    /// A tile whose samples may read more leaves than this is GridSampler's throughout.
    static constexpr int kMaxLeaves = 256;

    TileSampler(const GridT& g, int W, int H, int D) : mGrid(g, W, H, D), mN{W, H, D}, mEdge{W - 0.5, H - 0.5, D - 0.5} {}
    TileSampler(const TileSampler&) = delete;
    TileSampler& operator=(const TileSampler&) = delete;

    GridSampler<GridT>& sampler() { return mGrid; }

    enum class Tile { Outside, Table, TooLarge };

    /// Fills the table with the leaves that samples at points in [lo, hi] (index space: the
    /// bounding box of a tile's pixel centres, widened by a margin for the rounding of a row's
    /// steps) read, for any interpolation. Outside: no point of the box lies inside the cube
    /// (every pixel stays 0); TooLarge: more than kMaxLeaves leaves. row() only after Table.
    Tile begin(const Vec3& lo, const Vec3& hi)
    {
        int a[3], b[3];
        for (int k = 0; k < 3; ++k) {
            const double m = 1e-3 + 1e-12 * (std::abs(lo[k]) + std::abs(hi[k]));
            const int n = mN[k];
            if (hi[k] < -0.5 - m || lo[k] > n - 0.5 + m) return Tile::Outside;
            if (!(lo[k] <= hi[k])) return Tile::TooLarge; // NaN: GridSampler's inside() decides
            const double l = std::max(lo[k], -0.5) - m, h = std::min(hi[k], n - 0.5) + m;
            // Taps: nearest floor(p + 0.5); linear floor(p), + 1; cubic floor(p) - 1 .. + 2.
            a[k] = std::clamp(floorInt(l) - 1, 0, n - 1) >> 3;
            b[k] = std::clamp(floorInt(h) + 2, 0, n - 1) >> 3;
            mLo[k] = a[k] * 8;
            mHi[k] = std::min(b[k] * 8 + 7, n - 1);
        }
        const int nz = b[2] - a[2] + 1, ny = b[1] - a[1] + 1, nx = b[0] - a[0] + 1;
        if (nx * ny * nz > kMaxLeaves) return Tile::TooLarge;
        mSy = nz;
        mSx = ny * nz;
        mE0 = a[0] * mSx + a[1] * mSy + a[2];
        int e = 0;
        for (int x = a[0]; x <= b[0]; ++x)
            for (int y = a[1]; y <= b[1]; ++y)
                for (int z = a[2]; z <= b[2]; ++z, ++e) {
                    V value;
                    if (const V* d = mGrid.leafData(x, y, z, value)) {
                        mLeaf[e] = {d, 511u};
                    } else {
                        for (V& c : mCst[e]) c = value; // four taps along z read it as a leaf
                        mLeaf[e] = {mCst[e], 0u};
                    }
                }
        return Tile::Table;
    }

    /// Samples the pixels [i0, i1) x [j0, j1) (at most 16 x 16) of lattice g, of a tile that
    /// begin() prepared, into img's channels c0..; a row's points are pixelCenter(i0, j), then
    /// each the previous plus du, as sliceCube steps; pixels outside the cube are left. First
    /// every point's taps are located and their cache lines prefetched, the whole tile's, then
    /// the samples are computed: the misses of a tile overlap instead of stalling in turn.
    template <Interp M>
    void tile(const SliceGeometry& g, int i0, int i1, int j0, int j1, Image& img, int c0)
    {
        constexpr int kTile = 16;
        const int n = std::min(i1 - i0, kTile), rows = std::min(j1 - j0, kTile), nc = img.numChannels();
        auto out = [&](int j) { return &img.data[(std::size_t(j) * g.width + i0) * nc + c0]; };
        if constexpr (M == Interp::Nearest) {
            const V* src[kTile * kTile];
            for (int r = 0; r < rows; ++r) {
                const V** s = src + r * kTile;
                Vec3 p = g.pixelCenter(i0, j0 + r);
#if defined(__x86_64__)
                if (hasAvx2()) {
                    nearestAddresses(p, g.du, n, s);
                    continue;
                }
#endif
                for (int k = 0; k < n; ++k, p = p + g.du) {
                    s[k] = inside(p) ? &nearest(p) : nullptr;
                    __builtin_prefetch(s[k]);
                }
            }
            for (int r = 0; r < rows; ++r) {
                float* o = out(j0 + r);
                for (int k = 0; k < n; ++k, o += nc)
                    if (const V* v = src[r * kTile + k]) store(o, *v); // else stays 0
            }
        } else {
            for (int r = 0; r < rows; ++r) {
                Vec3 p = g.pixelCenter(i0, j0 + r);
                for (int k = 0; k < n; ++k, p = p + g.du)
                    if (inside(p)) prefetch<M>(p);
            }
            for (int r = 0; r < rows; ++r) {
                Vec3 p = g.pixelCenter(i0, j0 + r);
                float* o = out(j0 + r);
                for (int k = 0; k < n; ++k, p = p + g.du, o += nc) {
                    if (!inside(p)) continue; // stays 0
                    if constexpr (M == Interp::Linear) linear(p, o);
                    else cubic(p, o);
                }
            }
        }
    }

private:
    struct Leaf {
        const V* data; ///< the leaf's buffer, or mCst[e]
        unsigned mask; ///< 511 in a leaf; 0 where a constant stands in for one
    };
    GridSampler<GridT> mGrid;
    int mN[3];
    double mEdge[3]; ///< n - 0.5 per axis: a point inside lies in [-0.5, mEdge]
    int mLo[3] = {}, mHi[3] = {}; ///< the voxels the table covers, within the cube
    int mSx = 0, mSy = 0, mE0 = 0; ///< table index of leaf (lx, ly, lz): lx mSx + ly mSy + lz - mE0
    Leaf mLeaf[kMaxLeaves];
    V mCst[kMaxLeaves][4];

#if defined(__x86_64__)
    static bool hasAvx2()
    {
        static const bool yes = __builtin_cpu_supports("avx2");
        return yes;
    }

    /// nearest()'s addresses of n points p, p + du, ... (nullptr outside), prefetched, with
    /// the three axes in the lanes of one AVX2 register: the same double sums and
    /// comparisons, floor(p + 0.5) by rounding instead of by conversion and correction.
    __attribute__((target("avx2"))) void nearestAddresses(const Vec3& p0, const Vec3& du, int n, const V* src[]) const
    {
        __m256d p = _mm256_setr_pd(p0.x, p0.y, p0.z, 0.0);
        const __m256d d = _mm256_setr_pd(du.x, du.y, du.z, 0.0);
        const __m256d lo = _mm256_setr_pd(-0.5, -0.5, -0.5, -1.0);
        const __m256d hi = _mm256_setr_pd(mEdge[0], mEdge[1], mEdge[2], 1.0);
        const __m256d half = _mm256_set1_pd(0.5);
        const __m128i vlo = _mm_setr_epi32(mLo[0], mLo[1], mLo[2], 0), vhi = _mm_setr_epi32(mHi[0], mHi[1], mHi[2], 0);
        const __m128i stride = _mm_setr_epi32(mSx, mSy, 1, 0), shift = _mm_setr_epi32(6, 3, 0, 0);
        const __m128i seven = _mm_set1_epi32(7);
        for (int k = 0; k < n; ++k, p = _mm256_add_pd(p, d)) {
            const __m256d in = _mm256_and_pd(_mm256_cmp_pd(p, lo, _CMP_GE_OQ), _mm256_cmp_pd(p, hi, _CMP_LE_OQ));
            if (_mm256_movemask_pd(in) != 15) {
                src[k] = nullptr;
                continue;
            }
            __m128i c = _mm256_cvttpd_epi32(_mm256_floor_pd(_mm256_add_pd(p, half)));
            c = _mm_min_epi32(_mm_max_epi32(c, vlo), vhi);
            const __m128i e = _mm_mullo_epi32(_mm_srai_epi32(c, 3), stride);
            const __m128i o = _mm_sllv_epi32(_mm_and_si128(c, seven), shift);
            const __m128i h = _mm_hadd_epi32(e, o);
            const __m128i s = _mm_hadd_epi32(h, h); // (sum of e, sum of o, ...)
            src[k] = &at(_mm_cvtsi128_si32(s) - mE0, unsigned(_mm_extract_epi32(s, 1)));
            __builtin_prefetch(src[k]);
        }
    }
#endif

    bool inside(const Vec3& p) const
    {
        return p.x >= -0.5 && p.x <= mEdge[0] && p.y >= -0.5 && p.y <= mEdge[1] && p.z >= -0.5 && p.z <= mEdge[2];
    }

    /// Starts loading the lines of a sample's taps (for tricubic, the inner 2 x 2 columns':
    /// the outer ones are mostly a neighbour's inner ones).
    template <Interp M>
    void prefetch(const Vec3& p) const
    {
        constexpr int lo = M == Interp::Linear ? 0 : -1, hi = M == Interp::Linear ? 1 : 2;
        const int x = floorInt(p.x), y = floorInt(p.y), z = floorInt(p.z);
        if (!(within<lo, hi>(x, 0) && within<lo, hi>(y, 1) && within<lo, hi>(z, 2))) return;
        for (int j = 0; j <= 1; ++j)
            for (int i = 0; i <= 1; ++i) {
                __builtin_prefetch(&at(index(x + i, y + j, z + lo), offset(x + i, y + j, z + lo)));
                __builtin_prefetch(&at(index(x + i, y + j, z + hi), offset(x + i, y + j, z + hi)));
            }
    }

    static void store(float* out, const V& v)
    {
        if constexpr (std::is_same_v<V, float>) {
            out[0] = v;
        } else {
            out[0] = v[0];
            out[1] = v[1];
            out[2] = v[2];
        }
    }

    int index(int x, int y, int z) const { return (x >> 3) * mSx + (y >> 3) * mSy + (z >> 3) - mE0; }
    const V& at(int e, unsigned offset) const { return mLeaf[e].data[offset & mLeaf[e].mask]; }
    static unsigned offset(int x, int y, int z) { return unsigned(x & 7) << 6 | unsigned(y & 7) << 3 | unsigned(z & 7); }

    const V& nearest(const Vec3& p) const
    {
        // Clamped to the table's voxels: within the cube's, and wider than any sample's, so
        // the cube's clamp to-edge and no other.
        const int x = std::clamp(floorInt(p.x + 0.5), mLo[0], mHi[0]);
        const int y = std::clamp(floorInt(p.y + 0.5), mLo[1], mHi[1]);
        const int z = std::clamp(floorInt(p.z + 0.5), mLo[2], mHi[2]);
        return at(index(x, y, z), offset(x, y, z));
    }

    /// Whether taps c + lo .. c + hi all lie within the table's voxels on axis k: no clamp.
    template <int Lo, int Hi>
    bool within(int c, int k) const
    {
        const int room = mHi[k] - mLo[k] - (Hi - Lo);
        return room >= 0 && unsigned(c + Lo - mLo[k]) <= unsigned(room);
    }

    void linear(const Vec3& p, float* out)
    {
        const int x = floorInt(p.x), y = floorInt(p.y), z = floorInt(p.z);
        if (!(within<0, 1>(x, 0) && within<0, 1>(y, 1) && within<0, 1>(z, 2))) {
            store(out, mGrid.template sample<Interp::Linear>(p));
            return;
        }
        const float fx = float(p.x - x), fy = float(p.y - y), fz = float(p.z - z);
        T c000, c100, c010, c110, c001, c101, c011, c111;
        const int e = index(x, y, z);
        if (((x & 7) != 7) & ((y & 7) != 7) & ((z & 7) != 7) & (mLeaf[e].mask != 0)) {
            // All eight taps in one leaf.
            const V* q = mLeaf[e].data + offset(x, y, z);
            c000 = L::load(q[0]), c100 = L::load(q[64]), c010 = L::load(q[8]), c110 = L::load(q[72]);
            c001 = L::load(q[1]), c101 = L::load(q[65]), c011 = L::load(q[9]), c111 = L::load(q[73]);
        } else {
            const int ex = (((x + 1) >> 3) - (x >> 3)) * mSx, ey = (((y + 1) >> 3) - (y >> 3)) * mSy,
                      ez = ((z + 1) >> 3) - (z >> 3);
            const unsigned ox0 = unsigned(x & 7) << 6, ox1 = unsigned((x + 1) & 7) << 6;
            const unsigned oy0 = unsigned(y & 7) << 3, oy1 = unsigned((y + 1) & 7) << 3;
            const unsigned oz0 = unsigned(z & 7), oz1 = unsigned((z + 1) & 7);
            c000 = L::load(at(e, ox0 + oy0 + oz0)), c100 = L::load(at(e + ex, ox1 + oy0 + oz0));
            c010 = L::load(at(e + ey, ox0 + oy1 + oz0)), c110 = L::load(at(e + ex + ey, ox1 + oy1 + oz0));
            c001 = L::load(at(e + ez, ox0 + oy0 + oz1)), c101 = L::load(at(e + ex + ez, ox1 + oy0 + oz1));
            c011 = L::load(at(e + ey + ez, ox0 + oy1 + oz1)), c111 = L::load(at(e + ex + ey + ez, ox1 + oy1 + oz1));
        }
        // GridSampler::linear's operations, in its order.
        const T a = c000 + (c100 - c000) * fx, b = c010 + (c110 - c010) * fx;
        const T c = c001 + (c101 - c001) * fx, d = c011 + (c111 - c011) * fx;
        const T f0 = a + (b - a) * fy, f1 = c + (d - c) * fy;
        store(out, L::value(f0 + (f1 - f0) * fz));
    }

#if defined(__SSE2__)
    /// GridSampler::cubic's Quad sums: the four z taps of each (x, y) column as a Quad's
    /// lanes, the sums over x and y lane by lane, the sum over z last, in order.
    void cubic(const Vec3& p, float* out)
    {
        using Q = typename QuadOf<V>::type;
        const int x = floorInt(p.x), y = floorInt(p.y), z = floorInt(p.z);
        if (!(within<-1, 2>(x, 0) && within<-1, 2>(y, 1) && within<-1, 2>(z, 2))) {
            store(out, mGrid.template sample<Interp::Cubic>(p));
            return;
        }
        float wx[4], wy[4], wz[4];
        GridSampler<GridT>::catmullRom(float(p.x - x), wx);
        GridSampler<GridT>::catmullRom(float(p.y - y), wy);
        GridSampler<GridT>::catmullRom(float(p.z - z), wz);
        int ex[4], ey[4];
        unsigned oxy[4][4];
        for (int i = 0; i < 4; ++i) {
            ex[i] = ((x - 1 + i) >> 3) * mSx;
            ey[i] = ((y - 1 + i) >> 3) * mSy;
        }
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 4; ++i) oxy[j][i] = unsigned((x - 1 + i) & 7) << 6 | unsigned((y - 1 + j) & 7) << 3;
        const int z0 = (z - 1) >> 3, z3 = (z + 2) >> 3;
        V sum = V(0);
        if (z0 == z3) {
            // The four z taps are consecutive voxels of one leaf (or a constant's four copies).
            const unsigned oz = unsigned((z - 1) & 7);
            const int ez = z0 - mE0;
            Q plane = Q::zero();
            for (int j = 0; j < 4; ++j) {
                Q row = Q::zero();
                for (int i = 0; i < 4; ++i) row = row + Q::load(&at(ex[i] + ey[j] + ez, oxy[j][i] + oz)) * wx[i];
                plane = plane + row * wy[j];
            }
            V pk[4];
            plane.store(pk);
            for (int k = 0; k < 4; ++k) sum = sum + pk[k] * wz[k];
        } else {
            // The z taps straddle two leaves: voxels 4..7 of the first and 0..3 of the next as
            // two Quads, each lane summed as it would be in one; each tap taken from its own.
            Q plane0 = Q::zero(), plane1 = Q::zero();
            const int ez = z0 - mE0;
            for (int j = 0; j < 4; ++j) {
                Q row0 = Q::zero(), row1 = Q::zero();
                for (int i = 0; i < 4; ++i) {
                    const int e = ex[i] + ey[j] + ez;
                    row0 = row0 + Q::load(&at(e, oxy[j][i] + 4)) * wx[i];
                    row1 = row1 + Q::load(&at(e + 1, oxy[j][i])) * wx[i];
                }
                plane0 = plane0 + row0 * wy[j];
                plane1 = plane1 + row1 * wy[j];
            }
            V pk0[4], pk1[4];
            plane0.store(pk0);
            plane1.store(pk1);
            for (int k = 0; k < 4; ++k) {
                const int c = z - 1 + k;
                sum = sum + ((c >> 3) == z0 ? pk0[(c & 7) - 4] : pk1[c & 7]) * wz[k];
            }
        }
        store(out, sum);
    }
#else
    void cubic(const Vec3& p, float* out) { store(out, mGrid.template sample<Interp::Cubic>(p)); }
#endif
};

} // namespace cubist::volume::detail
