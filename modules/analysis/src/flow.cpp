#include <cubist/analysis/flow.h>
#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/srgb.h>
#include <cubist/core/text.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <immintrin.h>
#include <limits>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/Statistics.h>
#include <openvdb/tree/ValueAccessor.h>
#include <stdexcept>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <sys/mman.h>

namespace cubist::analysis {

FlowMethod parseFlowMethod(const std::string& s)
{
    if (s == "dis") return FlowMethod::Dis;
    if (s == "farneback") return FlowMethod::Farneback;
    if (s == "isodensity") return FlowMethod::IsoDensity;
    throw ValueError("FlowOptions::method '" + printable(s) + "': expected dis, farneback or isodensity");
}

const char* toString(FlowMethod m)
{
    switch (m) {
    case FlowMethod::Dis: return "dis";
    case FlowMethod::Farneback: return "farneback";
    case FlowMethod::IsoDensity: return "isodensity";
    }
    return "?";
}

FlowConfidence parseFlowConfidence(const std::string& s)
{
    if (s == "none") return FlowConfidence::None;
    if (s == "change") return FlowConfidence::Change;
    if (s == "change+structure") return FlowConfidence::ChangeAndStructure;
    throw ValueError("FlowOptions::confidence '" + printable(s) + "': expected none, change or change+structure");
}

const char* toString(FlowConfidence c)
{
    switch (c) {
    case FlowConfidence::None: return "none";
    case FlowConfidence::Change: return "change";
    case FlowConfidence::ChangeAndStructure: return "change+structure";
    }
    return "?";
}

namespace {

/// Frames smaller than this in x or y are padded to it (edges repeated) before the flow is
/// computed, and the flow is cropped back: DIS needs a patch (8 pixels) and a pyramid level
/// of at least 12 pixels, Farneback a polynomial neighbourhood.
constexpr int kMinFlowSide = 16;
/// DIS keeps refinement state for ten pyramid levels (0..9).
constexpr int kDisMaxScale = 9;
/// The change confidence's box: the static background is the frame difference
/// box-filtered over 15x15.
constexpr int kChangeBox = 15;
/// The noise estimate's windows and the fraction of them (the flattest) it reads.
constexpr int kNoiseWindow = 16;
constexpr double kNoiseQuantile = 0.1;
/// Structure: the 15x15 mean of |grad|^2 (central differences, levels^2) against sigma^2:
/// 0 below 2 sigma^2, 1 above 4 (white noise alone gives sigma^2).
constexpr double kStructureLow = 2, kStructureHigh = 4;
/// Frames read and flows stored together: one leaf (8 voxels) deep.
constexpr int kSlab = 8;
constexpr float kMaxFloat = std::numeric_limits<float>::max();

/// m ? a : b on the bit patterns, without a branch: the loops below vectorise with it, where
/// under the default -ftrapping-math a float ?: keeps them scalar. The same values.
inline float pick(bool m, float a, float b)
{
    std::uint32_t ua, ub;
    std::memcpy(&ua, &a, 4);
    std::memcpy(&ub, &b, 4);
    const std::uint32_t k = 0u - std::uint32_t(m), r = (ua & k) | (ub & ~k);
    float f;
    std::memcpy(&f, &r, 4);
    return f;
}

/// lo = min(lo, v[0 .. n-1]), hi = max(hi, ...) for finite v without -0 (so that the order of
/// the comparisons does not matter).
inline void rangeOf(const float* v, int n, float& lo, float& hi)
{
    __m128 l = _mm_set1_ps(lo), h = _mm_set1_ps(hi);
    int i = 0;
    for (; i + 4 <= n; i += 4) {
        const __m128 x = _mm_loadu_ps(v + i);
        l = _mm_min_ps(l, x);
        h = _mm_max_ps(h, x);
    }
    alignas(16) float ls[4], hs[4];
    _mm_store_ps(ls, l);
    _mm_store_ps(hs, h);
    for (int k = 0; k < 4; ++k) {
        lo = std::min(lo, ls[k]);
        hi = std::max(hi, hs[k]);
    }
    for (; i < n; ++i) {
        lo = std::min(lo, v[i]);
        hi = std::max(hi, v[i]);
    }
}

/// Linear values at which the nearest 8-bit sRGB code steps from c to c + 1 (and +inf after
/// 255), and for each of 16384 equal buckets of [0, 1) the code at its lower end: the codes
/// step at least 3e-4 apart (checked), more than a bucket, so a bucket holds at most one step
/// and one comparison gives the code (as encodeSrgb does, but exact for values within float
/// rounding of a midpoint), without a pow, a search or a data-dependent branch per pixel.
struct SrgbEncoder {
    static constexpr int kBuckets = 16384;
    std::array<float, 256> steps{};
    /// kBuckets codes and 4 bytes of padding: the AVX2 read takes 4 bytes at each bucket.
    std::array<std::uint8_t, kBuckets + 4> start{};
    SrgbEncoder()
    {
        for (int c = 0; c < 255; ++c) steps[c] = float(srgbToLinear((c + 0.5) / 255.0));
        steps[255] = std::numeric_limits<float>::infinity();
        for (int c = 1; c < 255; ++c)
            if (!(steps[c] - steps[c - 1] >= 1.0f / kBuckets))
                throw std::logic_error("sRGB encoder: codes " + std::to_string(c - 1) + " and " + std::to_string(c) +
                                       " step within one bucket; expected at most one step per bucket");
        for (int i = 0; i < kBuckets; ++i)
            start[i] = std::uint8_t(std::upper_bound(steps.begin(), steps.begin() + 255, float(i) / kBuckets) - steps.begin());
    }
    /// The number of steps at or below v: the nearest code (NaN and v >= 1 give 255). v * 16384
    /// is exact, so the bucket is exact.
    std::uint8_t operator()(float v) const
    {
        if (!(v < 1.0f)) return 255;
        const int c = start[v > 0.0f ? std::size_t(v * kBuckets) : 0];
        return std::uint8_t(c + (steps[c] <= v));
    }
};
const SrgbEncoder& srgbEncoder()
{
    static const SrgbEncoder e;
    return e;
}

/// Whether the grey read may use AVX2: the CPU has it and CUBIST_SIMD (as for the renderer)
/// does not ask for sse2 or scalar, so that the tests can compare the two versions' bits.
bool greyAvx2()
{
    const char* env = std::getenv("CUBIST_SIMD");
    const std::string want = env ? env : "";
    if (want == "scalar" || want == "sse2") return false;
    static const bool yes = [] {
        __builtin_cpu_init();
        return __builtin_cpu_supports("avx2") != 0;
    }();
    return yes;
}

/// SrgbEncoder's operator() on 8 lanes, the same comparisons in the same order (and no fused
/// multiply-add: target avx2 alone): the same codes, in the low byte of each 32-bit lane.
__attribute__((target("avx2"))) inline __m256i encodeSrgb8(const SrgbEncoder& e, __m256 v)
{
    const __m256 below1 = _mm256_cmp_ps(v, _mm256_set1_ps(1.0f), _CMP_LT_OQ); // false for NaN
    const __m256 above0 = _mm256_cmp_ps(v, _mm256_setzero_ps(), _CMP_GT_OQ);
    // v * 16384 is exact and below 16384 inside (0, 1): truncated, the bucket; elsewhere 0.
    const __m256i bucket = _mm256_and_si256(_mm256_cvttps_epi32(_mm256_mul_ps(v, _mm256_set1_ps(float(SrgbEncoder::kBuckets)))),
                                            _mm256_castps_si256(_mm256_and_ps(below1, above0)));
    __m256i c = _mm256_and_si256(_mm256_i32gather_epi32(reinterpret_cast<const int*>(e.start.data()), bucket, 1),
                                 _mm256_set1_epi32(0xff));
    const __m256 step = _mm256_i32gather_ps(e.steps.data(), c, 4);
    c = _mm256_sub_epi32(c, _mm256_castps_si256(_mm256_cmp_ps(step, v, _CMP_LE_OQ))); // + (steps[c] <= v)
    return _mm256_blendv_epi8(_mm256_set1_epi32(255), c, _mm256_castps_si256(below1));
}

/// The low bytes of 8 lanes as 8 bytes, lane 0 first.
__attribute__((target("avx2"))) inline std::uint64_t lowBytes8(__m256i c)
{
    const __m256i pick = _mm256_setr_epi8(0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, //
                                          0, 4, 8, 12, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1);
    const __m256i b = _mm256_shuffle_epi8(c, pick);
    return std::uint64_t(std::uint32_t(_mm_cvtsi128_si32(_mm256_castsi256_si128(b)))) |
           std::uint64_t(std::uint32_t(_mm_cvtsi128_si32(_mm256_extracti128_si256(b, 1)))) << 32;
}

/// The luma of 8 Vec3f voxels (24 floats from p) in 8 lanes: (0.2126 r + 0.7152 g) + 0.0722 b,
/// as the scalar luma, after the usual three-way de-interleave of 128-bit halves.
__attribute__((target("avx2"))) inline __m256 luma8(const float* p)
{
    __m256 m03 = _mm256_castps128_ps256(_mm_loadu_ps(p)), m14 = _mm256_castps128_ps256(_mm_loadu_ps(p + 4)),
           m25 = _mm256_castps128_ps256(_mm_loadu_ps(p + 8));
    m03 = _mm256_insertf128_ps(m03, _mm_loadu_ps(p + 12), 1);
    m14 = _mm256_insertf128_ps(m14, _mm_loadu_ps(p + 16), 1);
    m25 = _mm256_insertf128_ps(m25, _mm_loadu_ps(p + 20), 1);
    const __m256 xy = _mm256_shuffle_ps(m14, m25, _MM_SHUFFLE(2, 1, 3, 2));
    const __m256 yz = _mm256_shuffle_ps(m03, m14, _MM_SHUFFLE(1, 0, 2, 1));
    const __m256 r = _mm256_shuffle_ps(m03, xy, _MM_SHUFFLE(2, 0, 3, 0));
    const __m256 g = _mm256_shuffle_ps(yz, xy, _MM_SHUFFLE(3, 1, 2, 0));
    const __m256 b = _mm256_shuffle_ps(yz, m25, _MM_SHUFFLE(3, 0, 3, 1));
    return _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(0.2126f), r), _mm256_mul_ps(_mm256_set1_ps(0.7152f), g)),
                         _mm256_mul_ps(_mm256_set1_ps(0.0722f), b));
}

/// One leaf's w x h columns (x, then y; each column the leaf's 8 voxels in z) as grey codes:
/// frame z's pixel (x0 + x, y0 + y) at base[z][y * step + x], z < n. Vec3f voxels: their
/// luma; float voxels: (v - offset) * scale.
__attribute__((target("avx2"))) void greyLeafAvx2(const openvdb::Vec3f* data, int w, int h, int n, std::uint8_t* const* base,
                                                  std::size_t step, const SrgbEncoder& e, float, float)
{
    for (int x = 0; x < w; ++x)
        for (int y = 0; y < h; ++y) {
            const std::uint64_t codes = lowBytes8(encodeSrgb8(e, luma8(reinterpret_cast<const float*>(data + ((x << 6) | (y << 3))))));
            const std::size_t o = std::size_t(y) * step + std::size_t(x);
            for (int z = 0; z < n; ++z) base[z][o] = std::uint8_t(codes >> (8 * z));
        }
}
__attribute__((target("avx2"))) void greyLeafAvx2(const float* data, int w, int h, int n, std::uint8_t* const* base,
                                                  std::size_t step, const SrgbEncoder& e, float offset, float scale)
{
    const __m256 off = _mm256_set1_ps(offset), sc = _mm256_set1_ps(scale);
    for (int x = 0; x < w; ++x)
        for (int y = 0; y < h; ++y) {
            const __m256 v = _mm256_mul_ps(_mm256_sub_ps(_mm256_loadu_ps(data + ((x << 6) | (y << 3))), off), sc);
            const std::uint64_t codes = lowBytes8(encodeSrgb8(e, v));
            const std::size_t o = std::size_t(y) * step + std::size_t(x);
            for (int z = 0; z < n; ++z) base[z][o] = std::uint8_t(codes >> (8 * z));
        }
}

/// The coarsest pyramid level OpenCV's DIS builds for a w x h frame (its own formula, the
/// min term with its integer division), or -1 where it would build none.
int disCoarsestScale(int w, int h, int patch)
{
    const int lo = std::min(w, h) / patch, hi = std::max(w, h);
    if (lo < 1) return -1;
    const int a = int(std::log(hi / (4.0 * patch)) / std::log(2.0) + 0.5);
    const int b = int(std::log(double(lo)) / std::log(2.0));
    return std::min(a, b);
}

} // namespace

namespace {
/// A float field's stored range (value_min, value_max), else its voxels' and background's.
std::array<double, 2> floatRange(const volume::Cube& cube, const std::string& field)
{
    const auto g = volume::floatGrid(cube, field);
    if (auto m = g->getMetadata<openvdb::DoubleMetadata>("value_min")) return {m->value(), g->metaValue<double>("value_max")};
    const auto ex = openvdb::tools::minMax(g->tree());
    return {std::min<double>(ex.min(), g->background()), std::max<double>(ex.max(), g->background())};
}
} // namespace

std::array<double, 2> greyRange(const volume::Cube& cube, const std::string& field)
{
    if (cube.fieldType(field) != volume::FieldType::Float) return {0, 1};
    const auto r = floatRange(cube, field);
    if (std::isfinite(r[0]) && std::isfinite(r[1]) && r[1] > r[0] && (r[0] < 0 || r[1] > 1)) return r;
    return {0, 1};
}

namespace {

/// Reads frames of a colour (Vec3) or scalar field as 8-bit sRGB-encoded luma, straight from
/// the grid's leaves (no dense float frame), into PW x PH images whose pixels beyond W x H
/// repeat the last column and row.
class GreyReader {
public:
    GreyReader(const volume::Cube& cube, const std::string& field, int PW, int PH)
        : mW(cube.info.width), mH(cube.info.height), mD(cube.info.depth), mPW(PW), mPH(PH), mAvx2(greyAvx2())
    {
        const auto g = volume::findGrid(cube, field);
        mVec = openvdb::gridConstPtrCast<openvdb::Vec3fGrid>(g);
        mFloat = openvdb::gridConstPtrCast<openvdb::FloatGrid>(g);
        if (!mVec && !mFloat)
            throw ValueError(printable(cube.info.source) + ": field '" + printable(field) + "' is " + g->valueType() +
                             "; expected a float or vec3 field");
        if (mFloat) {
            const auto r = greyRange(cube, field);
            mOffset = float(r[0]);
            mScale = float(1.0 / (r[1] - r[0]));
        }
    }

    /// Frames t0 .. t0 + n - 1 (t0 a multiple of 8, n <= 8) into out[0 .. n-1].
    void read(int t0, int n, cv::Mat* out) const
    {
        for (int i = 0; i < n; ++i) out[i].create(mPH, mPW, CV_8UC1);
        if (mVec) readTyped(*mVec, t0, n, out);
        else readTyped(*mFloat, t0, n, out);
        if (mPW == mW && mPH == mH) return;
        for (int i = 0; i < n; ++i) {
            cv::Mat& g = out[i];
            for (int y = 0; y < mH; ++y) {
                std::uint8_t* row = g.ptr<std::uint8_t>(y);
                std::fill(row + mW, row + mPW, row[mW - 1]);
            }
            for (int y = mH; y < mPH; ++y) g.row(mH - 1).copyTo(g.row(y));
        }
    }

private:
    int mW, mH, mD, mPW, mPH;
    bool mAvx2; ///< greyLeafAvx2 for the leaves (the same codes)
    openvdb::Vec3fGrid::ConstPtr mVec;
    openvdb::FloatGrid::ConstPtr mFloat;
    float mOffset = 0, mScale = 1; ///< float fields: (v - offset) * scale

    static float luma(const openvdb::Vec3f& p) { return 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2]; }
    float luma(float v) const { return (v - mOffset) * mScale; }

    template <typename GridT>
    void readTyped(const GridT& grid, int t0, int n, cv::Mat* out) const
    {
        using LeafT = typename GridT::TreeType::LeafNodeType;
        const auto& enc = srgbEncoder();
        const int bx = (mW + 7) / 8, by = (mH + 7) / 8;
        tbb::parallel_for(tbb::blocked_range<int>(0, bx * by, 8), [&](const tbb::blocked_range<int>& r) {
            auto acc = grid.getConstAccessor();
            for (int b = r.begin(); b != r.end(); ++b) {
                const int x0 = (b % bx) * 8, y0 = (b / bx) * 8;
                const int xe = std::min(x0 + 8, mW), ye = std::min(y0 + 8, mH);
                const LeafT* leaf = acc.probeConstLeaf(openvdb::Coord(x0, y0, t0));
                // A leaf holds its voxels (z fastest: offset x * 64 + y * 8 + z); elsewhere a
                // tile or the background does.
                if (const auto* data = leaf ? leaf->buffer().data() : nullptr) {
                    // In the leaf's order (x, then y, then the n frames): one pass over it.
                    const std::size_t step = out[0].step;
                    std::uint8_t* base[kSlab];
                    for (int z = 0; z < n; ++z) base[z] = out[z].ptr<std::uint8_t>(y0) + x0;
                    if (mAvx2) {
                        greyLeafAvx2(data, xe - x0, ye - y0, n, base, step, enc, mOffset, mScale);
                        continue;
                    }
                    for (int x = 0; x < xe - x0; ++x)
                        for (int y = 0; y < ye - y0; ++y) {
                            const auto* v = data + ((x << 6) | (y << 3)); // 8 voxels in z
                            const std::size_t o = std::size_t(y) * step + std::size_t(x);
                            for (int z = 0; z < n; ++z) base[z][o] = enc(luma(v[z]));
                        }
                } else {
                    for (int z = 0; z < n; ++z)
                        for (int y = y0; y < ye; ++y) {
                            std::uint8_t* row = out[z].ptr<std::uint8_t>(y);
                            for (int x = x0; x < xe; ++x) row[x] = enc(luma(acc.getValue(openvdb::Coord(x, y, t0 + z))));
                        }
                }
            }
        });
    }
};

/// Immerkaer's noise estimate of the W x H part of an 8-bit frame: sqrt(pi/2) / 6 times the
/// mean |Laplacian-difference| (1 -2 1 / -2 4 -2 / 1 -2 1) over each 16x16 window's interior
/// pixels, at the window that kNoiseQuantile of the windows are flatter than; at least
/// kMinNoiseLevel.
double noiseLevel(const cv::Mat& g, int W, int H)
{
    if (W < 3 || H < 3) return kMinNoiseLevel;
    const int nx = (W + kNoiseWindow - 1) / kNoiseWindow, ny = (H + kNoiseWindow - 1) / kNoiseWindow;
    std::vector<double> level(std::size_t(nx) * ny, -1.0);
    tbb::parallel_for(0, ny, [&](int wy) {
        const int y0 = std::max(1, wy * kNoiseWindow), y1 = std::min(H - 1, (wy + 1) * kNoiseWindow);
        for (int wx = 0; wx < nx; ++wx) {
            const int x0 = std::max(1, wx * kNoiseWindow), x1 = std::min(W - 1, (wx + 1) * kNoiseWindow);
            if (x0 >= x1 || y0 >= y1) continue;
            long sum = 0;
            for (int y = y0; y < y1; ++y) {
                const std::uint8_t *u = g.ptr<std::uint8_t>(y - 1), *m = g.ptr<std::uint8_t>(y),
                                   *d = g.ptr<std::uint8_t>(y + 1);
                for (int x = x0; x < x1; ++x) {
                    const int v = int(u[x - 1]) - 2 * u[x] + u[x + 1] - 2 * (int(m[x - 1]) - 2 * m[x] + m[x + 1]) +
                                  int(d[x - 1]) - 2 * d[x] + d[x + 1];
                    sum += v < 0 ? -v : v;
                }
            }
            level[std::size_t(wy) * nx + wx] = double(sum) / (double(x1 - x0) * (y1 - y0));
        }
    });
    level.erase(std::remove(level.begin(), level.end(), -1.0), level.end());
    if (level.empty()) return kMinNoiseLevel;
    const auto q = level.begin() + std::ptrdiff_t(kNoiseQuantile * double(level.size()));
    std::nth_element(level.begin(), q, level.end());
    return std::max(kMinNoiseLevel, *q * std::sqrt(M_PI / 2) / 6);
}

/// The confidence of the flow from a to b (8-bit, PW x PH) at the W x H pixels, for noise
/// sigma, row by row: prepare() does the whole-frame filtering, row() the per-pixel part, so
/// that computeFlow applies it to the flow as it goes (no frame of confidences).
class Confidence {
public:
    explicit Confidence(const FlowOptions& o) : mO(o) {}

    void prepare(const cv::Mat& a, const cv::Mat& b, int W, int H, double sigma)
    {
        mW = W;
        mH = H;
        if (mO.confidence == FlowConfidence::None) return;
        // The 15x15 sum of |b - a| over the window's pixels inside the W x H frame (at most
        // 225 * 255: exact in 16 bits), compared as a mean over those pixels: at the frame's
        // edges the window is clipped, as in the static-background measure (replicating
        // the edge would weigh one pixel's noise up to 64 times).
        cv::absdiff(a(cv::Rect(0, 0, W, H)), b(cv::Rect(0, 0, W, H)), mDiff);
        cv::boxFilter(mDiff, mSum, CV_16U, cv::Size(kChangeBox, kChangeBox), cv::Point(-1, -1), false,
                      cv::BORDER_CONSTANT);
        if (int(mInsideX.size()) != W) {
            mInsideX.resize(std::size_t(W));
            for (int x = 0; x < W; ++x) mInsideX[std::size_t(x)] = inside(x, W);
        }
        mLo = float(mO.changeLow * sigma);
        mSpan = float((mO.changeHigh - mO.changeLow) * sigma);
        if (mO.confidence != FlowConfidence::ChangeAndStructure) return;
        // The structure tensor's trace: 15x15 mean of (I_x^2 + I_y^2) of frame a, central
        // differences (one-sided at the edges), in levels^2.
        mEnergy.create(a.rows, a.cols, CV_32F);
        tbb::parallel_for(0, a.rows, [&](int y) {
            const std::uint8_t *m = a.ptr<std::uint8_t>(y), *u = a.ptr<std::uint8_t>(std::max(0, y - 1)),
                               *d = a.ptr<std::uint8_t>(std::min(a.rows - 1, y + 1));
            const float sy = y == 0 || y == a.rows - 1 ? 1.0f : 0.5f;
            float* e = mEnergy.ptr<float>(y);
            for (int x = 0; x < a.cols; ++x) {
                const int xl = std::max(0, x - 1), xr = std::min(a.cols - 1, x + 1);
                const float gx = (float(m[xr]) - m[xl]) * (xr - xl == 2 ? 0.5f : 1.0f);
                const float gy = (float(d[x]) - u[x]) * (a.rows < 2 ? 0.0f : sy);
                e[x] = gx * gx + gy * gy;
            }
        });
        cv::boxFilter(mEnergy, mEnergy, CV_32F, cv::Size(kChangeBox, kChangeBox), cv::Point(-1, -1), true,
                      cv::BORDER_REPLICATE);
        const float s2 = float(sigma * sigma);
        mSlo = float(kStructureLow) * s2;
        mSspan = float(kStructureHigh - kStructureLow) * s2;
    }

    bool none() const { return mO.confidence == FlowConfidence::None; }

    /// Row y's W confidences into c (thread-safe after prepare). Loops of plain arithmetic, so
    /// that the compiler vectorises them (IEEE division and blends: the same values).
    void row(int y, float* c) const
    {
        if (none()) {
            std::fill(c, c + mW, 1.0f);
            return;
        }
        const std::uint16_t* s = mSum.ptr<std::uint16_t>(y);
        const int ny = inside(y, mH);
        const int* nx = mInsideX.data();
        const float lo = mLo, span = mSpan;
        for (int x = 0; x < mW; ++x) c[x] = float(s[x]) / float(ny * nx[x]) - lo;
        for (int x = 0; x < mW; ++x) {
            const float v = c[x], r = v / span;
            c[x] = pick(v <= 0, 0.0f, pick(v >= span, 1.0f, r));
        }
        if (mO.confidence != FlowConfidence::ChangeAndStructure) return;
        const float* e = mEnergy.ptr<float>(y);
        const float slo = mSlo, sspan = mSspan;
        for (int x = 0; x < mW; ++x) {
            const float v = e[x] - slo, r = v / sspan;
            c[x] *= pick(v <= 0, 0.0f, pick(v >= sspan, 1.0f, r));
        }
    }

private:
    const FlowOptions& mO;
    int mW = 0, mH = 0;
    std::vector<int> mInsideX; ///< pixels of the box inside the frame along x, per column
    cv::Mat mDiff, mSum, mEnergy;

    /// Pixels of the box centred at i that lie inside 0 .. n-1.
    static int inside(int i, int n) { return std::min(i + kChangeBox / 2, n - 1) - std::max(i - kChangeBox / 2, 0) + 1; }
    float mLo = 0, mSpan = 1, mSlo = 0, mSspan = 1;
};

/// Stores flows a slab of 8 frames at a time as a Vec3 grid (dx, dy, 1), as FieldWriter would
/// after pruning, but without building a leaf where a whole 8x8x8 block holds one value: such
/// a block becomes a tile, so that the static background, once its confidence is 0, is never
/// allocated voxel by voxel. Every other block's leaf is written once, in its own order (x,
/// then y, then the 8 frames), from the slab's dense flows: no fill before, no pass per frame
/// over the slab's leaves. Voxels inside the cube are active; value_min/value_max cover every
/// component of every voxel.
class FlowGridWriter {
public:
    using LeafT = openvdb::Vec3fTree::LeafNodeType;

    FlowGridWriter(int W, int H)
        : mW(W), mH(H), mBx((W + 7) / 8), mBy((H + 7) / 8), mBlocks(std::size_t(mBx) * mBy),
          mGrid(openvdb::Vec3fGrid::create(openvdb::Vec3f(0.0f)))
    {
        mGrid->setName(kFlowField);
    }

    /// Frames t0 .. t0 + n - 1 (t0 a multiple of 8, n <= 8, in order): flows[z] is frame
    /// t0 + z's, a CV_32FC2 flow of at least W x H. A block that is not a tile gets its leaf
    /// where it is stored, on whichever thread stores it: both cores fault the leaves in, and
    /// no leaf is allocated for a block that stays a tile.
    void addSlab(int t0, int n, const cv::Mat* const* flows)
    {
        tbb::parallel_for(tbb::blocked_range<int>(0, mBx * mBy, 8), [&](const tbb::blocked_range<int>& r) {
            for (int b = r.begin(); b != r.end(); ++b) store(mBlocks[b], b, t0, n, flows);
        });
        openvdb::tree::ValueAccessor<openvdb::Vec3fTree> acc(mGrid->tree());
        for (int b = 0; b < mBx * mBy; ++b) {
            Block& blk = mBlocks[b];
            if (!blk.tile) acc.addLeaf(blk.leaf.release());
            else // one value in all 512 voxels, all inside the cube (the leaf waits for the next slab)
                acc.addTile(1, openvdb::Coord((b % mBx) * 8, (b / mBx) * 8, t0),
                            openvdb::Vec3f(blk.first[0], blk.first[1], 1.0f), true);
        }
    }

    /// lo, hi: the least and greatest component of every voxel stored (the caller's: it has
    /// seen every flow).
    void finishInto(volume::Cube& cube, double lo, double hi)
    {
        openvdb::tools::prune(mGrid->tree());
        mGrid->insertMeta("value_min", openvdb::DoubleMetadata(lo));
        mGrid->insertMeta("value_max", openvdb::DoubleMetadata(hi));
        mGrid->setTransform(volume::cubeTransform(cube.info));
        volume::setGrid(cube, mGrid);
    }

private:
    struct Block {
        std::unique_ptr<LeafT> leaf; ///< the leaf being filled (made by store), kept while the block is a tile
        bool tile = false;           ///< the block is a tile of `first`
        cv::Vec2f first;
    };
    int mW, mH, mBx, mBy;
    std::vector<Block> mBlocks;
    openvdb::Vec3fGrid::Ptr mGrid;

    void store(Block& blk, int b, int t0, int n, const cv::Mat* const* flows) const
    {
        const int x0 = (b % mBx) * 8, y0 = (b / mBx) * 8;
        const int w = std::min(8, mW - x0), h = std::min(8, mH - y0);
        // Frame z's pixel (x0 + x, y0 + y) is at[z][y * step + x].
        const cv::Vec2f* at[kSlab] = {};
        for (int z = 0; z < n; ++z) at[z] = flows[z]->ptr<cv::Vec2f>(y0) + x0;
        const std::size_t step = flows[0]->step / sizeof(cv::Vec2f);
        const cv::Vec2f first = at[0][0];
        blk.first = first;
        const bool full = n == kSlab && w == 8 && h == 8;
        bool same = true;
        for (int z = 0; z < n && same; ++z)
            for (int y = 0; y < h && same; ++y) {
                const cv::Vec2f* row = at[z] + std::size_t(y) * step;
                for (int x = 0; x < w; ++x)
                    if (row[x][0] != first[0] || row[x][1] != first[1]) {
                        same = false;
                        break;
                    }
            }
        blk.tile = same && full;
        if (blk.tile) return;
        // Voxel values are not filled first: every one is written below.
        if (!blk.leaf) {
            blk.leaf.reset(new LeafT(openvdb::PartialCreate(), openvdb::Coord(0), openvdb::Vec3f(0.0f), false));
            blk.leaf->buffer().allocate();
        }
        blk.leaf->setOrigin(openvdb::Coord(x0, y0, t0));
        if (full) blk.leaf->getValueMask().setOn();
        else blk.leaf->getValueMask().setOff();
        openvdb::Vec3f* data = blk.leaf->buffer().data();
        if (full) {
            // Each column's 8 voxels (dx, dy, 1) from 8 frames' (dx, dy): four at a time, two
            // pairs loaded into a register and shuffled with ones into 3 stores (bits copied).
            const __m128 one = _mm_set1_ps(1.0f);
            float* out = &data[0][0];
            for (int x = 0; x < 8; ++x)
                for (int y = 0; y < 8; ++y) {
                    const std::size_t o = std::size_t(y) * step + std::size_t(x);
                    for (int z = 0; z < kSlab; z += 4, out += 12) {
                        const auto pair = [&](int k) {
                            return _mm_loadh_pi(_mm_castpd_ps(_mm_load_sd(reinterpret_cast<const double*>(&at[k][o]))),
                                                reinterpret_cast<const __m64*>(&at[k + 1][o]));
                        };
                        const __m128 a = pair(z), b = pair(z + 2); // (dx dy dx dy) of z, z + 1 and z + 2, z + 3
                        const __m128 x1 = _mm_shuffle_ps(one, a, _MM_SHUFFLE(2, 2, 0, 0)); // 1 1 a2 a2
                        const __m128 y1 = _mm_shuffle_ps(a, one, _MM_SHUFFLE(0, 0, 3, 3)); // a3 a3 1 1
                        const __m128 z1 = _mm_shuffle_ps(one, b, _MM_SHUFFLE(3, 2, 0, 0)); // 1 1 b2 b3
                        const __m128 w1 = _mm_shuffle_ps(b, one, _MM_SHUFFLE(0, 0, 3, 3)); // b3 b3 1 1
                        _mm_storeu_ps(out, _mm_shuffle_ps(a, x1, _MM_SHUFFLE(2, 0, 1, 0)));     // a0 a1 1 a2
                        _mm_storeu_ps(out + 4, _mm_shuffle_ps(y1, b, _MM_SHUFFLE(1, 0, 2, 0))); // a3 1 b0 b1
                        _mm_storeu_ps(out + 8, _mm_shuffle_ps(z1, w1, _MM_SHUFFLE(2, 0, 2, 0))); // 1 b2 b3 1
                    }
                }
        } else {
            // At the cube's edge: voxels outside it are inactive background.
            for (int x = 0; x < 8; ++x)
                for (int y = 0; y < 8; ++y) {
                    const std::size_t o = std::size_t(y) * step + std::size_t(x);
                    for (int z = 0; z < kSlab; ++z, ++data) {
                        if (x >= w || y >= h || z >= n) {
                            *data = openvdb::Vec3f(0.0f);
                            continue;
                        }
                        const cv::Vec2f f = at[z][o];
                        *data = openvdb::Vec3f(f[0], f[1], 1.0f);
                        blk.leaf->setActiveState((x << 6) | (y << 3) | z, true);
                    }
                }
        }
    }
};

/// Frames (rows x cols of one OpenCV type) in memory of their own, 2 MiB-aligned and advised
/// to the kernel as transparent huge pages (a hint): computeFlow writes them once a run, and on
/// virtual machines faulting fresh memory in 4 KiB pages one by one costs more than filling it.
class Frames {
public:
    Frames(int rows, int cols, int type, int count)
    {
        const std::size_t frame = (std::size_t(rows) * cols * CV_ELEM_SIZE(type) + 63) & ~std::size_t(63);
        const std::size_t huge = std::size_t(2) << 20, bytes = frame * std::size_t(count);
        mStorage.reset(new char[bytes + huge]);
        char* p = reinterpret_cast<char*>((reinterpret_cast<std::uintptr_t>(mStorage.get()) + huge - 1) & ~(huge - 1));
        if (bytes >= huge) ::madvise(p, (bytes + huge - 1) & ~(huge - 1), MADV_HUGEPAGE); // advice only
        for (int i = 0; i < count; ++i) mFrames.emplace_back(rows, cols, type, p + frame * std::size_t(i));
    }
    cv::Mat& operator[](int i) { return mFrames[std::size_t(i)]; }
    cv::Mat* data() { return mFrames.data(); }

private:
    std::unique_ptr<char[]> mStorage;
    std::vector<cv::Mat> mFrames;
};

struct Checked {
    std::string field;
    int PW = 0, PH = 0;
    std::string what; ///< names the computation in errors
};

Checked check(const volume::Cube& cube, const FlowOptions& o)
{
    Checked c;
    c.field = o.field.empty() ? cube.defaultField() : o.field;
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    if (W < 1 || H < 1 || D < 1) throw ValueError(printable(cube.info.source) + ": cube is empty");
    if (o.disPreset < 0 || o.disPreset > 2)
        throw ValueError("DIS preset " + std::to_string(o.disPreset) + ": expected 0, 1 or 2");
    if (!(o.changeLow >= 0 && o.changeHigh > o.changeLow && o.changeHigh <= 1000))
        throw ValueError("FlowOptions::changeLow " + std::to_string(o.changeLow) + ", FlowOptions::changeHigh " +
                         std::to_string(o.changeHigh) + " (noise sigmas): expected 0 <= low < high <= 1000");
    if (!(o.noiseLevel >= 0 && o.noiseLevel <= 255))
        throw ValueError("FlowOptions::noiseLevel " + std::to_string(o.noiseLevel) +
                         ": expected 0 (estimate) to 255 levels");
    // Every frame size gives a flow: small sides are padded, and DIS's finest pyramid level is
    // never coarser than the coarsest one the size allows (OpenCV 4.6 crashes, or re-chooses
    // its scales and fails, when the preset's finest level is coarser).
    c.PW = std::max(W, kMinFlowSide);
    c.PH = std::max(H, kMinFlowSide);
    c.what = printable(cube.info.source) + ": optical flow (" + toString(o.method) +
             (o.method == FlowMethod::Dis ? " preset " + std::to_string(o.disPreset) : "") + ") on " +
             std::to_string(W) + "x" + std::to_string(H) + " frames";
    return c;
}

} // namespace

struct FlowCarry::State {
    cv::Mat raw; ///< DIS's own flow of the last pair computed (CV_32FC2, padded size)
};
FlowCarry::FlowCarry() = default;
FlowCarry::~FlowCarry() = default;
FlowCarry::FlowCarry(FlowCarry&&) noexcept = default;
FlowCarry& FlowCarry::operator=(FlowCarry&&) noexcept = default;

void computeFlow(volume::Cube& cube, const FlowOptions& o, const ProgressFn& progress)
{
    FlowCarry none;
    computeFlow(cube, o, progress, none);
}

void computeFlow(volume::Cube& cube, const FlowOptions& o, const ProgressFn& progress, FlowCarry& carry)
{
    if (o.method == FlowMethod::IsoDensity) return computeIsoDensityFlow(cube, o, progress);
    const Checked ck = check(cube, o);
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth, PW = ck.PW, PH = ck.PH;
    const std::string& what = ck.what;
    cv::Ptr<cv::DISOpticalFlow> dis;
    try {
        if (o.method == FlowMethod::Dis) {
            dis = cv::DISOpticalFlow::create(o.disPreset);
            const int coarsest = disCoarsestScale(PW, PH, dis->getPatchSize());
            if (coarsest < 0) throw ValueError(what + ": no pyramid level fits (internal error)");
            if (coarsest > kDisMaxScale)
                throw ValueError(what + ": frames too large for DIS (its pyramid holds at most " +
                                 std::to_string(kDisMaxScale + 1) + " levels; use FlowOptions::method farneback)");
            dis->setFinestScale(std::min(dis->getFinestScale(), coarsest));
        }
    } catch (const cv::Exception&) {
        throw ValueError(what + ": OpenCV could not set up DIS");
    }
    // Held at once: two slabs of grey frames, the method's flow, two slabs of stored flows, the
    // confidence's difference, sums and (with structure) energy.
    checkMemory(double(PW) * PH * (2 * kSlab * 1 + 8 + 2 * kSlab * 8 + 1 + 2 + 4), what);
    const GreyReader reader(cube, ck.field, PW, PH);
    // Frame k's grey image and noise live in slot k % 16: the slab being used and the next.
    Frames grey(PH, PW, CV_8UC1, 2 * kSlab);
    std::vector<double> noise(2 * kSlab, o.noiseLevel);
    int slabsRead = 0;
    auto ensureRead = [&](int k) {
        while (slabsRead * kSlab <= k) {
            const int t0 = slabsRead * kSlab, n = std::min(kSlab, D - t0);
            cv::Mat* slot = grey.data() + t0 % (2 * kSlab);
            reader.read(t0, n, slot);
            if (o.confidence != FlowConfidence::None && o.noiseLevel == 0)
                for (int i = 0; i < n; ++i) noise[(t0 + i) % (2 * kSlab)] = noiseLevel(slot[i], W, H);
            ++slabsRead;
        }
    };
    // The method's own flow of the last pair (DIS starts from it: the flow it is given to
    // fill, when of the frames' size, is its initial guess), and the flows stored for two
    // slabs' frames: slab s + 1's are computed while slab s's are stored.
    cv::Mat raw;
    if (dis && carry.state && carry.state->raw.rows == PH && carry.state->raw.cols == PW) raw = carry.state->raw;
    Frames flowFrames(H, W, CV_32FC2, std::min(D, 2 * kSlab));
    // The least and greatest component stored (value_min, value_max): dy = 1 is one.
    double lo = 1, hi = 1;
    Confidence conf(o);
    FlowGridWriter out(W, H);
    tbb::task_group storing; // after what it uses: waited for before they go
    const cv::Mat* slabs[2][kSlab];
    // Along a side of one pixel there is no motion to see.
    const bool moveX = W > 1, moveY = H > 1;
    for (int t0 = 0; t0 < D; t0 += kSlab) {
        const int n = std::min(kSlab, D - t0), set = (t0 / kSlab) % 2;
        const cv::Mat** slab = slabs[set];
        for (int z = 0; z < n; ++z) {
            const int k = t0 + z;
            if (k + 1 < D) {
                ensureRead(k + 1);
                const cv::Mat &prev = grey[k % (2 * kSlab)], &next = grey[(k + 1) % (2 * kSlab)];
                try {
                    if (dis) dis->calc(prev, next, raw);
                    else cv::calcOpticalFlowFarneback(prev, next, raw, 0.5, 3, 15, 3, 5, 1.2, 0);
                } catch (const cv::Exception&) {
                    throw ValueError(what + ": OpenCV failed between frames " + std::to_string(k) + " and " +
                                     std::to_string(k + 1));
                }
                if (raw.rows != PH || raw.cols != PW || raw.type() != CV_32FC2)
                    throw ValueError(what + ": OpenCV returned no flow between frames " + std::to_string(k) + " and " +
                                     std::to_string(k + 1));
                float pairLo = kMaxFloat, pairHi = -kMaxFloat; // of the values stored (finite, no -0)
                std::mutex rangeMutex;
                conf.prepare(prev, next, W, H, 0.5 * (noise[k % (2 * kSlab)] + noise[(k + 1) % (2 * kSlab)]));
                cv::Mat& flow = flowFrames[set * kSlab + z];
                tbb::parallel_for(tbb::blocked_range<int>(0, H, 8), [&](const tbb::blocked_range<int>& r) {
                    std::vector<float> c(std::size_t(W), 1.0f);
                    float rl = kMaxFloat, rh = -kMaxFloat;
                    for (int y = r.begin(); y != r.end(); ++y) {
                        const float* in = raw.ptr<float>(y); // dx, dy interleaved
                        float* row = flow.ptr<float>(y);
                        if (!conf.none()) conf.row(y, c.data());
                        // Non-finite components and those where the confidence is 0 are stored
                        // as exactly +0 (not -0): such blocks are tiles. Branch-free, so that it
                        // vectorises.
                        for (int x = 0; x < W; ++x) {
                            const float cx = c[x], dx = in[2 * x], dy = in[2 * x + 1];
                            const float gx = dx * cx + 0.0f, gy = dy * cx + 0.0f;
                            const bool on = cx > 0;
                            row[2 * x] = pick(on & (std::fabs(dx) <= kMaxFloat), gx, 0.0f);
                            row[2 * x + 1] = pick(on & (std::fabs(dy) <= kMaxFloat), gy, 0.0f);
                        }
                        for (int x = 0; x < W && !moveX; ++x) row[2 * x] = 0.0f;
                        for (int x = 0; x < W && !moveY; ++x) row[2 * x + 1] = 0.0f;
                        rangeOf(row, 2 * W, rl, rh);
                    }
                    std::lock_guard<std::mutex> lock(rangeMutex); // least and greatest: any order
                    pairLo = std::min(pairLo, rl);
                    pairHi = std::max(pairHi, rh);
                });
                lo = std::min(lo, double(pairLo));
                hi = std::max(hi, double(pairHi));
                slab[z] = &flow;
            } else if (D == 1) {
                flowFrames[0].setTo(cv::Scalar::all(0)); // one frame: no motion
                lo = 0;
                slab[0] = &flowFrames[0];
            } else {
                // The last frame keeps the previous pair's flow (the previous slab's last when
                // it starts a slab of its own).
                slab[z] = z > 0 ? slab[z - 1] : slabs[1 - set][kSlab - 1];
            }
            reportProgress(progress, k + 1, D);
        }
        storing.wait(); // the previous slab stored: one store at a time, in order
        storing.run([&out, t0, n, slab] { out.addSlab(t0, n, slab); });
    }
    storing.wait();
    out.finishInto(cube, lo, hi);
    if (dis && !raw.empty()) {
        if (!carry.state) carry.state = std::make_unique<FlowCarry::State>();
        carry.state->raw = raw;
    }
}

void computeIsoDensityFlow(volume::Cube& cube, const FlowOptions& o, const ProgressFn& progress)
{
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    if (W < 1 || H < 1 || D < 1) throw ValueError(printable(cube.info.source) + ": cube is empty");
    const std::string field = o.field.empty() ? cube.defaultField() : o.field;
    if (cube.fieldType(field) != volume::FieldType::Float) // fieldType lists the fields when absent
        throw ValueError(printable(cube.info.source) + ": field '" + printable(field) +
                         "' is vec3; the constant-density flow needs a float field (FlowOptions::field)");
    if (!(o.eps >= 0 && o.eps <= 1e6))
        throw ValueError("FlowOptions::eps " + std::to_string(o.eps) + " is outside [0, 1e6] (the scalar's range per voxel)");
    const auto fr = floatRange(cube, field);
    const double range = std::isfinite(fr[1] - fr[0]) ? fr[1] - fr[0] : 0.0;
    const double e = o.eps * range, e2 = e * e;
    // Held at once: three dense slices of the scalar, two slabs of flows.
    checkMemory(double(W) * H * (3 * 4 + 2 * kSlab * 8), printable(cube.info.source) + ": constant-density flow of '" +
                                                             printable(field) + "'");
    // Slices s - 1, s, s + 1 (clamped to the cube) in a ring of three.
    std::vector<float> ring[3];
    int held[3] = {-1, -1, -1};
    auto slice = [&](int s) -> const std::vector<float>& {
        s = std::clamp(s, 0, D - 1);
        const int k = s % 3;
        if (held[k] != s) {
            volume::readFrame(cube, field, s, ring[k]);
            held[k] = s;
        }
        return ring[k];
    };
    Frames flowFrames(H, W, CV_32FC2, std::min(D, 2 * kSlab));
    double lo = 1, hi = 1;
    FlowGridWriter out(W, H);
    const cv::Mat* slabs[2][kSlab];
    for (int t0 = 0; t0 < D; t0 += kSlab) {
        const int n = std::min(kSlab, D - t0), set = (t0 / kSlab) % 2;
        for (int z = 0; z < n; ++z) {
            const int s = t0 + z;
            const std::vector<float>& prev = slice(s - 1);
            const std::vector<float>& next = slice(s + 1);
            const std::vector<float>& cur = slice(s);
            // One-sided at the first and last slice; central between.
            const double ds = D == 1 ? 0.0 : 1.0 / (std::min(s + 1, D - 1) - std::max(s - 1, 0));
            cv::Mat& flow = flowFrames[set * kSlab + z];
            tbb::parallel_for(tbb::blocked_range<int>(0, H, 8), [&](const tbb::blocked_range<int>& r) {
                for (int y = r.begin(); y != r.end(); ++y) {
                    const int yu = std::max(y - 1, 0), yd = std::min(y + 1, H - 1);
                    const double dy = yd > yu ? 1.0 / (yd - yu) : 0.0;
                    float* row = flow.ptr<float>(y);
                    for (int x = 0; x < W; ++x) {
                        const int xl = std::max(x - 1, 0), xr = std::min(x + 1, W - 1);
                        const double dx = xr > xl ? 1.0 / (xr - xl) : 0.0;
                        const std::size_t p = std::size_t(y) * W + x;
                        const double gx = (double(cur[std::size_t(y) * W + xr]) - cur[std::size_t(y) * W + xl]) * dx;
                        const double gy = (double(cur[std::size_t(yd) * W + x]) - cur[std::size_t(yu) * W + x]) * dy;
                        const double gs = (double(next[p]) - prev[p]) * ds;
                        const double den = gx * gx + gy * gy + e2;
                        double vx = 0, vy = 0;
                        if (den > 0 && std::isfinite(gx) && std::isfinite(gy) && std::isfinite(gs)) {
                            vx = -gs * gx / den;
                            vy = -gs * gy / den;
                            if (!(std::fabs(vx) <= kMaxFloat && std::fabs(vy) <= kMaxFloat)) vx = vy = 0;
                        }
                        row[2 * x] = float(vx) + 0.0f; // no -0: blocks of one value are tiles
                        row[2 * x + 1] = float(vy) + 0.0f;
                    }
                }
            });
            double l = 0, h = 0;
            cv::minMaxLoc(flow.reshape(1), &l, &h);
            lo = std::min(lo, l);
            hi = std::max(hi, h);
            slabs[set][z] = &flow;
            reportProgress(progress, s + 1, D);
        }
        out.addSlab(t0, n, slabs[set]);
    }
    out.finishInto(cube, lo, hi);
}

std::vector<float> flowConfidence(const volume::Cube& cube, int t, const FlowOptions& o)
{
    const Checked ck = check(cube, o);
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    if (t < 0 || t + 1 >= D)
        throw ValueError(ck.what + ": no frame pair at " + std::to_string(t) + " (expected 0:" + std::to_string(D - 2) +
                         ")");
    const GreyReader reader(cube, ck.field, ck.PW, ck.PH);
    std::vector<cv::Mat> grey(2 * kSlab);
    const int t0 = t - t % kSlab;
    reader.read(t0, std::min(kSlab, D - t0), grey.data());
    if (t + 1 - t0 >= kSlab) reader.read(t0 + kSlab, std::min(kSlab, D - t0 - kSlab), grey.data() + kSlab);
    const cv::Mat &a = grey[t - t0], &b = grey[t + 1 - t0];
    const double sigma = o.noiseLevel > 0 ? o.noiseLevel : 0.5 * (noiseLevel(a, W, H) + noiseLevel(b, W, H));
    Confidence c(o);
    c.prepare(a, b, W, H, sigma);
    std::vector<float> conf(std::size_t(W) * H);
    tbb::parallel_for(0, H, [&](int y) { c.row(y, conf.data() + std::size_t(y) * W); });
    return conf;
}

double frameNoiseLevel(const volume::Cube& cube, int t, const std::string& field)
{
    FlowOptions o;
    o.field = field;
    const Checked ck = check(cube, o);
    if (t < 0 || t >= cube.info.depth)
        throw ValueError(printable(cube.info.source) + ": frame " + std::to_string(t) + " is outside 0:" +
                         std::to_string(cube.info.depth - 1));
    const GreyReader reader(cube, ck.field, ck.PW, ck.PH);
    std::vector<cv::Mat> grey(kSlab);
    const int t0 = t - t % kSlab;
    reader.read(t0, std::min(kSlab, cube.info.depth - t0), grey.data());
    return noiseLevel(grey[t - t0], cube.info.width, cube.info.height);
}

std::vector<std::uint8_t> flowGrey(const volume::Cube& cube, int t, const std::string& field)
{
    FlowOptions o;
    o.field = field;
    const Checked ck = check(cube, o);
    const int W = cube.info.width, H = cube.info.height;
    if (t < 0 || t >= cube.info.depth)
        throw ValueError(printable(cube.info.source) + ": frame " + std::to_string(t) + " is outside 0:" +
                         std::to_string(cube.info.depth - 1));
    const GreyReader reader(cube, ck.field, ck.PW, ck.PH);
    std::vector<cv::Mat> grey(kSlab);
    const int t0 = t - t % kSlab;
    reader.read(t0, std::min(kSlab, cube.info.depth - t0), grey.data());
    std::vector<std::uint8_t> out(std::size_t(W) * H);
    for (int y = 0; y < H; ++y) std::memcpy(out.data() + std::size_t(y) * W, grey[t - t0].ptr<std::uint8_t>(y), std::size_t(W));
    return out;
}

} // namespace cubist::analysis
