#include "detail/field_kernels.h"
#include "detail/gaussian_blur.h"

#include <cubist/analysis/fields.h>
#include <cubist/analysis/scalar_importance.h>
#include <cubist/core/error.h>
#include <cubist/core/memory.h> // checkMemory
#include <cubist/core/text.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <immintrin.h>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <opencv2/imgproc.hpp>
#include <openvdb/tools/Prune.h>
#include <sys/mman.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

namespace cubist::analysis {

struct FieldLeafStock::Impl {
    std::vector<std::unique_ptr<openvdb::FloatTree::LeafNodeType>> leaves;
};

namespace {

using volume::Cube;

std::vector<double> gaussianWeights(double sigma, int& radius)
{
    radius = sigma > 0 ? int(std::ceil(3.0 * sigma)) : 0;
    std::vector<double> w(2 * radius + 1);
    for (int d = -radius; d <= radius; ++d)
        w[d + radius] = sigma > 0 ? std::exp(-0.5 * d * d / (sigma * sigma)) : 1.0;
    return w;
}

/// The window of one output frame j: its frames' pixels and Gaussian weights (summing to 1),
/// in frame order.
struct Window {
    std::vector<const double*> src;
    std::vector<double> w;
};

/// Outputs are formed kBatch at a time (aligned to multiples of kBatch, so that a batch never
/// straddles the writer's slab of 8 frames): one pass over the batch's 2R+kBatch frames, row
/// by row, forms all of them, reading each frame's row once from memory for the batch (a row
/// of 2R+kBatch frames, 200 KB at 640 wide, stays in L2) instead of once per output frame.
constexpr int kBatch = 4;

/// Pixel x of a gradient row (see gradientRow): central differences of the three channels
/// (one-sided at the faces, 0 across a single sample), then [|grad|, Jxx, Jxy, Jyy]. In double:
/// differences of floats near FLT_MAX and squares of 1e20 or 1e-30 stay finite and non-zero
/// (float would give Inf or 0).
inline void gradientPixel(const float* row, const float* up, const float* dn, const float* ra, const float* rb,
                          double dy, double dt, int W, int x, double* out)
{
    const int il = std::max(0, x - 1), ir = std::min(W - 1, x + 1);
    const int xl = il * 3, xr = ir * 3, xc = x * 3;
    const double dx = ir > il ? 1.0 / double(ir - il) : 0.0;
    double g2 = 0, jxx = 0, jxy = 0, jyy = 0;
    for (int c = 0; c < 3; ++c) {
        const double gx = (double(row[xr + c]) - row[xl + c]) * dx;
        const double gy = (double(dn[xc + c]) - up[xc + c]) * dy;
        const double gt = (double(rb[xc + c]) - ra[xc + c]) * dt;
        g2 += gx * gx + gy * gy + gt * gt;
        jxx += gx * gx;
        jxy += gx * gy;
        jyy += gy * gy;
    }
    out[4 * x] = std::sqrt(g2);
    out[4 * x + 1] = jxx;
    out[4 * x + 2] = jxy;
    out[4 * x + 3] = jyy;
}

/// One row of the frame's [|grad|, Jxx, Jxy, Jyy] (4 doubles a pixel) from its colour rows
/// (row, the rows above and below, and the row in the frames before and after; 3 floats a
/// pixel): gradientPixel at every x, in the same arithmetic, the interior a block of pixels at
/// a time in two passes: the per-channel terms (vectorised), then their sums over the three
/// channels in channel order, as gradientPixel adds them. No fused multiply-add in either
/// clone: the same bits on every machine.
__attribute__((target_clones("avx2", "default"))) void gradientRow(const float* row, const float* up,
                                                                  const float* dn, const float* ra,
                                                                  const float* rb, double dy, double dt, int W,
                                                                  double* out)
{
    gradientPixel(row, up, dn, ra, rb, dy, dt, W, 0, out);
    if (W > 1) gradientPixel(row, up, dn, ra, rb, dy, dt, W, W - 1, out);
    constexpr int kBlock = 128; // pixels: 4 x 3 KB of terms, in L1
    double sq[3 * kBlock], xx[3 * kBlock], xy[3 * kBlock], yy[3 * kBlock];
    for (int x0 = 1; x0 < W - 1; x0 += kBlock) {
        const int n = std::min(kBlock, W - 1 - x0);
        const std::size_t e0 = std::size_t(x0) * 3;
        for (int e = 0; e < 3 * n; ++e) {
            const std::size_t i = e0 + std::size_t(e);
            const double gx = (double(row[i + 3]) - row[i - 3]) * 0.5;
            const double gy = (double(dn[i]) - up[i]) * dy;
            const double gt = (double(rb[i]) - ra[i]) * dt;
            sq[e] = gx * gx + gy * gy + gt * gt;
            xx[e] = gx * gx;
            xy[e] = gx * gy;
            yy[e] = gy * gy;
        }
        double* o = out + std::size_t(x0) * 4;
        for (int p = 0; p < n; ++p) {
            const int e = 3 * p;
            double g2 = 0, jxx = 0, jxy = 0, jyy = 0;
            g2 += sq[e];
            g2 += sq[e + 1];
            g2 += sq[e + 2];
            jxx += xx[e];
            jxx += xx[e + 1];
            jxx += xx[e + 2];
            jxy += xy[e];
            jxy += xy[e + 1];
            jxy += xy[e + 2];
            jyy += yy[e];
            jyy += yy[e + 1];
            jyy += yy[e + 2];
            o[4 * p] = std::sqrt(g2);
            o[4 * p + 1] = jxx;
            o[4 * p + 2] = jxy;
            o[4 * p + 3] = jyy;
        }
    }
}

/// Frames produced in order k = 0..D-1 by `produce` (a run of consecutive frames at once, into
/// CV_64F frames it is handed, any channel count, one a frame; the frames are recycled, so no
/// frame is allocated after the first 2R+kBatch), smoothed over time with Gaussian weights
/// renormalised at the cube's ends: `consume` gets a batch of output frames j0..j0+n-1 (n <=
/// kBatch) and each one's window, and forms acc = sum_k w_k m_k itself, in window order, fused
/// with its own per-pixel work (one pass instead of a pass writing acc and one reading it).
/// Double precision: the channels are squared gradients, which overflow or underflow float
/// for fields scaled far from [0, 1] (issue 10).
using ProduceFn = std::function<void(int k0, int count, std::vector<cv::Mat>& frames)>;

void temporalSweep(int D, double sigmaT, const ProduceFn& produce,
                   const std::function<void(int, int, const std::vector<Window>&)>& consume)
{
    int R = 0;
    const auto w = gaussianWeights(sigmaT, R);
    std::map<int, cv::Mat> window;
    std::vector<cv::Mat> spare, made;
    int next = 0;
    std::vector<Window> batch(kBatch);
    for (int j0 = 0; j0 < D; j0 += kBatch) {
        const int n = std::min(kBatch, D - j0);
        while (!window.empty() && window.begin()->first < j0 - R) {
            spare.push_back(window.begin()->second);
            window.erase(window.begin());
        }
        const int last = std::min(D - 1, j0 + n - 1 + R);
        if (next <= last) { // the frames this batch adds to the window, made together
            made.assign(std::size_t(last - next + 1), cv::Mat());
            for (auto& m : made)
                if (!spare.empty()) m = spare.back(), spare.pop_back();
            produce(next, last - next + 1, made);
            for (auto& m : made) window[next++] = m;
        }
        // Fixed order: deterministic, and each output's the same as one frame at a time.
        for (int b = 0; b < n; ++b) {
            const int j = j0 + b;
            Window& win = batch[std::size_t(b)];
            win.src.clear();
            win.w.clear();
            double wsum = 0;
            for (const auto& [k, m] : window)
                if (k >= j - R && k <= j + R) wsum += w[k - j + R];
            for (const auto& [k, m] : window)
                if (k >= j - R && k <= j + R) {
                    win.src.push_back(m.ptr<double>());
                    win.w.push_back(w[k - j + R] / wsum);
                }
        }
        consume(j0, n, batch);
    }
}

/// fn(i, y0, y1) for frames i < count of `height` rows, each cut into bands of rows so that
/// there are at least four tasks (for two threads, and a third of slack), a frame in at most
/// maxBands bands: in parallel. Frames side by side rather than bands: a band makes the rows
/// of its margins itself, so fewer bands a frame is less work.
void forFrameBands(int count, int height, int maxBands, const std::function<void(int, int, int)>& fn)
{
    const int bands = std::clamp((4 + count - 1) / std::max(1, count), 1, std::max(1, maxBands));
    tbb::parallel_for(0, count * bands, [&](int t) {
        const int i = t / bands, b = t % bands;
        fn(i, int(std::int64_t(height) * b / bands), int(std::int64_t(height) * (b + 1) / bands));
    });
}

bool haveAvx2()
{
    static const bool yes = __builtin_cpu_supports("avx2");
    return yes;
}

/// Whether this process's malloc puts its main heap on transparent huge pages: started with
/// glibc.malloc.hugetlb set (to other than 0) in GLIBC_TUNABLES, as `CUBIST_HUGE_PAGES=1 cubist
/// analyze` runs. glibc advises only the main heap (sbrk), not its threads' arenas, so there
/// the leaves are best allocated on the calling thread.
bool mainHeapOnHugePages()
{
    static const bool yes = [] {
        const char* t = std::getenv("GLIBC_TUNABLES");
        const char* at = t ? std::strstr(t, "glibc.malloc.hugetlb=") : nullptr;
        return at && at[std::strlen("glibc.malloc.hugetlb=")] != '0' && at[std::strlen("glibc.malloc.hugetlb=")] != '\0';
    }();
    return yes;
}

#ifndef MADV_POPULATE_WRITE
#define MADV_POPULATE_WRITE 23 // Linux 5.14
#endif

/// How the heap that the leaves come from is faulted in ahead (CUBIST_LEAF_PREFAULT: "0" not,
/// "thp" advised as transparent huge pages too, else, the default, in 4 KiB pages). Measured on
/// this project's VM (README, importance table): 4 KiB pages cost the least; huge pages cut the
/// faults 5x but took more system time than none (the kernel hands fresh 2 MiB blocks, which
/// the host must back anew).
int leafPrefaultMode()
{
    static const int mode = [] {
        const char* e = std::getenv("CUBIST_LEAF_PREFAULT");
        if (e && std::strcmp(e, "0") == 0) return 0;
        if (e && std::strcmp(e, "thp") == 0) return 2;
        return 1;
    }();
    return mode;
}

/// Faults in `bytes` of this thread's malloc heap in one call, before the leaves (OpenVDB
/// allocates each leaf's buffer with `new`, so they come from malloc, not from memory of our
/// own) are allocated from it: a block is taken, its pages populated (MADV_POPULATE_WRITE;
/// one write a page on kernels before 5.14) and advised as transparent huge pages first where
/// `huge`, and the block freed again, back to the top of this thread's heap, where the leaves
/// allocated next are cut from. One system call instead of a trap per 4 KiB page; with huge
/// pages one 2 MiB page instead of 512. Advice only: where malloc hands the block out or trims
/// it differently, the leaves fault in as before (the same values either way).
void prefaultHeap(std::size_t bytes, bool huge)
{
    void* block = std::malloc(bytes);
    if (!block) return;
    const std::uintptr_t p = reinterpret_cast<std::uintptr_t>(block), end = p + bytes;
    const std::uintptr_t page = std::uintptr_t(::sysconf(_SC_PAGESIZE) > 0 ? ::sysconf(_SC_PAGESIZE) : 4096);
    const std::uintptr_t hugePage = std::uintptr_t(2) << 20;
    if (huge) {
        const std::uintptr_t a = (p + hugePage - 1) & ~(hugePage - 1), e = end & ~(hugePage - 1);
        if (e > a) ::madvise(reinterpret_cast<void*>(a), e - a, MADV_HUGEPAGE);
    }
    const std::uintptr_t a = (p + page - 1) & ~(page - 1), e = end & ~(page - 1);
    if (e > a && ::madvise(reinterpret_cast<void*>(a), e - a, MADV_POPULATE_WRITE) != 0)
        for (std::uintptr_t q = a; q < e; q += page) *reinterpret_cast<volatile char*>(q) = 0;
    std::free(block);
}

/// Makes malloc keep blocks up to 32 MiB on its heaps, and not hand back a free top of the
/// heap below 64 MiB at once: what glibc's dynamic thresholds (mallopt(3), M_MMAP_THRESHOLD)
/// do by themselves after the program frees a block of 32 MiB that they had mapped, so this
/// frees one such block. Without it prefaultHeap's blocks would be mapped and unmapped (or
/// trimmed at once) instead of feeding the heap. A threshold the user set stays.
void raiseMallocThresholds()
{
    static const bool done = [] {
        constexpr std::size_t kMax = (std::size_t(32) << 20) - (std::size_t(64) << 10); // under glibc's 32 MiB cap
        void* volatile block = std::malloc(kMax); // volatile: the pair is not optimised away
        std::free(block);
        return true;
    }();
    (void)done;
}

/// Per thread, the bytes of heap faulted in by prefaultHeap and not yet taken by leaves.
class HeapReserve {
public:
    /// Before `bytes` are allocated on this thread: fault in a block when the reserve is short.
    void take(std::size_t bytes)
    {
        const int mode = leafPrefaultMode();
        if (mode == 0) return;
        std::size_t& left = mLeft.local();
        if (left < bytes) {
            prefaultHeap(kBlock, mode == 2);
            left = kBlock;
        }
        left -= bytes;
    }

private:
    static constexpr std::size_t kBlock = std::size_t(16) << 20; // about 7400 leaves; 7 huge pages
    tbb::enumerable_thread_specific<std::size_t> mLeft{std::size_t(0)};
};

/// Float grids built from frames given in order, eight (one leaf deep) at a time: the grids
/// volume::FieldWriter builds (the same leaves, values, active states, tiles after pruning,
/// value_min/value_max and errors), for several fields of the same frames at once. The
/// caller writes each frame's values straight into the slab (frame()), and one parallel pass
/// per slab writes every field's leaf of a block in the leaf's own order (x, then y, then the
/// 8 frames; no fill before, no per-voxel tree call; a whole block by 8 x 8 transposes in
/// AVX2) and its mask word by word. Leaves are allocated in that pass by the thread that
/// fills them; a block with no non-zero voxel keeps its leaf for the next slab.
class FloatFieldsWriter {
public:
    using LeafT = openvdb::FloatTree::LeafNodeType;

    FloatFieldsWriter(const volume::CubeInfo& info, std::vector<std::string> names, FieldLeafStock::Impl* stock)
        : mInfo(info), mW(info.width), mH(info.height), mBx((mW + 7) / 8), mBy((mH + 7) / 8), mNames(std::move(names)),
          mStock(stock)
    {
        const std::size_t frame = std::size_t(mW) * mH;
        checkMemory(double(frame) * double(mNames.size()) * 8 * sizeof(float),
                    printable(mInfo.source) + ": eight " + std::to_string(mW) + "x" + std::to_string(mH) +
                        " frames of " + std::to_string(mNames.size()) + " field(s)");
        for (const auto& n : mNames) {
            mSlabs.emplace_back(frame * 8);
            mGrids.push_back(openvdb::FloatGrid::create(0.0f));
            mGrids.back()->setName(n);
        }
        mMin.assign(mNames.size(), std::numeric_limits<double>::infinity());
        mMax.assign(mNames.size(), -std::numeric_limits<double>::infinity());
        mPool.resize(std::size_t(mBx) * mBy * mNames.size());
        if (leafPrefaultMode() != 0) raiseMallocThresholds();
    }

    /// Where field f's values of the frame `ahead` frames after the next go (width*height
    /// floats, row-major); the next frame and those ahead must lie in one slab of 8.
    float* frame(std::size_t f, int ahead = 0)
    {
        if (mInSlab + ahead >= 8) throw std::logic_error("FloatFieldsWriter::frame: beyond the slab");
        return mSlabs[f].data() + std::size_t(mInSlab + ahead) * mW * mH;
    }

    /// The next frame's values are written.
    void commit()
    {
        ++mInSlab;
        ++mAdded;
        if (mInSlab == 8) flush();
    }

    /// Adds the finished grids (with the cube's transform) to `cube`.
    void finishInto(volume::Cube& cube)
    {
        flush();
        for (std::size_t f = 0; f < mGrids.size(); ++f) {
            auto& g = mGrids[f];
            // Prune (tolerance 0) changes a tree only where a leaf is constant (every voxel active,
            // one value; a leaf with none active is never added) and then the nodes above it: where
            // no leaf was, it is skipped (it would read all the leaves, 4 bytes a voxel, again).
            if (mMaybePrunable) openvdb::tools::prune(g->tree());
            if (mAdded == 0) mMin[f] = mMax[f] = 0;
            g->insertMeta("value_min", openvdb::DoubleMetadata(mMin[f]));
            g->insertMeta("value_max", openvdb::DoubleMetadata(mMax[f]));
            g->setTransform(volume::cubeTransform(mInfo));
            volume::setGrid(cube, g);
        }
        if (mStock) // the leaves of the last slab's empty blocks, for the next computation
            for (auto& leaf : mPool)
                if (leaf) mStock->leaves.push_back(std::move(leaf));
    }

private:
    struct BlockResult {
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        long bad = -1; ///< index (z, y, x order) of the first non-finite value, or -1
        bool any = false; ///< a non-zero voxel: the leaf is kept
        bool constant = false; ///< every voxel active and of one value: prune makes it a tile
    };
    volume::CubeInfo mInfo;
    int mW, mH, mBx, mBy;
    std::vector<std::string> mNames;
    std::vector<std::vector<float>> mSlabs; ///< per field: 8 frames
    std::vector<openvdb::FloatGrid::Ptr> mGrids;
    std::vector<double> mMin, mMax;
    std::vector<std::unique_ptr<LeafT>> mPool; ///< per block and field: a leaf to fill, or null
    int mInSlab = 0, mAdded = 0;
    HeapReserve mReserve;
    FieldLeafStock::Impl* mStock; ///< leaves to take before allocating, or null
    bool mMaybePrunable = false; ///< a constant leaf was added (to any grid)
    /// Heap bytes of one leaf: the node and its buffer, each with malloc's header.
    static constexpr std::size_t kLeafHeapBytes = sizeof(LeafT) + sizeof(float) * LeafT::SIZE + 32;

    /// Fills `leaf` (origin set) from field f's slab at block (x0, y0): every voxel written,
    /// zero voxels inactive (and +0), as SlabBuilder does.
    void fill(std::size_t f, int x0, int y0, int n, LeafT& leaf, BlockResult& res) const
    {
        if (n == 8 && x0 + 8 <= mW && y0 + 8 <= mH && haveAvx2() &&
            fillFull(mSlabs[f].data() + std::size_t(y0) * mW + std::size_t(x0), std::size_t(mW) * mH, mW, leaf, res))
            return;
        fillScalar(f, x0, y0, n, leaf, res);
    }

    /// fill of a whole block (8 x 8 voxels, 8 frames) at `v` (its voxel (0, 0, 0) in the slab), an
    /// 8 x 8 transpose a row: frame z's 8 voxels of row y, one vector each, become voxel x's 8
    /// frames. The same leaf, mask and range as fillScalar, where it serves: false (the leaf
    /// left for fillScalar) if the block holds a value that is not finite (fillScalar reports
    /// the first) or a -0 (whose sign in the range would depend on the order of the min).
    /// Without -0 and NaN every order of min and max gives the same bits.
    __attribute__((target("avx2"))) static bool fillFull(const float* v, std::size_t frameSize, int W, LeafT& leaf,
                                                          BlockResult& res)
    {
        float* data = leaf.buffer().data();
        const __m256 fmax = _mm256_set1_ps(std::numeric_limits<float>::max());
        const __m256 absMask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff));
        const __m256i negZero = _mm256_set1_epi32(std::int32_t(0x80000000u));
        const __m256 zero = _mm256_setzero_ps();
        __m256 lo = _mm256_set1_ps(std::numeric_limits<float>::infinity());
        __m256 hi = _mm256_set1_ps(-std::numeric_limits<float>::infinity());
        __m256 finite = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
        __m256i negz = _mm256_setzero_si256();
        std::uint64_t words[8] = {};
        for (int y = 0; y < 8; ++y) {
            const float* row = v + std::size_t(y) * W;
            __m256 r[8];
            for (int z = 0; z < 8; ++z) {
                r[z] = _mm256_loadu_ps(row + std::size_t(z) * frameSize);
                finite = _mm256_and_ps(finite, _mm256_cmp_ps(_mm256_and_ps(r[z], absMask), fmax, _CMP_LE_OQ));
                negz = _mm256_or_si256(negz, _mm256_cmpeq_epi32(_mm256_castps_si256(r[z]), negZero));
                lo = _mm256_min_ps(r[z], lo);
                hi = _mm256_max_ps(r[z], hi);
            }
            // Transpose: lane x of c[x] ... c[x] holds voxel x's frames 0..7.
            const __m256 t0 = _mm256_unpacklo_ps(r[0], r[1]), t1 = _mm256_unpackhi_ps(r[0], r[1]);
            const __m256 t2 = _mm256_unpacklo_ps(r[2], r[3]), t3 = _mm256_unpackhi_ps(r[2], r[3]);
            const __m256 t4 = _mm256_unpacklo_ps(r[4], r[5]), t5 = _mm256_unpackhi_ps(r[4], r[5]);
            const __m256 t6 = _mm256_unpacklo_ps(r[6], r[7]), t7 = _mm256_unpackhi_ps(r[6], r[7]);
            const __m256 u0 = _mm256_shuffle_ps(t0, t2, 0x44), u1 = _mm256_shuffle_ps(t0, t2, 0xee);
            const __m256 u2 = _mm256_shuffle_ps(t1, t3, 0x44), u3 = _mm256_shuffle_ps(t1, t3, 0xee);
            const __m256 u4 = _mm256_shuffle_ps(t4, t6, 0x44), u5 = _mm256_shuffle_ps(t4, t6, 0xee);
            const __m256 u6 = _mm256_shuffle_ps(t5, t7, 0x44), u7 = _mm256_shuffle_ps(t5, t7, 0xee);
            const __m256 c[8] = {_mm256_permute2f128_ps(u0, u4, 0x20), _mm256_permute2f128_ps(u1, u5, 0x20),
                                 _mm256_permute2f128_ps(u2, u6, 0x20), _mm256_permute2f128_ps(u3, u7, 0x20),
                                 _mm256_permute2f128_ps(u0, u4, 0x31), _mm256_permute2f128_ps(u1, u5, 0x31),
                                 _mm256_permute2f128_ps(u2, u6, 0x31), _mm256_permute2f128_ps(u3, u7, 0x31)};
            for (int x = 0; x < 8; ++x) {
                const __m256 on = _mm256_cmp_ps(c[x], zero, _CMP_NEQ_UQ);
                _mm256_storeu_ps(data + ((x << 6) | (y << 3)), _mm256_and_ps(on, c[x]));
                words[x] |= std::uint64_t(unsigned(_mm256_movemask_ps(on))) << (y << 3);
            }
        }
        if (_mm256_movemask_ps(finite) != 0xff || _mm256_movemask_epi8(negz) != 0) return false;
        alignas(32) float l[8], h[8];
        _mm256_store_ps(l, lo);
        _mm256_store_ps(h, hi);
        double dlo = res.lo, dhi = res.hi;
        for (int i = 0; i < 8; ++i) {
            dlo = std::min<double>(dlo, l[i]);
            dhi = std::max<double>(dhi, h[i]);
        }
        auto& mask = leaf.getValueMask();
        std::uint64_t all = 0;
        for (int x = 0; x < 8; ++x) {
            mask.template getWord<std::uint64_t>(x) = words[x];
            all |= words[x];
        }
        res.lo = dlo;
        res.hi = dhi;
        res.bad = -1;
        res.any = all != 0;
        return true;
    }

    void fillScalar(std::size_t f, int x0, int y0, int n, LeafT& leaf, BlockResult& res) const
    {
        const std::size_t frameSize = std::size_t(mW) * mH;
        const float* slab = mSlabs[f].data();
        const int w = std::min(8, mW - x0), h = std::min(8, mH - y0);
        float* data = leaf.buffer().data();
        auto& mask = leaf.getValueMask();
        double lo = res.lo, hi = res.hi;
        bool any = false;
        long bad = -1;
        for (int x = 0; x < 8; ++x) {
            std::uint64_t word = 0;
            for (int y = 0; y < 8; ++y) {
                float* d = data + ((x << 6) | (y << 3));
                if (x >= w || y >= h) {
                    std::fill(d, d + 8, 0.0f);
                    continue;
                }
                const float* v = slab + std::size_t(y0 + y) * mW + std::size_t(x0 + x);
                int z = 0;
                for (; z < n; ++z) {
                    const float a = v[std::size_t(z) * frameSize];
                    if (!std::isfinite(a)) {
                        const long at = (long(z) * mH + (y0 + y)) * mW + (x0 + x);
                        if (bad < 0 || at < bad) bad = at;
                    }
                    lo = std::min<double>(lo, a);
                    hi = std::max<double>(hi, a);
                    const bool on = a != 0.0f;
                    d[z] = on ? a : 0.0f;
                    word |= std::uint64_t(on) << ((y << 3) | z);
                    any = any || on;
                }
                for (; z < 8; ++z) d[z] = 0.0f;
            }
            mask.template getWord<std::uint64_t>(x) = word;
        }
        res.lo = lo;
        res.hi = hi;
        res.bad = bad;
        res.any = any;
    }

    static std::unique_ptr<LeafT> newLeaf()
    {
        std::unique_ptr<LeafT> leaf(new LeafT(openvdb::PartialCreate(), openvdb::Coord(0), 0.0f, false));
        leaf->buffer().allocate();
        return leaf;
    }

    void flush()
    {
        if (mInSlab == 0) return;
        const int z0 = mAdded - mInSlab, n = mInSlab;
        const std::size_t F = mNames.size(), B = std::size_t(mBx) * mBy;
        if (mStock) // leaves faulted in already (every voxel and mask word is written again)
            for (auto& leaf : mPool)
                if (!leaf && !mStock->leaves.empty()) {
                    leaf = std::move(mStock->leaves.back());
                    mStock->leaves.pop_back();
                }
        if (mainHeapOnHugePages()) // its main heap is on huge pages: allocate from it
            for (auto& leaf : mPool)
                if (!leaf) leaf = newLeaf();
        std::vector<BlockResult> results(B * F);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, B, 4), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t b = r.begin(); b != r.end(); ++b) {
                const int x0 = int(b % std::size_t(mBx)) * 8, y0 = int(b / std::size_t(mBx)) * 8;
                for (std::size_t f = 0; f < F; ++f) {
                    // A leaf for a block whose last one went into a grid, allocated here, by the
                    // thread that fills it: its first touch (12 bytes a voxel for the three
                    // fields, most of the run's page faults) is shared by the threads, not
                    // made serially before the pass (unless on huge pages, above).
                    auto& slot = mPool[b * F + f];
                    if (!slot) {
                        mReserve.take(kLeafHeapBytes);
                        slot = newLeaf();
                    }
                    LeafT& leaf = *slot;
                    leaf.setOrigin(openvdb::Coord(x0, y0, z0));
                    BlockResult& res = results[b * F + f];
                    fill(f, x0, y0, n, leaf, res);
                    res.constant = res.lo == res.hi && leaf.getValueMask().isOn();
                }
            }
        });
        // Reduce in block order (deterministic); report the first bad voxel in (z, y, x) order
        // of the first field that has one.
        for (std::size_t f = 0; f < F; ++f) {
            long bad = -1;
            for (std::size_t b = 0; b < B; ++b) {
                const BlockResult& res = results[b * F + f];
                if (res.bad >= 0 && (bad < 0 || res.bad < bad)) bad = res.bad;
                mMin[f] = std::min(mMin[f], res.lo);
                mMax[f] = std::max(mMax[f], res.hi);
            }
            if (bad >= 0) {
                const int x = int(bad % mW), y = int((bad / mW) % mH), z = int(bad / (long(mW) * mH));
                const float v = mSlabs[f][std::size_t(z) * mW * mH + std::size_t(y) * mW + x];
                throw ValueError(printable(mInfo.source) + ": " + (std::isnan(v) ? "NaN" : "Inf") + " in field '" +
                                 mNames[f] + "' at voxel (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
                                 std::to_string(z0 + z) + "); expected finite values");
            }
        }
        for (std::size_t f = 0; f < F; ++f) {
            auto& tree = mGrids[f]->tree();
            for (std::size_t b = 0; b < B; ++b)
                if (results[b * F + f].any) {
                    mMaybePrunable = mMaybePrunable || results[b * F + f].constant;
                    tree.addLeaf(mPool[b * F + f].release());
                }
        }
        mInSlab = 0;
    }
};

/// Frames [t0, t1] of a colour grid into `out` (frame-major, 3 floats a pixel): the values
/// volume::readFrames gives (a leaf's buffer where there is a leaf, else the tile or the
/// background), each 8x8 column of leaves visited once per leaf depth, a leaf's buffer read
/// through its pointer (not voxel by voxel through the tree) and written row by row.
void readColourFrames(const openvdb::Vec3fGrid& grid, int W, int H, int t0, int t1, std::vector<float>& out)
{
    using LeafT = openvdb::Vec3fGrid::TreeType::LeafNodeType;
    const int bx = (W + 7) / 8, by = (H + 7) / 8;
    const std::size_t frameSize = std::size_t(W) * H * 3;
    out.resize(frameSize * std::size_t(t1 - t0 + 1));
    float* const dst = out.data();
    tbb::parallel_for(tbb::blocked_range<int>(0, bx * by, 8), [&](const tbb::blocked_range<int>& r) {
        auto acc = grid.getConstAccessor();
        for (int b = r.begin(); b != r.end(); ++b) {
            const int x0 = (b % bx) * 8, y0 = (b / bx) * 8;
            const int xe = std::min(x0 + 8, W), ye = std::min(y0 + 8, H);
            for (int z0 = t0 & ~7; z0 <= t1; z0 += 8) {
                const int za = std::max(z0, t0), zb = std::min(z0 + 7, t1);
                const LeafT* leaf = acc.probeConstLeaf(openvdb::Coord(x0, y0, z0));
                const openvdb::Vec3f* data = leaf ? leaf->buffer().data() : nullptr;
                if (data && xe - x0 == 8 && ye - y0 == 8) {
                    // A whole leaf, read in its own order (x, y, then z: 6 KB straight through)
                    // and written 16 bytes a voxel: each store's fourth float lands on the next
                    // voxel's first, which the next x (same thread, later) overwrites; the last
                    // x of a row, whose fourth float is the next block's, copies its three.
                    const float* src = data->asPointer();
                    for (int x = 0; x < 8; ++x)
                        for (int y = 0; y < 8; ++y) {
                            const float* s = src + std::size_t((x << 6) | (y << 3)) * 3;
                            float* o = dst + (std::size_t(y0 + y) * W + std::size_t(x0 + x)) * 3 +
                                       std::size_t(za - t0) * frameSize;
                            if (x < 7)
                                for (int z = za; z <= zb; ++z, o += frameSize)
                                    _mm_storeu_ps(o, _mm_loadu_ps(s + (z & 7) * 3));
                            else
                                for (int z = za; z <= zb; ++z, o += frameSize) {
                                    const float* v = s + (z & 7) * 3;
                                    o[0] = v[0];
                                    o[1] = v[1];
                                    o[2] = v[2];
                                }
                        }
                    continue;
                }
                for (int y = y0; y < ye; ++y)
                    for (int x = x0; x < xe; ++x) {
                        float* o = dst + (std::size_t(y) * W + x) * 3;
                        for (int z = za; z <= zb; ++z) {
                            const openvdb::Vec3f v = data ? data[((x & 7) << 6) | ((y & 7) << 3) | (z & 7)]
                                                          : acc.getValue(openvdb::Coord(x, y, z));
                            float* d = o + std::size_t(z - t0) * frameSize;
                            d[0] = v[0];
                            d[1] = v[1];
                            d[2] = v[2];
                        }
                    }
            }
        }
    });
}

/// Frame k of the colour field, linear RGB pre-smoothed in x and y, as CV_32FC3: prepare(lo,
/// hi) makes frames lo..hi (several at once, in parallel), get(k) hands one out.
class SmoothedFrames {
public:
    SmoothedFrames(const Cube& c, const FieldOptions& o)
        : mCube(c), mField(o.field.empty() ? c.defaultField() : o.field), mSigma(o.derivativeSigma)
    {
        if (c.fieldType(mField) != volume::FieldType::Vec3)
            throw ValueError(c.info.source + ": field '" + mField + "' is not a colour (vec3) field (orientation "
                             "needs colour; importance alone takes a float field: --fields importance)");
        mGrid = volume::vec3Grid(c, mField);
        const std::size_t slab = std::size_t(c.info.width) * c.info.height * std::size_t(std::min(8, c.info.depth)) * 3;
        checkMemory(double(slab) * sizeof(float), printable(c.info.source) + ": " +
                                                      std::to_string(std::min(8, c.info.depth)) + " dense frame(s) of " +
                                                      std::to_string(c.info.width) + "x" + std::to_string(c.info.height));
    }
    /// The largest |component| of the field (its recorded range), 1 for an all-zero field.
    double peakMagnitude() const
    {
        for (const auto& f : mCube.fields())
            if (f.name == mField && f.rangeKnown) {
                const double m = std::max(std::abs(f.min), std::abs(f.max));
                if (m > 0 && std::isfinite(m)) return m;
            }
        return 1.0;
    }
    /// Frames lo..hi are made (those before lo let go). Called with increasing lo and hi.
    void prepare(int lo, int hi)
    {
        while (!mCache.empty() && mCache.begin()->first < lo) {
            mSpare.push_back(mCache.begin()->second);
            mCache.erase(mCache.begin());
        }
        const int W = mCube.info.width, H = mCube.info.height;
        for (int k = lo; k <= hi;) {
            if (mCache.count(k)) {
                ++k;
                continue;
            }
            // The frames of k's slab still to make (frames that share leaves are read together),
            // blurred straight from the slab (a copy where the sigma is 0).
            const int slab = k & ~7;
            if (slab != mSlabStart) {
                readColourFrames(*mGrid, W, H, slab, std::min(mCube.info.depth, slab + 8) - 1, mSlab);
                mSlabStart = slab;
            }
            std::vector<int> ks;
            for (; k <= hi && (k & ~7) == slab; ++k)
                if (!mCache.count(k)) ks.push_back(k);
            std::vector<cv::Mat> out(ks.size());
            for (auto& m : out) {
                if (!mSpare.empty()) m = mSpare.back(), mSpare.pop_back(); // keeps its memory
                m.create(H, W, CV_32FC3);
            }
            forFrameBands(int(ks.size()), H, detail::gaussianBlurBands(W, H), [&](int i, int y0, int y1) {
                const float* src = mSlab.data() + std::size_t(ks[std::size_t(i)] - slab) * W * H * 3;
                detail::gaussianBlurBand(cv::Mat(H, W, CV_32FC3, const_cast<float*>(src)), out[std::size_t(i)],
                                         mSigma, y0, y1);
            });
            for (std::size_t i = 0; i < ks.size(); ++i) mCache.emplace(ks[i], out[i]);
        }
    }
    /// Frame k, made by the last prepare (any number of threads may read it).
    const cv::Mat& get(int k) const
    {
        const auto it = mCache.find(k);
        if (it == mCache.end()) throw std::logic_error("SmoothedFrames::get: frame not prepared");
        return it->second;
    }

private:
    const Cube& mCube;
    std::string mField;
    double mSigma;
    openvdb::Vec3fGrid::Ptr mGrid;
    std::map<int, cv::Mat> mCache;
    std::vector<cv::Mat> mSpare;
    std::vector<float> mSlab;
    int mSlabStart = -1;
};

void checkCube(const Cube& c)
{
    if (c.info.width < 1 || c.info.height < 1 || c.info.depth < 1)
        throw ValueError(c.info.source + ": cube is empty");
}

} // namespace

FieldLeafStock::FieldLeafStock() : mImpl(std::make_unique<Impl>()) {}
FieldLeafStock::~FieldLeafStock() = default;

std::size_t FieldLeafStock::size() const { return mImpl->leaves.size(); }

void FieldLeafStock::recycle(volume::Cube&& cube)
{
    const auto& set = cube.grids();
    if (set && set.use_count() == 1)
        for (auto& g : set->grids) {
            if (!g || g.use_count() != 1) continue; // held elsewhere too
            const std::string name = g->getName();
            if (name != kImportanceField && name != kOrientationField && name != kCoherenceField) continue;
            const auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(g);
            if (!grid) continue;
            std::vector<openvdb::FloatTree::LeafNodeType*> leaves;
            grid->tree().stealNodes(leaves);
            for (auto* leaf : leaves) {
                std::unique_ptr<openvdb::FloatTree::LeafNodeType> owned(leaf);
                if (!owned->buffer().empty()) mImpl->leaves.push_back(std::move(owned)); // in memory, not on disk
            }
        }
    cube = volume::Cube();
}

namespace {

/// One sweep for both fields: per frame the channels [|grad|, Jxx, Jxy, Jyy] are formed from
/// the same smoothed frames and gradients, blurred in space together and in time together.
void computeFields(Cube& cube, bool importance, bool orientation, const FieldOptions& o,
                   const ProgressFn& progress, FieldLeafStock::Impl* stock)
{
    checkCube(cube);
    const int D = cube.info.depth, W = cube.info.width, H = cube.info.height;
    SmoothedFrames frames(cube, o);
    // The structure tensor counts as flat below 1e-10 of the field's peak magnitude squared
    // (for video in [0, 1]: 1e-10, as before), so that coherence, which is scale-free, does
    // not depend on the units of the field (issue 10).
    const double peak = frames.peakMagnitude();
    const double flatTrace = 1e-10 * peak * peak;
    // The grids in the order they are added to the cube: importance, orientation, coherence.
    std::vector<std::string> names;
    if (importance) names.push_back(kImportanceField);
    if (orientation) {
        names.push_back(kOrientationField);
        names.push_back(kCoherenceField);
    }
    FloatFieldsWriter out(cube.info, names, stock);
    const std::size_t fImp = 0, fAngle = importance ? 1 : 0, fCoh = fAngle + 1;
    cv::Mat raw; // the frame before its spatial blur, where the blur needs it whole
    // The frames' [|grad|, Jxx, Jxy, Jyy] (gradientRow), blurred into `all` (a recycled frame
    // keeps its memory) as the blur's passes ask for their rows: the unblurred frames are not
    // written out and read back. Frames side by side on the threads, each in few bands.
    auto produce = [&](int k0, int count, std::vector<cv::Mat>& all) {
        frames.prepare(std::max(0, k0 - 1), std::min(D - 1, k0 + count));
        auto rows = [&](int k) {
            const int a = std::max(0, k - 1), b = std::min(D - 1, k + 1);
            const cv::Mat &sa = frames.get(a), &s = frames.get(k), &sb = frames.get(b);
            const double dt = b > a ? 1.0 / double(b - a) : 0.0;
            return [&sa, &s, &sb, dt, W, H](int y, double* row) {
                const int yu = std::max(0, y - 1), yd = std::min(H - 1, y + 1);
                const double dy = yd > yu ? 1.0 / double(yd - yu) : 0.0;
                gradientRow(s.ptr<float>(y), s.ptr<float>(yu), s.ptr<float>(yd), sa.ptr<float>(y), sb.ptr<float>(y),
                            dy, dt, W, row);
            };
        };
        if (!detail::gaussianBlurRowsInBands(W, o.spatialSigma)) {
            for (int i = 0; i < count; ++i)
                detail::gaussianBlurRows(W, H, 4, rows(k0 + i), all[std::size_t(i)], o.spatialSigma, raw);
            return;
        }
        for (auto& m : all) m.create(H, W, CV_64FC4);
        forFrameBands(count, H, std::max(1, H / 32), [&](int i, int y0, int y1) {
            detail::gaussianBlurRowsBand(W, H, 4, rows(k0 + i), all[std::size_t(i)], o.spatialSigma, y0, y1);
        });
    };
    temporalSweep(D, o.temporalSigma, produce, [&](int j0, int n, const std::vector<Window>& batch) {
        float* imp[kBatch] = {};
        float* angle[kBatch] = {};
        float* coh[kBatch] = {};
        for (int b = 0; b < n; ++b) {
            if (importance) imp[b] = out.frame(fImp, b);
            if (orientation) angle[b] = out.frame(fAngle, b), coh[b] = out.frame(fCoh, b);
        }
        // Rows in parallel; per row and output frame, the temporal sum of the row's four channels
        // (in window order) and the per-pixel fields from it, four pixels at a time in registers.
        tbb::parallel_for(tbb::blocked_range<int>(0, H, 4), [&](const tbb::blocked_range<int>& rows) {
            std::vector<double> acc(std::size_t(W) * 4);
            for (int y = rows.begin(); y != rows.end(); ++y)
                for (int b = 0; b < n; ++b) {
                    const Window& win = batch[std::size_t(b)];
                    const std::size_t at = std::size_t(y) * W;
                    detail::finishWindow(win.src.data(), win.w.data(), win.src.size(), at * 4, std::size_t(W),
                                         flatTrace, imp[b] ? imp[b] + at : nullptr, angle[b] ? angle[b] + at : nullptr,
                                         coh[b] ? coh[b] + at : nullptr, acc.data());
                }
        });
        for (int b = 0; b < n; ++b) {
            out.commit();
            reportProgress(progress, j0 + b + 1, D);
        }
    });
    out.finishInto(cube);
}

} // namespace

void computeImportance(Cube& cube, const FieldOptions& o, const ProgressFn& progress, FieldLeafStock* stock)
{
    const std::string field = o.field.empty() ? cube.defaultField() : o.field;
    if (cube.hasField(field) && cube.fieldType(field) == volume::FieldType::Float) {
        // a scalar (a volume's density): the same definition for its one channel (issue 14)
        checkCube(cube);
        addScalarImportance(cube, field, kImportanceField, o, progress);
        return;
    }
    computeFields(cube, true, false, o, progress, stock ? stock->impl() : nullptr);
}

void computeOrientation(Cube& cube, const FieldOptions& o, const ProgressFn& progress, FieldLeafStock* stock)
{
    computeFields(cube, false, true, o, progress, stock ? stock->impl() : nullptr);
}

void computeImportanceAndOrientation(Cube& cube, const FieldOptions& o, const ProgressFn& progress,
                                     FieldLeafStock* stock)
{
    computeFields(cube, true, true, o, progress, stock ? stock->impl() : nullptr);
}

} // namespace cubist::analysis
