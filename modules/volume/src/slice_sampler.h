#pragma once
// The samplers behind sliceCube and FieldSampler (slice.cpp, the one file that includes this):
// the arithmetic of one value in SSE2 lanes, and GridSampler, which samples one grid at any
// point with clamp-to-edge taps through a block of cached leaf pointers.
#include <cubist/core/vec3.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <array>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace cubist::volume::detail {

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

    /// The buffer of leaf (lx, ly, lz) (leaf coordinates: voxel >> 3), through the cache of
    /// leaf pointers; nullptr where there is no leaf, `value` holding throughout.
    const V* leafData(int lx, int ly, int lz, V& value)
    {
        const Slot& s = leafAt(lx, ly, lz);
        value = s.value;
        return s.data;
    }

    /// Catmull-Rom weights of the four taps floor(p) - 1 .. floor(p) + 2 at fraction t.
    static void catmullRom(float t, float w[4])
    {
        const float t2 = t * t, t3 = t2 * t;
        w[0] = 0.5f * (-t3 + 2 * t2 - t);
        w[1] = 0.5f * (3 * t3 - 5 * t2 + 2);
        w[2] = 0.5f * (-3 * t3 + 4 * t2 + t);
        w[3] = 0.5f * (t3 - t2);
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

    /// Tricubic's weights and taps at p, for either cubic(): per axis the Catmull-Rom weights
    /// of floor(p) - 1 .. + 2 and those taps' leaf bits and offsets (axisTaps), their leaves
    /// made ready in the block.
    struct CubicTaps {
        float wx[4], wy[4], wz[4];
        unsigned bx[4], ox[4], by[4], oy[4], bz[4], oz[4];
    };
    __attribute__((always_inline)) void cubicTaps(const Vec3& p, CubicTaps& t)
    {
        const int x = floorInt(p.x), y = floorInt(p.y), z = floorInt(p.z);
        catmullRom(float(p.x - x), t.wx);
        catmullRom(float(p.y - y), t.wy);
        catmullRom(float(p.z - z), t.wz);
        const int b0 = axisTaps<4>(x - 1, mW, 6, t.bx, t.ox), b1 = axisTaps<4>(y - 1, mH, 3, t.by, t.oy),
                  b2 = axisTaps<4>(z - 1, mD, 0, t.bz, t.oz);
        need(b0, b1, b2, slotsUsed(t.bx[3], t.by[3], t.bz[3]));
    }

#if defined(__SSE2__)
    /// Tricubic with the four z taps of each (x, y) column as the lanes of a Quad: the sums
    /// over x and y are the scalar ones lane by lane; the sum over z is done last, in order.
    V cubic(const Vec3& p)
    {
        using Q = typename QuadOf<V>::type;
        CubicTaps t;
        cubicTaps(p, t);
        const auto &wx = t.wx, &wy = t.wy, &wz = t.wz;
        const auto &bx = t.bx, &ox = t.ox, &by = t.by, &oy = t.oy, &bz = t.bz, &oz = t.oz;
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
        CubicTaps t;
        cubicTaps(p, t);
        const auto &wx = t.wx, &wy = t.wy, &wz = t.wz;
        const auto &bx = t.bx, &ox = t.ox, &by = t.by, &oy = t.oy, &bz = t.bz, &oz = t.oz;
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

} // namespace cubist::volume::detail
