#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <array>
#include <optional>
#include <type_traits>
#include <cmath>
#include <cstring>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace cubist::volume {

Interp parseInterp(const std::string& s)
{
    if (s == "nearest") return Interp::Nearest;
    if (s == "linear" || s == "trilinear") return Interp::Linear;
    if (s == "cubic" || s == "tricubic") return Interp::Cubic;
    throw ValueError("SliceOptions::interp '" + s + "': expected nearest, linear or cubic");
}

const char* toString(Interp i)
{
    switch (i) {
    case Interp::Nearest: return "nearest";
    case Interp::Linear: return "linear";
    case Interp::Cubic: return "cubic";
    }
    return "?";
}

int interpRadius(Interp i) { return i == Interp::Nearest ? 0 : (i == Interp::Linear ? 1 : 2); }

namespace {

inline bool inside(const Vec3& p, int W, int H, int D)
{
    return p.x >= -0.5 && p.x <= W - 0.5 && p.y >= -0.5 && p.y <= H - 0.5 && p.z >= -0.5 &&
           p.z <= D - 0.5;
}

/// floor(v) as an int, for |v| < 2^31 (every sample point: inside() bounds them by the cube's
/// sides, at most 2^20): std::floor without SSE4.1 is a library call per axis and sample.
inline int floorInt(double v)
{
    const int i = int(v); // truncates toward zero
    return i - (double(i) > v);
}

/// The arithmetic of one value: a float as it is; a Vec3f in one SSE2 register (x, y, z, 0)
/// on x86-64. Lane for lane these are the IEEE single-precision operations Vec3f's own
/// operators do, in the same order, so the results are the same bits.
template <typename V>
struct Lanes {
    using T = V;
    static T load(const V& v) { return v; }
    static T zero() { return V(0); }
    static V value(const T& t) { return t; }
};
#if defined(__SSE2__)
struct Sse3 {
    __m128 v;
};
inline Sse3 operator+(Sse3 a, Sse3 b) { return {_mm_add_ps(a.v, b.v)}; }
inline Sse3 operator-(Sse3 a, Sse3 b) { return {_mm_sub_ps(a.v, b.v)}; }
inline Sse3 operator*(Sse3 a, float w) { return {_mm_mul_ps(a.v, _mm_set1_ps(w))}; }
template <>
struct Lanes<openvdb::Vec3f> {
    using T = Sse3;
    static T load(const openvdb::Vec3f& v)
    {
        const float* f = v.asPointer();
        // x and y as one 8-byte load (movsd): through memcpy, since a float's address need not
        // be a double's (UBSan flags _mm_load_sd's double* dereference there).
        double d;
        std::memcpy(&d, f, sizeof d);
        const __m128 xy = _mm_castpd_ps(_mm_set_sd(d));
        return {_mm_movelh_ps(xy, _mm_load_ss(f + 2))}; // 12 bytes read, not 16
    }
    static T zero() { return {_mm_setzero_ps()}; }
    static openvdb::Vec3f value(const T& t)
    {
        alignas(16) float f[4];
        _mm_store_ps(f, t.v);
        return {f[0], f[1], f[2]};
    }
};

/// Four values of a field along z (four consecutive voxels of a leaf: z is its fastest axis),
/// one lane or lane triple each: tricubic's rows of taps in x and y are summed for all four
/// z taps at once, each lane with the same operations a single tap's sum does.
struct Quad1 {
    __m128 v;
    static Quad1 load(const float* p) { return {_mm_loadu_ps(p)}; }
    static Quad1 zero() { return {_mm_setzero_ps()}; }
    void store(float* p) const { _mm_storeu_ps(p, v); }
};
inline Quad1 operator+(Quad1 a, Quad1 b) { return {_mm_add_ps(a.v, b.v)}; }
inline Quad1 operator*(Quad1 a, float w) { return {_mm_mul_ps(a.v, _mm_set1_ps(w))}; }
struct Quad3 {
    __m128 a, b, c; ///< x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3
    static Quad3 load(const openvdb::Vec3f* p)
    {
        const float* f = p->asPointer();
        return {_mm_loadu_ps(f), _mm_loadu_ps(f + 4), _mm_loadu_ps(f + 8)};
    }
    static Quad3 zero() { return {_mm_setzero_ps(), _mm_setzero_ps(), _mm_setzero_ps()}; }
    void store(openvdb::Vec3f* p) const
    {
        float* f = p->asPointer();
        _mm_storeu_ps(f, a);
        _mm_storeu_ps(f + 4, b);
        _mm_storeu_ps(f + 8, c);
    }
};
inline Quad3 operator+(Quad3 x, Quad3 y) { return {_mm_add_ps(x.a, y.a), _mm_add_ps(x.b, y.b), _mm_add_ps(x.c, y.c)}; }
inline Quad3 operator*(Quad3 x, float w)
{
    const __m128 s = _mm_set1_ps(w);
    return {_mm_mul_ps(x.a, s), _mm_mul_ps(x.b, s), _mm_mul_ps(x.c, s)};
}
template <typename V>
struct QuadOf;
template <>
struct QuadOf<float> {
    using type = Quad1;
};
template <>
struct QuadOf<openvdb::Vec3f> {
    using type = Quad3;
};
#endif

/// Samples one grid with clamp-to-edge taps. One per thread chunk; not copyable (its block
/// points into itself).
///
/// A sample's taps (2 per axis for trilinear, 4 for tricubic, clamped to the cube) span at
/// most two leaves per axis: a block of 2x2x2 leaves, keyed by the leaf of the lowest tap,
/// holds their buffer pointers, so that a tap is one load at (leaf slot, offset). Along a
/// plane row the block changes every few samples; its slots are filled, on demand, from a
/// direct-mapped cache of leaf pointers (the accessor's own cache holds one leaf, and the
/// taps alternate between up to eight). A place with no leaf (a tile or the background)
/// is a slot whose offsets are masked to 0 and whose buffer is its one value.
template <typename GridT>
class GridSampler {
public:
    using V = typename GridT::ValueType;
    using LeafT = typename GridT::TreeType::LeafNodeType;
    using L = Lanes<V>;
    using T = typename L::T;
    static_assert(LeafT::DIM == 8, "leaf offsets assume 8^3 leaves");

    GridSampler(const GridT& g, int W, int H, int D) : mAcc(g.getConstAccessor()), mW(W), mH(H), mD(D) {}
    GridSampler(const GridSampler&) = delete;
    GridSampler& operator=(const GridSampler&) = delete;

    V sample(const Vec3& p, Interp mode)
    {
        switch (mode) {
        case Interp::Nearest: return sample<Interp::Nearest>(p);
        case Interp::Linear: return sample<Interp::Linear>(p);
        case Interp::Cubic: return sample<Interp::Cubic>(p);
        }
        return V(0);
    }
    template <Interp M>
    __attribute__((always_inline)) V sample(const Vec3& p)
    {
        if constexpr (M == Interp::Nearest) return nearest(p);
        else if constexpr (M == Interp::Linear) return L::value(linear(p));
        else return cubic(p);
    }

    /// Looks up, ahead of sampling, every leaf that samples at points in the box [lo, hi]
    /// (index space) may read: the lookups of a tile's leaves, a few dependent cache misses
    /// each through the tree, overlap instead of stalling one sample after another. Only
    /// speed depends on it. Boxes of more than 8 x 4 x 4 leaves are left alone.
    void warm(const Vec3& lo, const Vec3& hi, Interp mode)
    {
        const int r = interpRadius(mode);
        int a[3], b[3];
        const int n[3] = {mW, mH, mD};
        for (int k = 0; k < 3; ++k) {
            if (!(lo[k] <= hi[k]) || hi[k] < -0.5 || lo[k] > n[k] - 0.5) return; // NaN, or no pixel inside
            a[k] = std::clamp(floorInt(std::max(lo[k], -1.0) + (r == 0 ? 0.5 : 0.0)) - (r == 2 ? 1 : 0), 0, n[k] - 1) >> 3;
            b[k] = std::clamp(floorInt(std::min(hi[k], double(n[k])) + (r == 0 ? 0.5 : 0.0)) + (r == 2 ? 2 : r), 0, n[k] - 1) >> 3;
        }
        if (b[0] - a[0] >= 8 || b[1] - a[1] >= 4 || b[2] - a[2] >= 4) return;
        for (int x = a[0]; x <= b[0]; ++x)
            for (int y = a[1]; y <= b[1]; ++y)
                for (int z = a[2]; z <= b[2]; ++z) leafAt(x, y, z);
    }

    /// Starts loading the cache lines a sample at p will read (the first and last z tap of
    /// each column of taps around p): a row's samples are prefetched before they are computed, so
    /// that their cache misses overlap rather than stall one after another.
    template <Interp M>
    __attribute__((always_inline)) void prefetch(const Vec3& p)
    {
        if constexpr (M == Interp::Nearest) {
            const int x = std::clamp(floorInt(p.x + 0.5), 0, mW - 1);
            const int y = std::clamp(floorInt(p.y + 0.5), 0, mH - 1);
            const int z = std::clamp(floorInt(p.z + 0.5), 0, mD - 1);
            need(x >> 3, y >> 3, z >> 3, 1);
            __builtin_prefetch(&tap(0, unsigned(x & 7) << 6 | unsigned(y & 7) << 3 | unsigned(z & 7)));
        } else {
            constexpr int N = M == Interp::Linear ? 2 : 4;
            const int x = floorInt(p.x), y = floorInt(p.y), z = floorInt(p.z);
            unsigned bx[N], ox[N], by[N], oy[N], bz[N], oz[N];
            const int b0 = axisTaps<N>(x - (N / 2 - 1), mW, 6, bx, ox), b1 = axisTaps<N>(y - (N / 2 - 1), mH, 3, by, oy),
                      b2 = axisTaps<N>(z - (N / 2 - 1), mD, 0, bz, oz);
            need(b0, b1, b2, slotsUsed(bx[N - 1], by[N - 1], bz[N - 1]));
            // Tricubic: the inner 2 x 2 columns only; the outer ones are a neighbour's inner ones.
            for (int j = N / 2 - 1; j <= N / 2; ++j)
                for (int i = N / 2 - 1; i <= N / 2; ++i) {
                    const unsigned s = bx[i] | by[j] << 1, o = ox[i] + oy[j];
                    __builtin_prefetch(&tap(s, o + oz[0]));
                    __builtin_prefetch(&tap(s | bz[N - 1] << 2, o + oz[N - 1]));
                }
        }
    }

    /// Nearest along a row segment of n <= 16 samples, p stepping by du as sliceCube does:
    /// first every sample's voxel address (prefetched), then the copies, so that the misses
    /// overlap and the address is worked out once. src[k] = nullptr where p lies outside.
    void nearestRow(Vec3 p, const Vec3& du, int n, const V* src[], V cst[])
    {
        for (int k = 0; k < n; ++k, p = p + du) {
            if (!inside(p, mW, mH, mD)) {
                src[k] = nullptr;
                continue;
            }
            const int x = std::clamp(floorInt(p.x + 0.5), 0, mW - 1);
            const int y = std::clamp(floorInt(p.y + 0.5), 0, mH - 1);
            const int z = std::clamp(floorInt(p.z + 0.5), 0, mD - 1);
            need(x >> 3, y >> 3, z >> 3, 1);
            if (mB.mask[0]) {
                src[k] = mB.ptr[0] + (unsigned(x & 7) << 6 | unsigned(y & 7) << 3 | unsigned(z & 7));
                __builtin_prefetch(src[k]);
            } else {
                cst[k] = mB.ptr[0][0]; // the block's constant may change before the copy
                src[k] = &cst[k];
            }
        }
    }

private:
    struct Slot {
        openvdb::Coord key;       ///< leaf coordinates (voxel >> 3)
        const V* data = nullptr;  ///< the leaf's buffer; nullptr: no leaf, `value` throughout
        V value = V(0);
        bool valid = false;
    };
    struct Block {
        int bx = -1, by = -1, bz = -1; ///< leaf coordinates of slot 0 (slot s: + (s&1, s>>1&1, s>>2))
        unsigned loaded = 0;           ///< slots filled, one bit each
        const V* ptr[8] = {};
        unsigned mask[8] = {};         ///< 511 in a leaf; 0 where a constant stands in for one
        V tile[8][4];                  ///< a constant four times: four taps along z read it as a leaf
    };
    static constexpr unsigned kSlots = 128; ///< 8 x 4 x 4 leaves map to distinct slots
    typename GridT::ConstAccessor mAcc;
    int mW, mH, mD;
    std::array<Slot, kSlots> mSlots{};
    Block mB;

    const Slot& leafAt(int lx, int ly, int lz)
    {
        const openvdb::Coord key(lx, ly, lz);
        Slot& s = mSlots[(unsigned(lx) & 7) | (unsigned(ly) & 3) << 3 | (unsigned(lz) & 3) << 5];
        if (!s.valid || s.key != key) {
            s.key = key;
            s.valid = true;
            const openvdb::Coord origin(lx * 8, ly * 8, lz * 8);
            if (const LeafT* leaf = mAcc.probeConstLeaf(origin)) {
                s.data = leaf->buffer().data();
            } else {
                s.data = nullptr; // the whole 8^3 lies in one tile or the background
                s.value = mAcc.getValue(origin);
            }
        }
        return s;
    }

    __attribute__((noinline)) void fill(unsigned slots)
    {
        for (unsigned s = 0; s < 8; ++s) {
            if (!(slots >> s & 1)) continue;
            const Slot& l = leafAt(mB.bx + int(s & 1), mB.by + int(s >> 1 & 1), mB.bz + int(s >> 2));
            if (l.data) {
                mB.ptr[s] = l.data;
                mB.mask[s] = 511;
            } else {
                for (auto& v : mB.tile[s]) v = l.value;
                mB.ptr[s] = mB.tile[s];
                mB.mask[s] = 0;
            }
        }
        mB.loaded |= slots;
    }

    /// Makes the block start at leaf (bx, by, bz) with `slots` filled.
    __attribute__((always_inline)) void need(int bx, int by, int bz, unsigned slots)
    {
        if (bx != mB.bx || by != mB.by || bz != mB.bz) {
            mB.bx = bx;
            mB.by = by;
            mB.bz = bz;
            mB.loaded = 0;
        }
        if (__builtin_expect((slots & ~mB.loaded) != 0, 0)) fill(slots & ~mB.loaded);
    }

    __attribute__((always_inline)) const V& tap(unsigned slot, unsigned offset) const
    {
        return mB.ptr[slot][offset & mB.mask[slot]];
    }
    __attribute__((always_inline)) T ld(unsigned slot, unsigned offset) const { return L::load(tap(slot, offset)); }

    /// The slots a sample uses, from whether its last tap on each axis is in the next leaf.
    static unsigned slotsUsed(unsigned nx, unsigned ny, unsigned nz)
    {
        const unsigned ux = nx ? 0x3u : 0x1u;
        const unsigned uxy = ny ? (ux | ux << 2) : ux;
        return nz ? (uxy | uxy << 4) : uxy;
    }

    /// Taps c + k (k = 0..N-1 relative to `first`), clamped to [0, n): the block coordinate of
    /// the lowest, each tap's leaf bit (0: the block's first leaf on this axis, 1: the next)
    /// and its offset in the leaf (<< shift: x 6, y 3, z 0).
    template <int N>
    static int axisTaps(int first, int n, int shift, unsigned bit[N], unsigned off[N])
    {
        int c[N];
        for (int k = 0; k < N; ++k) c[k] = std::clamp(first + k, 0, n - 1);
        const int base = c[0] >> 3;
        for (int k = 0; k < N; ++k) {
            bit[k] = unsigned((c[k] >> 3) - base);
            off[k] = unsigned(c[k] & 7) << shift;
        }
        return base;
    }

    __attribute__((always_inline)) V nearest(const Vec3& p)
    {
        const int x = std::clamp(floorInt(p.x + 0.5), 0, mW - 1);
        const int y = std::clamp(floorInt(p.y + 0.5), 0, mH - 1);
        const int z = std::clamp(floorInt(p.z + 0.5), 0, mD - 1);
        need(x >> 3, y >> 3, z >> 3, 1);
        return tap(0, unsigned(x & 7) << 6 | unsigned(y & 7) << 3 | unsigned(z & 7));
    }

    __attribute__((always_inline)) T linear(const Vec3& p)
    {
        const int x = floorInt(p.x), y = floorInt(p.y), z = floorInt(p.z);
        const float fx = float(p.x - x), fy = float(p.y - y), fz = float(p.z - z);
        unsigned bx[2], ox[2], by[2], oy[2], bz[2], oz[2];
        const int b0 = axisTaps<2>(x, mW, 6, bx, ox), b1 = axisTaps<2>(y, mH, 3, by, oy),
                  b2 = axisTaps<2>(z, mD, 0, bz, oz);
        need(b0, b1, b2, slotsUsed(bx[1], by[1], bz[1]));
        const unsigned sy = by[1] << 1, sz = bz[1] << 2;
        // Slot and offset of tap (i, j, k): bx[i] | by[j] << 1 | bz[k] << 2, ox[i] + oy[j] + oz[k].
        const T c000 = ld(0, ox[0] + oy[0] + oz[0]), c100 = ld(bx[1], ox[1] + oy[0] + oz[0]);
        const T c010 = ld(sy, ox[0] + oy[1] + oz[0]), c110 = ld(bx[1] | sy, ox[1] + oy[1] + oz[0]);
        const T c001 = ld(sz, ox[0] + oy[0] + oz[1]), c101 = ld(bx[1] | sz, ox[1] + oy[0] + oz[1]);
        const T c011 = ld(sy | sz, ox[0] + oy[1] + oz[1]), c111 = ld(bx[1] | sy | sz, ox[1] + oy[1] + oz[1]);
        const T a = c000 + (c100 - c000) * fx, b = c010 + (c110 - c010) * fx;
        const T c = c001 + (c101 - c001) * fx, d = c011 + (c111 - c011) * fx;
        const T e = a + (b - a) * fy, f = c + (d - c) * fy;
        return e + (f - e) * fz;
    }

    static void catmullRom(float t, float w[4])
    {
        const float t2 = t * t, t3 = t2 * t;
        w[0] = 0.5f * (-t3 + 2 * t2 - t);
        w[1] = 0.5f * (3 * t3 - 5 * t2 + 2);
        w[2] = 0.5f * (-3 * t3 + 4 * t2 + t);
        w[3] = 0.5f * (t3 - t2);
    }

#if defined(__SSE2__)
    /// Tricubic with the four z taps of each (x, y) column as the lanes of a Quad: the sums
    /// over x and y are the scalar ones lane by lane; the sum over z is done last, in order.
    V cubic(const Vec3& p)
    {
        using Q = typename QuadOf<V>::type;
        const int x = floorInt(p.x), y = floorInt(p.y), z = floorInt(p.z);
        float wx[4], wy[4], wz[4];
        catmullRom(float(p.x - x), wx);
        catmullRom(float(p.y - y), wy);
        catmullRom(float(p.z - z), wz);
        unsigned bx[4], ox[4], by[4], oy[4], bz[4], oz[4];
        const int b0 = axisTaps<4>(x - 1, mW, 6, bx, ox), b1 = axisTaps<4>(y - 1, mH, 3, by, oy),
                  b2 = axisTaps<4>(z - 1, mD, 0, bz, oz);
        need(b0, b1, b2, slotsUsed(bx[3], by[3], bz[3]));
        Q plane = Q::zero();
        if (bz[3] == 0 && oz[3] == oz[0] + 3) {
            // The four z taps are consecutive voxels of one leaf (or one constant's four copies).
            for (int j = 0; j < 4; ++j) {
                Q row = Q::zero();
                for (int i = 0; i < 4; ++i) row = row + Q::load(&tap(bx[i] | by[j] << 1, ox[i] + oy[j] + oz[0])) * wx[i];
                plane = plane + row * wy[j];
            }
        } else {
            for (int j = 0; j < 4; ++j) {
                Q row = Q::zero();
                for (int i = 0; i < 4; ++i) {
                    V g[4];
                    for (int k = 0; k < 4; ++k) g[k] = tap(bx[i] | by[j] << 1 | bz[k] << 2, ox[i] + oy[j] + oz[k]);
                    row = row + Q::load(g) * wx[i];
                }
                plane = plane + row * wy[j];
            }
        }
        V pk[4];
        plane.store(pk);
        V sum = V(0);
        for (int k = 0; k < 4; ++k) sum = sum + pk[k] * wz[k];
        return sum;
    }
#else
    V cubic(const Vec3& p)
    {
        const int x = floorInt(p.x), y = floorInt(p.y), z = floorInt(p.z);
        float wx[4], wy[4], wz[4];
        catmullRom(float(p.x - x), wx);
        catmullRom(float(p.y - y), wy);
        catmullRom(float(p.z - z), wz);
        unsigned bx[4], ox[4], by[4], oy[4], bz[4], oz[4];
        const int b0 = axisTaps<4>(x - 1, mW, 6, bx, ox), b1 = axisTaps<4>(y - 1, mH, 3, by, oy),
                  b2 = axisTaps<4>(z - 1, mD, 0, bz, oz);
        need(b0, b1, b2, slotsUsed(bx[3], by[3], bz[3]));
        V sum = V(0);
        for (int k = 0; k < 4; ++k) {
            V plane = V(0);
            for (int j = 0; j < 4; ++j) {
                const unsigned s = by[j] << 1 | bz[k] << 2, o = oy[j] + oz[k];
                V row = V(0);
                for (int i = 0; i < 4; ++i) row = row + tap(bx[i] | s, ox[i] + o) * wx[i];
                plane = plane + row * wy[j];
            }
            sum = sum + plane * wz[k];
        }
        return sum;
    }
#endif
};

/// Writes the samples of one field into channels c0.. of `img` (one for a float grid, three
/// for a Vec3 grid).
template <Interp M, typename GridT>
void sliceGridAs(const GridT& grid, const CubeInfo& info, const SliceGeometry& g, Image& img, int c0)
{
    const int W = info.width, H = info.height, D = info.depth;
    // 16x16-pixel tiles: the leaves a tile reads stay in cache while it is sampled.
    constexpr int kTile = 16;
    const int tx = (g.width + kTile - 1) / kTile, ty = (g.height + kTile - 1) / kTile;
    tbb::parallel_for(tbb::blocked_range<int>(0, tx * ty, 4), [&](const tbb::blocked_range<int>& r) {
        GridSampler<GridT> s(grid, W, H, D);
        for (int tile = r.begin(); tile != r.end(); ++tile) {
            const int i0 = (tile % tx) * kTile, j0 = (tile / tx) * kTile;
            const int nc = img.numChannels();
            {
                const int i1 = std::min(i0 + kTile, g.width) - 1, j1 = std::min(j0 + kTile, g.height) - 1;
                Vec3 lo = g.pixelCenter(i0, j0), hi = lo;
                for (const Vec3& c : {g.pixelCenter(i1, j0), g.pixelCenter(i0, j1), g.pixelCenter(i1, j1)})
                    for (int k = 0; k < 3; ++k) {
                        lo[k] = std::min(lo[k], c[k]);
                        hi[k] = std::max(hi[k], c[k]);
                    }
                s.warm(lo, hi, M);
            }
            const int i1 = std::min(i0 + kTile, g.width);
            for (int j = j0; j < std::min(j0 + kTile, g.height); ++j) {
                float* out = &img.data[(std::size_t(j) * g.width + i0) * nc + c0];
                if constexpr (M == Interp::Nearest) {
                    const typename GridT::ValueType* src[kTile];
                    typename GridT::ValueType cst[kTile];
                    s.nearestRow(g.pixelCenter(i0, j), g.du, i1 - i0, src, cst);
                    for (int k = 0; k < i1 - i0; ++k, out += nc) {
                        if (!src[k]) continue; // stays 0
                        if constexpr (std::is_same_v<typename GridT::ValueType, float>) {
                            out[0] = *src[k];
                        } else {
                            out[0] = (*src[k])[0];
                            out[1] = (*src[k])[1];
                            out[2] = (*src[k])[2];
                        }
                    }
                    continue;
                }
                // Step along the row instead of recomputing each pixel centre.
                Vec3 p = g.pixelCenter(i0, j);
                for (int i = i0; i < i1; ++i, p = p + g.du)
                    if (inside(p, W, H, D)) s.template prefetch<M>(p);
                p = g.pixelCenter(i0, j);
                for (int i = i0; i < i1; ++i, p = p + g.du, out += nc) {
                    if (!inside(p, W, H, D)) continue; // stays 0
                    const auto v = s.template sample<M>(p);
                    if constexpr (std::is_same_v<typename GridT::ValueType, float>) {
                        out[0] = v;
                    } else {
                        out[0] = v[0];
                        out[1] = v[1];
                        out[2] = v[2];
                    }
                }
            }
        }
    });
}

template <typename GridT>
void sliceGrid(const GridT& grid, const CubeInfo& info, const SliceGeometry& g, Interp mode,
               Image& img, int c0)
{
    switch (mode) {
    case Interp::Nearest: return sliceGridAs<Interp::Nearest>(grid, info, g, img, c0);
    case Interp::Linear: return sliceGridAs<Interp::Linear>(grid, info, g, img, c0);
    case Interp::Cubic: return sliceGridAs<Interp::Cubic>(grid, info, g, img, c0);
    }
}

void addChannels(const Cube& cube, const std::string& field, bool primary, std::vector<std::string>& names)
{
    const FieldType t = cube.fieldType(field);
    if (t == FieldType::Vec3) {
        for (const char* c : {"R", "G", "B"}) names.push_back(primary ? std::string(c) : field + "." + c);
    } else {
        names.push_back(field);
    }
}

void sampleField(const Cube& cube, const std::string& field, const SliceGeometry& g, Interp mode,
                 Image& img, int c0)
{
    if (cube.fieldType(field) == FieldType::Vec3)
        sliceGrid(*vec3Grid(cube, field), cube.info, g, mode, img, c0);
    else
        sliceGrid(*floatGrid(cube, field), cube.info, g, mode, img, c0);
}

} // namespace

namespace {
std::string sizeText(const SliceGeometry& g) { return std::to_string(g.width) + "x" + std::to_string(g.height); }
} // namespace

VoxelBox sliceWindow(const std::vector<SliceGeometry>& geoms, const CubeInfo& d, Interp mode)
{
    // Each plane becomes an image: refuse one past the memory budget before walking its
    // pixels (RGBA floats: the widest a slice takes without extra fields).
    for (const auto& g : geoms)
        checkMemory(double(g.width) * double(g.height) * 4 * sizeof(float), "a " + sizeText(g) + " slice image");
    const int r = interpRadius(mode);
    VoxelBox box;
    box.min = {d.width, d.height, d.depth};
    box.max = {-1, -1, -1};
    bool any = false;
    for (const auto& g : geoms) {
        for (int j = 0; j < g.height; ++j)
            for (int i = 0; i < g.width; ++i) {
                const Vec3 p = g.pixelCenter(i, j);
                if (!inside(p, d.width, d.height, d.depth)) continue;
                any = true;
                for (int a = 0; a < 3; ++a) {
                    // nearest reads floor or floor+1; linear floor..floor+1; cubic floor-1..floor+2
                    const int lo = int(std::floor(p[a])) - (r == 2 ? 1 : 0);
                    const int hi = int(std::floor(p[a])) + std::max(r, 1);
                    box.min[a] = std::min(box.min[a], lo);
                    box.max[a] = std::max(box.max[a], hi);
                }
            }
    }
    if (!any) throw ValueError(printable(d.source) + ": the cutting plane misses the volume (" +
                               std::to_string(d.width) + "x" + std::to_string(d.height) + "x" +
                               std::to_string(d.depth) + " voxels)");
    const int dims[3] = {d.width, d.height, d.depth};
    for (int a = 0; a < 3; ++a) {
        box.min[a] = std::clamp(box.min[a], 0, dims[a] - 1);
        box.max[a] = std::clamp(box.max[a], 0, dims[a] - 1);
    }
    return box;
}

Image sliceCube(const Cube& cube, const SliceGeometry& g, const SliceOptions& opts)
{
    if (g.width <= 0 || g.height <= 0) throw ValueError("slice has no pixels");
    const std::string field = opts.field.empty() ? cube.defaultField() : opts.field;
    std::vector<std::string> names;
    addChannels(cube, field, true, names);
    std::vector<int> starts{0};
    for (const auto& e : opts.extra) {
        starts.push_back(int(names.size()));
        addChannels(cube, e, false, names);
    }
    const int alphaChannel = opts.alpha ? int(names.size()) : -1;
    if (opts.alpha) names.push_back("A");
    checkMemory(double(g.width) * double(g.height) * sizeof(float) * double(names.size() + (opts.alpha ? 1 : 0)),
                "a " + sizeText(g) + " slice image of " + std::to_string(names.size()) + " channels");
    Image img(g.width, g.height, names);
    sampleField(cube, field, g, opts.interp, img, 0);
    for (std::size_t k = 0; k < opts.extra.size(); ++k)
        sampleField(cube, opts.extra[k], g, opts.interp, img, starts[k + 1]);
    if (alphaChannel >= 0) {
        const auto& d = cube.info;
        const bool own = cube.hasField(kAlphaField) && cube.fieldType(kAlphaField) == FieldType::Float;
        Image a(g.width, g.height, {"A"});
        if (own) sampleField(cube, kAlphaField, g, opts.interp, a, 0);
        for (int j = 0; j < g.height; ++j)
            for (int i = 0; i < g.width; ++i)
                img.at(i, j, alphaChannel) = inside(g.pixelCenter(i, j), d.width, d.height, d.depth)
                                                 ? (own ? a.at(i, j, 0) : 1.0f)
                                                 : 0.0f;
    }
    return img;
}

struct FieldSampler::Impl {
    CubeInfo info;
    Interp mode;
    std::optional<GridSampler<openvdb::Vec3fGrid>> vec;
    std::optional<GridSampler<openvdb::FloatGrid>> flt;
    openvdb::GridBase::ConstPtr keep; // the grid outlives the accessor
};

FieldSampler::FieldSampler(const Cube& cube, const std::string& field, Interp mode)
    : mImpl(std::make_unique<Impl>())
{
    const auto& d = cube.info;
    mImpl->info = d;
    mImpl->mode = mode;
    if (cube.fieldType(field) == FieldType::Vec3) {
        auto g = vec3Grid(cube, field);
        mImpl->keep = g;
        mImpl->vec.emplace(*g, d.width, d.height, d.depth);
    } else {
        auto g = floatGrid(cube, field);
        mImpl->keep = g;
        mImpl->flt.emplace(*g, d.width, d.height, d.depth);
    }
}

FieldSampler::~FieldSampler() = default;
FieldSampler::FieldSampler(FieldSampler&&) noexcept = default;
FieldSampler& FieldSampler::operator=(FieldSampler&&) noexcept = default;

int FieldSampler::components() const { return mImpl->vec ? 3 : 1; }

std::array<float, 3> FieldSampler::at(Vec3 p)
{
    const auto& d = mImpl->info;
    if (!inside(p, d.width, d.height, d.depth)) return {0, 0, 0};
    if (mImpl->vec) {
        const auto v = mImpl->vec->sample(p, mImpl->mode);
        return {v[0], v[1], v[2]};
    }
    return {mImpl->flt->sample(p, mImpl->mode), 0, 0};
}

std::array<float, 3> sampleAt(const Cube& cube, const std::string& field, Vec3 p, Interp mode)
{
    return FieldSampler(cube, field, mode).at(p);
}

} // namespace cubist::volume
