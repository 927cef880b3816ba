#pragma once
// sliceCube's plane rows through OpenVDB leaves (slice.cpp, the one file that includes this).
// Per 16x16-pixel tile, a table of the buffers of every leaf its samples may read (or, for
// CubeSlicer, one index of the whole cube's leaves); a sample finds its leaf by index
// arithmetic, and one whose taps all lie in one leaf reads them at fixed offsets from one
// pointer. The taps and the float operations, in their order, are GridSampler's, so the
// results are the same bits; a sample whose taps clamp at the cube's edges is GridSampler's own.
#include "slice_sampler.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <memory>
#include <tbb/enumerable_thread_specific.h>
#include <type_traits>
#include <vector>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace cubist::volume::detail {

/// Whether sliceCube takes its AVX2 paths: the CPU has AVX2 and the environment's CUBIST_SIMD
/// does not ask for "sse2" or "scalar" (the tests compare the paths' bits). Read per slice.
inline bool sliceAvx2()
{
#if defined(__x86_64__)
    const char* env = std::getenv("CUBIST_SIMD");
    if (env && (std::strcmp(env, "sse2") == 0 || std::strcmp(env, "scalar") == 0)) return false;
    static const bool yes = [] {
        __builtin_cpu_init();
        return __builtin_cpu_supports("avx2") != 0;
    }();
    return yes;
#else
    return false;
#endif
}

/// A table entry: a leaf's buffer, read at data[offset & mask]; where there is no leaf (a
/// tile, the background), a constant four times (four taps along z read it as a leaf), mask 0.
template <typename V>
struct LeafRef {
    const V* data;
    unsigned mask;
};

enum class TileKind { Outside, Table, TooLarge };

/// The leaves [a, b] (leaf coordinates, voxel >> 3, within the cube of sides n) that samples
/// at points in [lo, hi] (index space: the bounding box of some pixel centres, widened by a
/// margin for the rounding of a row's steps) read, for any interpolation. Outside: no point of
/// the box lies inside the cube; TooLarge: a NaN (GridSampler's inside() decides).
inline TileKind tileLeaves(const Vec3& lo, const Vec3& hi, const int n[3], int a[3], int b[3])
{
    for (int k = 0; k < 3; ++k) {
        const double m = 1e-3 + 1e-12 * (std::abs(lo[k]) + std::abs(hi[k]));
        if (hi[k] < -0.5 - m || lo[k] > n[k] - 0.5 + m) return TileKind::Outside;
        if (!(lo[k] <= hi[k])) return TileKind::TooLarge;
        const double l = std::max(lo[k], -0.5) - m, h = std::min(hi[k], n[k] - 0.5) + m;
        // Taps: nearest floor(p + 0.5); linear floor(p), + 1; cubic floor(p) - 1 .. + 2.
        a[k] = std::clamp(floorInt(l) - 1, 0, n[k] - 1) >> 3;
        b[k] = std::clamp(floorInt(h) + 2, 0, n[k] - 1) >> 3;
    }
    return TileKind::Table;
}

inline long leafCount(const int a[3], const int b[3])
{
    return long(b[0] - a[0] + 1) * long(b[1] - a[1] + 1) * long(b[2] - a[2] + 1);
}

/// The buffers of every leaf of a cube of sides n, for CubeSlicer: a tile finds its leaves
/// by index arithmetic instead of through the tree. Built once, in parallel; read-only after.
/// Entry of leaf (lx, ly, lz) (voxel >> 3): lx sx + ly sy + lz.
template <typename GridT>
class LeafIndex {
public:
    using V = typename GridT::ValueType;
    /// Cubes of more leaves (2^31 voxels and more) have no index: 64 MB of entries.
    static constexpr long kMaxEntries = 1L << 22;

    static bool fits(const int n[3])
    {
        return long((n[0] + 7) >> 3) * long((n[1] + 7) >> 3) * long((n[2] + 7) >> 3) <= kMaxEntries;
    }

    LeafIndex(const GridT& grid, const int n[3])
    {
        using LeafT = typename GridT::TreeType::LeafNodeType;
        const int bx = (n[0] + 7) >> 3, by = (n[1] + 7) >> 3, bz = (n[2] + 7) >> 3;
        sy = unsigned(bz);
        sx = sy * unsigned(by);
        mLeaf.reset(new LeafRef<V>[std::size_t(bx) * sx]());
        // The leaves first, from the tree's own list (no descent through the tree per entry);
        // then the places without one, each its tile's or the background's value.
        std::vector<const LeafT*> leaves;
        leaves.reserve(grid.tree().leafCount());
        grid.tree().getNodes(leaves);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size(), 1024), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                const openvdb::Coord o = leaves[k]->origin();
                const int x = o.x() >> 3, y = o.y() >> 3, z = o.z() >> 3;
                if (x < 0 || y < 0 || z < 0 || x >= bx || y >= by || z >= bz) continue;
                mLeaf[std::size_t(x) * sx + std::size_t(y) * sy + std::size_t(z)] = {leaves[k]->buffer().data(), 511u};
            }
        });
        tbb::parallel_for(tbb::blocked_range<int>(0, bx), [&](const tbb::blocked_range<int>& r) {
            GridSampler<GridT> s(grid, n[0], n[1], n[2]);
            auto& constants = mConstants.local();
            const V* last = nullptr; // runs of one constant (the background) share its four copies
            for (int x = r.begin(); x != r.end(); ++x)
                for (int y = 0; y < by; ++y)
                    for (int z = 0; z < bz; ++z) {
                        LeafRef<V>& e = mLeaf[std::size_t(x) * sx + std::size_t(y) * sy + std::size_t(z)];
                        if (e.data) continue; // a leaf's
                        V value;
                        if (const V* d = s.leafData(x, y, z, value)) {
                            e = {d, 511u};
                            continue;
                        }
                        if (!last || std::memcmp(last, &value, sizeof(V)) != 0) {
                            constants.push_back({value, value, value, value}); // a deque keeps its elements in place
                            last = constants.back().data();
                        }
                        e = {last, 0u};
                    }
        });
    }

    const LeafRef<V>* entries() const { return mLeaf.get(); }
    unsigned sx = 0, sy = 0;

private:
    std::unique_ptr<LeafRef<V>[]> mLeaf;
    tbb::enumerable_thread_specific<std::deque<std::array<V, 4>>> mConstants;
};

template <typename GridT>
class TileSampler {
public:
    using V = typename GridT::ValueType;
    using L = Lanes<V>;
    using T = typename L::T;
    /// A tile whose samples may read more leaves than this is GridSampler's throughout.
    static constexpr int kMaxLeaves = 256;

    /// `index`: the cube's (nullptr: each tile fills a table of its own); avx2: take the AVX2
    /// paths (sliceAvx2()).
    TileSampler(const GridT& g, int W, int H, int D, const LeafIndex<GridT>* index, bool avx2)
        : mGrid(g, W, H, D), mIndex(index), mAvx2(avx2), mN{W, H, D}, mEdge{W - 0.5, H - 0.5, D - 0.5}
    {
    }
    TileSampler(const TileSampler&) = delete;
    TileSampler& operator=(const TileSampler&) = delete;

    GridSampler<GridT>& sampler() { return mGrid; }

    enum class Tile { Outside, Table, TooLarge };

    /// Makes ready the table of the leaves that samples at points in [lo, hi] read
    /// (tileLeaves()): the cube's index where there is one, else the tile's own, filled here.
    /// Outside: every pixel stays 0; TooLarge: more than kMaxLeaves leaves. tile() only after Table.
    Tile begin(const Vec3& lo, const Vec3& hi)
    {
        int a[3], b[3];
        const TileKind kind = tileLeaves(lo, hi, mN, a, b);
        if (kind != TileKind::Table) return kind == TileKind::Outside ? Tile::Outside : Tile::TooLarge;
        if (leafCount(a, b) > kMaxLeaves) return Tile::TooLarge;
        for (int k = 0; k < 3; ++k) {
            mLo[k] = a[k] * 8;
            mHi[k] = std::min(b[k] * 8 + 7, mN[k] - 1);
        }
        if (mIndex) {
            mTab = mIndex->entries();
            mSx = mIndex->sx;
            mSy = mIndex->sy;
            mE0 = 0;
            // A tile's entries lie apart in the index: their misses overlap.
            for (int x = a[0]; x <= b[0]; ++x)
                for (int y = a[1]; y <= b[1]; ++y)
                    for (int z = a[2]; z <= b[2]; z += 4) __builtin_prefetch(&mTab[index(x * 8, y * 8, z * 8)]);
            return Tile::Table;
        }
        mSy = unsigned(b[2] - a[2] + 1);
        mSx = mSy * unsigned(b[1] - a[1] + 1);
        mE0 = unsigned(a[0]) * mSx + unsigned(a[1]) * mSy + unsigned(a[2]);
        mTab = mOwn;
        int e = 0;
        for (int x = a[0]; x <= b[0]; ++x)
            for (int y = a[1]; y <= b[1]; ++y)
                for (int z = a[2]; z <= b[2]; ++z, ++e) {
                    V value;
                    if (const V* d = mGrid.leafData(x, y, z, value)) {
                        mOwn[e] = {d, 511u};
                    } else {
                        for (V& c : mCst[e]) c = value; // four taps along z read it as a leaf
                        mOwn[e] = {mCst[e], 0u};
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
            int r = 0;
#if defined(__x86_64__)
            if (mAvx2)
                for (; r + 4 <= rows; r += 4) {
                    const Vec3 p[4] = {g.pixelCenter(i0, j0 + r), g.pixelCenter(i0, j0 + r + 1),
                                       g.pixelCenter(i0, j0 + r + 2), g.pixelCenter(i0, j0 + r + 3)};
                    nearestRows(p, g.du, n, src + r * kTile);
                }
#endif
            for (; r < rows; ++r) {
                const V** s = src + r * kTile;
                Vec3 p = g.pixelCenter(i0, j0 + r);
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
    GridSampler<GridT> mGrid;
    const LeafIndex<GridT>* mIndex;
    bool mAvx2;
    int mN[3];
    double mEdge[3]; ///< n - 0.5 per axis: a point inside lies in [-0.5, mEdge]
    int mLo[3] = {}, mHi[3] = {}; ///< the voxels the tile's table covers, within the cube
    /// Entry of leaf (lx, ly, lz): lx mSx + ly mSy + lz - mE0, in unsigned arithmetic.
    unsigned mSx = 0, mSy = 0, mE0 = 0;
    const LeafRef<V>* mTab = nullptr; ///< the index's entries or mOwn
    LeafRef<V> mOwn[kMaxLeaves];
    V mCst[kMaxLeaves][4];

#if defined(__x86_64__)
    /// nearest() at four rows of n points each (row r: p[r], p[r] + du, ...; the same double
    /// sums, comparisons and clamps), stored to out[r] + k nc (left where a point lies outside).
    /// The four rows are the lanes of one AVX2 register per axis; floor(p + 0.5) by rounding
    /// instead of by conversion and correction. The loads of a step are independent, so that
    /// their misses overlap.
    __attribute__((target("avx2"))) void nearestRows(const Vec3 p[4], const Vec3& du, int n, const V* src[]) const
    {
        __m256d px = _mm256_setr_pd(p[0].x, p[1].x, p[2].x, p[3].x);
        __m256d py = _mm256_setr_pd(p[0].y, p[1].y, p[2].y, p[3].y);
        __m256d pz = _mm256_setr_pd(p[0].z, p[1].z, p[2].z, p[3].z);
        const __m256d dx = _mm256_set1_pd(du.x), dy = _mm256_set1_pd(du.y), dz = _mm256_set1_pd(du.z);
        const __m256d lo = _mm256_set1_pd(-0.5), half = _mm256_set1_pd(0.5);
        const __m256d hx = _mm256_set1_pd(mEdge[0]), hy = _mm256_set1_pd(mEdge[1]), hz = _mm256_set1_pd(mEdge[2]);
        const __m128i lx = _mm_set1_epi32(mLo[0]), ly = _mm_set1_epi32(mLo[1]), lz = _mm_set1_epi32(mLo[2]);
        const __m128i ux = _mm_set1_epi32(mHi[0]), uy = _mm_set1_epi32(mHi[1]), uz = _mm_set1_epi32(mHi[2]);
        const __m128i sx = _mm_set1_epi32(int(mSx)), sy = _mm_set1_epi32(int(mSy)), e0 = _mm_set1_epi32(int(mE0));
        const __m128i seven = _mm_set1_epi32(7);
        const LeafRef<V>* tab = mTab;
        for (int k = 0; k < n; ++k) {
            const __m256d in = _mm256_and_pd(
                _mm256_and_pd(_mm256_and_pd(_mm256_cmp_pd(px, lo, _CMP_GE_OQ), _mm256_cmp_pd(px, hx, _CMP_LE_OQ)),
                              _mm256_and_pd(_mm256_cmp_pd(py, lo, _CMP_GE_OQ), _mm256_cmp_pd(py, hy, _CMP_LE_OQ))),
                _mm256_and_pd(_mm256_cmp_pd(pz, lo, _CMP_GE_OQ), _mm256_cmp_pd(pz, hz, _CMP_LE_OQ)));
            const int m = _mm256_movemask_pd(in);
            if (m) {
                const __m128i cx = _mm_min_epi32(_mm_max_epi32(_mm256_cvttpd_epi32(_mm256_floor_pd(_mm256_add_pd(px, half))), lx), ux);
                const __m128i cy = _mm_min_epi32(_mm_max_epi32(_mm256_cvttpd_epi32(_mm256_floor_pd(_mm256_add_pd(py, half))), ly), uy);
                const __m128i cz = _mm_min_epi32(_mm_max_epi32(_mm256_cvttpd_epi32(_mm256_floor_pd(_mm256_add_pd(pz, half))), lz), uz);
                const __m128i ei = _mm_sub_epi32(_mm_add_epi32(_mm_add_epi32(_mm_mullo_epi32(_mm_srai_epi32(cx, 3), sx),
                                                                             _mm_mullo_epi32(_mm_srai_epi32(cy, 3), sy)),
                                                               _mm_srai_epi32(cz, 3)),
                                                 e0);
                const __m128i oi = _mm_or_si128(_mm_or_si128(_mm_slli_epi32(_mm_and_si128(cx, seven), 6),
                                                             _mm_slli_epi32(_mm_and_si128(cy, seven), 3)),
                                                _mm_and_si128(cz, seven));
                alignas(16) unsigned e[4], o[4];
                _mm_store_si128(reinterpret_cast<__m128i*>(e), ei);
                _mm_store_si128(reinterpret_cast<__m128i*>(o), oi);
                for (int l = 0; l < 4; ++l) {
                    const V* q = (m >> l & 1) ? tab[e[l]].data + (o[l] & tab[e[l]].mask) : nullptr;
                    src[l * 16 + k] = q;
                    __builtin_prefetch(q);
                }
            } else {
                for (int l = 0; l < 4; ++l) src[l * 16 + k] = nullptr;
            }
            px = _mm256_add_pd(px, dx);
            py = _mm256_add_pd(py, dy);
            pz = _mm256_add_pd(pz, dz);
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

    unsigned index(int x, int y, int z) const { return unsigned(x >> 3) * mSx + unsigned(y >> 3) * mSy + unsigned(z >> 3) - mE0; }
    const V& at(unsigned e, unsigned offset) const { return mTab[e].data[offset & mTab[e].mask]; }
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
        const unsigned e = index(x, y, z);
        if (((x & 7) != 7) & ((y & 7) != 7) & ((z & 7) != 7) & (mTab[e].mask != 0)) {
            // All eight taps in one leaf.
            const V* q = mTab[e].data + offset(x, y, z);
            c000 = L::load(q[0]), c100 = L::load(q[64]), c010 = L::load(q[8]), c110 = L::load(q[72]);
            c001 = L::load(q[1]), c101 = L::load(q[65]), c011 = L::load(q[9]), c111 = L::load(q[73]);
        } else {
            const unsigned ex = unsigned(((x + 1) >> 3) - (x >> 3)) * mSx, ey = unsigned(((y + 1) >> 3) - (y >> 3)) * mSy,
                           ez = unsigned(((z + 1) >> 3) - (z >> 3));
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
        unsigned ex[4], ey[4];
        unsigned oxy[4][4];
        for (int i = 0; i < 4; ++i) {
            ex[i] = unsigned((x - 1 + i) >> 3) * mSx;
            ey[i] = unsigned((y - 1 + i) >> 3) * mSy;
        }
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 4; ++i) oxy[j][i] = unsigned((x - 1 + i) & 7) << 6 | unsigned((y - 1 + j) & 7) << 3;
        const int z0 = (z - 1) >> 3, z3 = (z + 2) >> 3;
        V sum = V(0);
        if (z0 == z3) {
            // The four z taps are consecutive voxels of one leaf (or a constant's four copies).
            const unsigned oz = unsigned((z - 1) & 7);
            const unsigned ez = unsigned(z0) - mE0;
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
            const unsigned ez = unsigned(z0) - mE0;
            for (int j = 0; j < 4; ++j) {
                Q row0 = Q::zero(), row1 = Q::zero();
                for (int i = 0; i < 4; ++i) {
                    const unsigned e = ex[i] + ey[j] + ez;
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
