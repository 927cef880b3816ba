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
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <opencv2/imgproc.hpp>
#include <openvdb/tools/Prune.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace cubist::analysis {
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

/// acc[i] = sum_q w[q] src[q][off + i] for i < len, summed from 0 in window order (q = 0, 1,
/// ...), each product rounded before its add: the arithmetic of one pixel's loop over its
/// window, for a whole row at once (vectorised; no fused multiply-add in either clone, so the
/// sums are the same bits on every machine).
__attribute__((target_clones("avx2", "default"))) void temporalRow(double* acc, const double* const* src,
                                                                  const double* w, std::size_t nsrc,
                                                                  std::size_t off, std::size_t len)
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

/// Frames produced in order k = 0..D-1 by `produce` (into a CV_64F frame it is handed, any
/// channel count; the frames are recycled, so no frame is allocated after the first
/// 2R+kBatch), smoothed over time with Gaussian weights renormalised at the cube's ends:
/// `consume` gets a batch of output frames j0..j0+n-1 (n <= kBatch) and each one's window,
/// and forms acc = sum_k w_k m_k itself, in window order, fused with its own per-pixel work
/// (one pass instead of a pass writing acc and one reading it). Double precision: the
/// channels are squared gradients, which overflow or underflow float for fields scaled far
/// from [0, 1] (issue 10).
void temporalSweep(int D, double sigmaT, const std::function<void(int, cv::Mat&)>& produce,
                   const std::function<void(int, int, const std::vector<Window>&)>& consume)
{
    int R = 0;
    const auto w = gaussianWeights(sigmaT, R);
    std::map<int, cv::Mat> window;
    std::vector<cv::Mat> spare;
    int next = 0;
    std::vector<Window> batch(kBatch);
    for (int j0 = 0; j0 < D; j0 += kBatch) {
        const int n = std::min(kBatch, D - j0);
        while (!window.empty() && window.begin()->first < j0 - R) {
            spare.push_back(window.begin()->second);
            window.erase(window.begin());
        }
        while (next < D && next <= j0 + n - 1 + R) {
            cv::Mat m;
            if (!spare.empty()) m = spare.back(), spare.pop_back();
            produce(next, m);
            window[next] = m;
            ++next;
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

/// Float grids built from frames given in order, eight (one leaf deep) at a time: the grids
/// volume::FieldWriter builds (the same leaves, values, active states, tiles after pruning,
/// value_min/value_max and errors), for several fields of the same frames at once. The
/// caller writes each frame's values straight into the slab (frame()), and one parallel pass
/// per slab writes every field's leaf of a block in the leaf's own order (x, then y, then the
/// 8 frames; no fill before, no per-voxel tree call) and its mask word by word. Leaves are
/// allocated up front on the calling thread; a block with no non-zero voxel keeps its leaf
/// for the next slab.
class FloatFieldsWriter {
public:
    using LeafT = openvdb::FloatTree::LeafNodeType;

    FloatFieldsWriter(const volume::CubeInfo& info, std::vector<std::string> names)
        : mInfo(info), mW(info.width), mH(info.height), mBx((mW + 7) / 8), mBy((mH + 7) / 8), mNames(std::move(names))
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
            openvdb::tools::prune(g->tree());
            if (mAdded == 0) mMin[f] = mMax[f] = 0;
            g->insertMeta("value_min", openvdb::DoubleMetadata(mMin[f]));
            g->insertMeta("value_max", openvdb::DoubleMetadata(mMax[f]));
            g->setTransform(volume::cubeTransform(mInfo));
            volume::setGrid(cube, g);
        }
    }

private:
    struct BlockResult {
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        long bad = -1; ///< index (z, y, x order) of the first non-finite value, or -1
        bool any = false; ///< a non-zero voxel: the leaf is kept
    };
    volume::CubeInfo mInfo;
    int mW, mH, mBx, mBy;
    std::vector<std::string> mNames;
    std::vector<std::vector<float>> mSlabs; ///< per field: 8 frames
    std::vector<openvdb::FloatGrid::Ptr> mGrids;
    std::vector<double> mMin, mMax;
    std::vector<std::unique_ptr<LeafT>> mPool; ///< per block and field: a leaf to fill, or null
    int mInSlab = 0, mAdded = 0;

    /// Fills `leaf` (origin set) from field f's slab at block (x0, y0): every voxel written,
    /// zero voxels inactive (and +0), as SlabBuilder does.
    void fill(std::size_t f, int x0, int y0, int n, LeafT& leaf, BlockResult& res) const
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

    void flush()
    {
        if (mInSlab == 0) return;
        const int z0 = mAdded - mInSlab, n = mInSlab;
        const std::size_t F = mNames.size(), B = std::size_t(mBx) * mBy;
        // Leaves for the blocks whose last one went into a grid, allocated here on the calling
        // thread: from its malloc arena (with GLIBC_TUNABLES=glibc.malloc.hugetlb=1, heap that
        // glibc advises as huge pages; TBB's worker threads allocate from arenas of their own).
        for (auto& leaf : mPool) {
            if (leaf) continue;
            leaf.reset(new LeafT(openvdb::PartialCreate(), openvdb::Coord(0), 0.0f, false));
            leaf->buffer().allocate();
        }
        std::vector<BlockResult> results(B * F);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, B, 4), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t b = r.begin(); b != r.end(); ++b) {
                const int x0 = int(b % std::size_t(mBx)) * 8, y0 = int(b / std::size_t(mBx)) * 8;
                for (std::size_t f = 0; f < F; ++f) {
                    LeafT& leaf = *mPool[b * F + f];
                    leaf.setOrigin(openvdb::Coord(x0, y0, z0));
                    fill(f, x0, y0, n, leaf, results[b * F + f]);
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
                if (results[b * F + f].any) tree.addLeaf(mPool[b * F + f].release());
        }
        mInSlab = 0;
    }
};

/// Frame k of the colour field, linear RGB pre-smoothed in x and y, as CV_32FC3.
class SmoothedFrames {
public:
    SmoothedFrames(const Cube& c, const FieldOptions& o)
        : mCube(c), mField(o.field.empty() ? c.defaultField() : o.field), mSigma(o.derivativeSigma)
    {
        if (c.fieldType(mField) != volume::FieldType::Vec3)
            throw ValueError(c.info.source + ": field '" + mField + "' is not a colour (vec3) field (orientation "
                             "needs colour; importance alone takes a float field: --fields importance)");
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
    const cv::Mat& get(int k)
    {
        auto it = mCache.find(k);
        if (it != mCache.end()) return it->second;
        const int W = mCube.info.width, H = mCube.info.height;
        const int slab = k & ~7; // frames that share leaves are read together
        if (slab != mSlabStart) {
            volume::readFrames(mCube, mField, slab, 8, mSlab);
            mSlabStart = slab;
        }
        // Blurred straight from the slab (a copy where the sigma is 0), in bands on both cores.
        cv::Mat m;
        detail::gaussianBlur(cv::Mat(H, W, CV_32FC3, mSlab.data() + std::size_t(k - slab) * W * H * 3), m, mSigma);
        // Frames are asked for in increasing order; keep the last three. (Callers hold
        // cv::Mat copies, which share the pixels, so an evicted frame stays valid for them.)
        while (mCache.size() >= 3) mCache.erase(mCache.begin());
        return mCache.emplace(k, std::move(m)).first->second;
    }

private:
    const Cube& mCube;
    std::string mField;
    double mSigma;
    std::map<int, cv::Mat> mCache;
    std::vector<float> mSlab;
    int mSlabStart = -1;
};

void checkCube(const Cube& c)
{
    if (c.info.width < 1 || c.info.height < 1 || c.info.depth < 1)
        throw ValueError(c.info.source + ": cube is empty");
}

} // namespace

namespace {

/// One sweep for both fields: per frame the channels [|grad|, Jxx, Jxy, Jyy] are formed from
/// the same smoothed frames and gradients, blurred in space together and in time together.
void computeFields(Cube& cube, bool importance, bool orientation, const FieldOptions& o,
                   const ProgressFn& progress)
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
    FloatFieldsWriter out(cube.info, names);
    const std::size_t fImp = 0, fAngle = importance ? 1 : 0, fCoh = fAngle + 1;
    cv::Mat raw; // the frame before its spatial blur, where the blur needs it whole
    auto produce = [&](int k, cv::Mat& all) {
        const int a = std::max(0, k - 1), b = std::min(D - 1, k + 1);
        const cv::Mat sa = frames.get(a), s = frames.get(k), sb = frames.get(b);
        const double dt = b > a ? 1.0 / double(b - a) : 0.0;
        // The frame's [|grad|, Jxx, Jxy, Jyy] (gradientRow), blurred into `all` (a recycled frame
        // keeps its memory) as the blur's passes ask for its rows: the unblurred frame is not
        // written out and read back.
        detail::gaussianBlurRows(
            W, H, 4,
            [&](int y, double* row) {
                const int yu = std::max(0, y - 1), yd = std::min(H - 1, y + 1);
                const double dy = yd > yu ? 1.0 / double(yd - yu) : 0.0;
                gradientRow(s.ptr<float>(y), s.ptr<float>(yu), s.ptr<float>(yd), sa.ptr<float>(y), sb.ptr<float>(y),
                            dy, dt, W, row);
            },
            all, o.spatialSigma, raw);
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
        // (vectorised, in window order) into `acc`, then the per-pixel fields from it.
        tbb::parallel_for(tbb::blocked_range<int>(0, H, 4), [&](const tbb::blocked_range<int>& rows) {
            std::vector<double> acc(std::size_t(W) * 4);
            for (int y = rows.begin(); y != rows.end(); ++y)
                for (int b = 0; b < n; ++b) {
                    const Window& win = batch[std::size_t(b)];
                    temporalRow(acc.data(), win.src.data(), win.w.data(), win.src.size(), std::size_t(y) * W * 4,
                                std::size_t(W) * 4);
                    const std::size_t at = std::size_t(y) * W;
                    detail::finishPixels(acc.data(), std::size_t(W), flatTrace, imp[b] ? imp[b] + at : nullptr,
                                         angle[b] ? angle[b] + at : nullptr, coh[b] ? coh[b] + at : nullptr);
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

void computeImportance(Cube& cube, const FieldOptions& o, const ProgressFn& progress)
{
    const std::string field = o.field.empty() ? cube.defaultField() : o.field;
    if (cube.hasField(field) && cube.fieldType(field) == volume::FieldType::Float) {
        // a scalar (a volume's density): the same definition for its one channel (issue 14)
        checkCube(cube);
        addScalarImportance(cube, field, kImportanceField, o, progress);
        return;
    }
    computeFields(cube, true, false, o, progress);
}

void computeOrientation(Cube& cube, const FieldOptions& o, const ProgressFn& progress)
{
    computeFields(cube, false, true, o, progress);
}

void computeImportanceAndOrientation(Cube& cube, const FieldOptions& o, const ProgressFn& progress)
{
    computeFields(cube, true, true, o, progress);
}

} // namespace cubist::analysis
