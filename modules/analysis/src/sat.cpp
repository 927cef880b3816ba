#include <cubist/analysis/sat.h>
#include <cubist/core/error.h>
#include <cubist/volume/frames.h>

#include <algorithm>
#include <cmath>
#include <sys/mman.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace cubist::analysis {
namespace {

constexpr int kWeightBits = 20;
constexpr std::int64_t kWeightOne = std::int64_t(1) << kWeightBits;

/// Cell index and quantised weight of the upper node for coordinate x on an axis whose
/// nodes sit at min(i * f, n).
inline void locate(double x, int n, int f, int cells, int& i, std::int64_t& w)
{
    x = std::clamp(x, 0.0, double(n));
    i = std::min(int(x / f), cells - 1);
    const double lo = double(i) * f, hi = std::min(double(i + 1) * f, double(n));
    const double frac = hi > lo ? (x - lo) / (hi - lo) : 0.0;
    w = std::llround(frac * kWeightOne);
}

} // namespace

void SummedAreaTable::allocate(std::size_t n)
{
    // Uninitialised: every node is written once by build(). Large tables ask for transparent
    // huge pages before the first touch; on virtual machines faulting in 4 KiB pages one by
    // one costs more than filling them.
    std::int64_t* p = new std::int64_t[n];
    mStorage.reset(p);
    mP = p;
    mCount = n;
    const std::size_t bytes = n * sizeof(std::int64_t);
    if (bytes >= (std::size_t(64) << 20)) {
        const std::uintptr_t huge = std::uintptr_t(2) << 20;
        const std::uintptr_t a = (reinterpret_cast<std::uintptr_t>(p) + huge - 1) & ~(huge - 1);
        const std::uintptr_t e = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(huge - 1);
        if (e > a) ::madvise(reinterpret_cast<void*>(a), e - a, MADV_HUGEPAGE); // advice only
    }
}

SummedAreaTable SummedAreaTable::build(const volume::Cube& cube, const std::string& field,
                                       const SatOptions& o, const ProgressFn& progress)
{
    if (cube.fieldType(field) != volume::FieldType::Float)
        throw ValueError(cube.info.source + ": summed-area table needs a float field, '" + field +
                         "' is vec3");
    // Frames are read eight at a time (the frames that share leaves) and handed out in order.
    std::vector<float> slab;
    int slabStart = -1;
    const std::size_t frameSize = std::size_t(cube.info.width) * cube.info.height;
    SatOptions opts = o;
    if (!(opts.sumAbsBound > 0)) {
        // The grid's stored range bounds sum |v| without a pass over the data; the bound
        // costs log2(n max|v| / sum|v|) bits of the quantum's headroom, checked by build().
        for (const auto& f : cube.fields())
            if (f.name == field && f.rangeKnown)
                opts.sumAbsBound = double(cube.info.voxelCount()) * std::max(std::fabs(f.min), std::fabs(f.max));
    }
    return build(cube.info.width, cube.info.height, cube.info.depth,
                 [&](int t, float* out) {
                     if (slabStart < 0 || t < slabStart || t >= slabStart + 8) {
                         slabStart = t & ~7;
                         volume::readFrames(cube, field, slabStart, 8, slab);
                     }
                     const float* src = slab.data() + std::size_t(t - slabStart) * frameSize;
                     std::copy(src, src + frameSize, out);
                 },
                 opts, progress);
}

SummedAreaTable SummedAreaTable::build(int W, int H, int D, const FrameSource& source,
                                       const SatOptions& o, const ProgressFn& progress)
{
    if (W < 1 || H < 1 || D < 1)
        throw ValueError("summed-area table of " + std::to_string(W) + "x" + std::to_string(H) +
                         "x" + std::to_string(D) + ": every size must be at least 1");
    if (o.coarsen < 1) throw ValueError("summed-area table: coarsen " + std::to_string(o.coarsen) +
                                        " must be at least 1");
    const int f = o.coarsen;
    SummedAreaTable s;
    s.mW = W;
    s.mH = H;
    s.mD = D;
    s.mCoarsen = f;
    const int cx = (W + f - 1) / f, cy = (H + f - 1) / f, ct = (D + f - 1) / f;
    s.mNx = cx + 1;
    s.mNy = cy + 1;
    s.mNt = ct + 1;
    const std::size_t frameSize = std::size_t(W) * H;
    std::vector<float> frame(frameSize);
    const std::int64_t work = std::int64_t(D) * (o.sumAbsBound > 0 ? 1 : 2);
    std::int64_t done = 0;

    // The quantum: a power of two so that sum |v| / q < 2^61 (headroom for rounding).
    double sumAbs = o.sumAbsBound;
    if (!(sumAbs > 0)) {
        sumAbs = 0;
        for (int t = 0; t < D; ++t) {
            source(t, frame.data());
            double local = 0;
            for (float v : frame) {
                if (!std::isfinite(v))
                    throw ValueError("summed-area table: NaN or Inf in frame " + std::to_string(t));
                local += std::fabs(v);
            }
            sumAbs += local;
            reportProgress(progress, ++done, work);
        }
    }
    const double bound = sumAbs * (1 + 1e-9);
    // All-zero data take q = 1; the exponent is kept where 1/q is finite.
    s.mQuantum = bound > 0 ? std::ldexp(1.0, std::max(-960, int(std::ceil(std::log2(bound))) - 61)) : 1.0;
    const double inv = 1.0 / s.mQuantum;

    s.allocate(std::size_t(s.mNx) * s.mNy * s.mNt);
    std::fill(s.mP, s.mP + std::size_t(s.mNx) * s.mNy, 0); // layer 0
    std::vector<std::int64_t> cells(std::size_t(cx) * cy);
    double seen = 0;
    for (int tc = 0; tc < ct; ++tc) {
        std::fill(cells.begin(), cells.end(), 0);
        for (int t = tc * f; t < std::min(D, (tc + 1) * f); ++t) {
            source(t, frame.data());
            // Parallel over rows of cells: integer sums are exact, so any order gives the same
            // table; the |v| tallies are reduced in row order.
            std::vector<double> rowAbs(cy, 0.0);
            std::vector<int> bad(cy, -1);
            tbb::parallel_for(tbb::blocked_range<int>(0, cy), [&](const tbb::blocked_range<int>& r) {
                for (int j = r.begin(); j != r.end(); ++j) {
                    std::int64_t* crow = cells.data() + std::size_t(j) * cx;
                    double a = 0;
                    for (int y = j * f; y < std::min(H, (j + 1) * f); ++y) {
                        const float* row = frame.data() + std::size_t(y) * W;
                        for (int x = 0; x < W; ++x) {
                            const float v = row[x];
                            if (!std::isfinite(v)) {
                                if (bad[j] < 0) bad[j] = y * W + x;
                                continue;
                            }
                            a += std::fabs(v);
                            crow[x / f] += std::llrint(double(v) * inv);
                        }
                    }
                    rowAbs[j] = a;
                }
            });
            for (int j = 0; j < cy; ++j) {
                if (bad[j] >= 0)
                    throw ValueError("summed-area table: NaN or Inf at voxel (" + std::to_string(bad[j] % W) +
                                     ", " + std::to_string(bad[j] / W) + ", " + std::to_string(t) + ")");
                seen += rowAbs[j];
            }
            reportProgress(progress, ++done, work);
        }
        if (seen > bound)
            throw ValueError("summed-area table: sum |v| exceeds the given bound " +
                             std::to_string(o.sumAbsBound));
        // Layer tc+1 = layer tc + 2D prefix of this slab's cells.
        const std::size_t layer = std::size_t(s.mNx) * s.mNy;
        const std::int64_t* below = s.mP + layer * tc;
        std::int64_t* cur = s.mP + layer * (tc + 1);
        std::fill(cur, cur + s.mNx, 0); // row j = 0
        for (int j = 1; j < s.mNy; ++j) {
            cur[std::size_t(j) * s.mNx] = 0; // column i = 0
            std::int64_t rowSum = 0;
            for (int i = 1; i < s.mNx; ++i) {
                rowSum += cells[std::size_t(j - 1) * cx + (i - 1)];
                const std::size_t at = std::size_t(j) * s.mNx + i;
                cur[at] = below[at] + (cur[at - s.mNx] - below[at - s.mNx]) + rowSum;
            }
        }
    }
    return s;
}

__int128 SummedAreaTable::prefixScaled(double x, double y, double t) const
{
    int i, j, k;
    std::int64_t wx, wy, wt;
    locate(x, mW, mCoarsen, mNx - 1, i, wx);
    locate(y, mH, mCoarsen, mNy - 1, j, wy);
    locate(t, mD, mCoarsen, mNt - 1, k, wt);
    // Trilinear interpolation of exact integers with integer weights (scaled by 2^60): exact.
    const std::int64_t ax[2] = {kWeightOne - wx, wx}, ay[2] = {kWeightOne - wy, wy},
                       at[2] = {kWeightOne - wt, wt};
    __int128 sum = 0;
    for (int c = 0; c < 8; ++c) {
        const int di = c & 1, dj = (c >> 1) & 1, dk = (c >> 2) & 1;
        const __int128 w = __int128(ax[di]) * ay[dj] * at[dk];
        if (w == 0) continue;
        sum += w * node(i + di, j + dj, k + dk);
    }
    return sum;
}

double SummedAreaTable::boxSum(double x0, double y0, double t0, double x1, double y1, double t1) const
{
    if (!mP) throw ValueError("summed-area table is empty");
    if (x1 <= x0 || y1 <= y0 || t1 <= t0) return 0.0;
    const __int128 s = prefixScaled(x1, y1, t1) - prefixScaled(x0, y1, t1) - prefixScaled(x1, y0, t1) -
                       prefixScaled(x1, y1, t0) + prefixScaled(x0, y0, t1) + prefixScaled(x0, y1, t0) +
                       prefixScaled(x1, y0, t0) - prefixScaled(x0, y0, t0);
    // s is in quanta times 2^60; split it so the conversion to double rounds only once.
    const __int128 whole = s >> 60;
    const double frac = double(std::int64_t(s - (whole << 60))) * std::ldexp(1.0, -60);
    return (double(whole) + frac) * mQuantum;
}

} // namespace cubist::analysis
