#pragma once
// A 3D summed-area table with O(1) box integrals (Crow 1984; the paper's kd-tree, section
// 3.2, @cite klein2002), exact in integer arithmetic.
//
// Numerics. Every voxel value v is quantised to an integer number of quanta q = 2^e, with e
// the smallest exponent for which the sum of |v| over the volume stays below 2^61 q, and the
// prefix sums are int64 (they cannot overflow). Inclusion-exclusion is then exact, so the
// only error is quantisation:
//     |boxSum - true sum| <= n q / 2     (n voxels in the box, integer box corners),
// the same at the far corner as at the origin. With q <= 2^-60 sum|v|, a one-voxel box at
// the far corner of a 1920x1080x3000 volume with values up to 1e6 is exact to 2e-3 absolute,
// where float prefix sums lose everything and double prefix sums err by about
// 8 eps sum|v| ~ 5 (tests/analysis/sat_test.cpp measures both).
// Fractional box corners interpolate the prefix function trilinearly (uniform density in a
// cell), with weights quantised to 2^-20.
#include <cubist/core/progress.h>
#include <cubist/volume/cube.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace cubist::analysis {

struct SatOptions {
    /// Cell size in voxels along x, y and t (1: full resolution). Coarse tables answer boxes
    /// by assuming uniform density inside each cell; memory falls by coarsen^3.
    int coarsen = 1;
    /// An upper bound on sum |v| (0: measured in a first pass over the frames). The build
    /// throws ValueError when the data exceeds it.
    double sumAbsBound = 0;
};

/// Writes frame t (width*height floats, row-major) into `out`.
using FrameSource = std::function<void(int t, float* out)>;

class SummedAreaTable {
public:
    SummedAreaTable() = default;

    /// From a float field of a cube (e.g. "importance"). Throws ValueError for NaN/Inf.
    static SummedAreaTable build(const volume::Cube&, const std::string& field,
                                 const SatOptions& = {}, const ProgressFn& = {});
    /// From frames t = 0..depth-1 produced on demand (called once per frame, twice when
    /// sumAbsBound is 0). Nothing but the table is kept.
    static SummedAreaTable build(int width, int height, int depth, const FrameSource&,
                                 const SatOptions& = {}, const ProgressFn& = {});

    /// Integral over [x0, x1) x [y0, y1) x [t0, t1) in voxel units (voxel i spans [i, i+1)),
    /// clipped to the volume. O(1): 8 interpolated corner values.
    double boxSum(double x0, double y0, double t0, double x1, double y1, double t1) const;
    /// Sum over the inclusive voxel box [x0..x1] x [y0..y1] x [t0..t1].
    double voxelSum(int x0, int y0, int t0, int x1, int y1, int t1) const
    {
        return boxSum(x0, y0, t0, x1 + 1.0, y1 + 1.0, t1 + 1.0);
    }
    /// The stated bound for voxelSum over n voxels: n * quantum() / 2 (full resolution).
    double errorBound(std::int64_t nVoxels) const { return double(nVoxels) * mQuantum * 0.5; }

    double quantum() const { return mQuantum; }
    double total() const { return boxSum(0, 0, 0, mW, mH, mD); }
    int width() const { return mW; }
    int height() const { return mH; }
    int depth() const { return mD; }
    int coarsen() const { return mCoarsen; }
    std::size_t memoryBytes() const { return mCount * sizeof(std::int64_t); }

private:
    int mW = 0, mH = 0, mD = 0, mCoarsen = 1;
    int mNx = 0, mNy = 0, mNt = 0; ///< nodes per axis (cells + 1)
    double mQuantum = 1;
    std::shared_ptr<std::int64_t[]> mStorage; ///< shared: copies of a table are cheap
    std::int64_t* mP = nullptr;                ///< prefix sums at cell nodes, t slowest
    std::size_t mCount = 0;
    void allocate(std::size_t n);

    std::int64_t node(int i, int j, int k) const
    {
        return mP[(std::size_t(k) * mNy + j) * mNx + i];
    }
    __int128 prefixScaled(double x, double y, double t) const;
};

} // namespace cubist::analysis
