#pragma once
// Builds a Float or Vec3f grid from dense slices (frames), eight slices (one leaf deep) at a
// time, leaves filled in parallel. Zero voxels stay inactive background and are not stored.
#include <cubist/core/error.h>

#include <openvdb/openvdb.h>

#include <limits>
#include <string>
#include <vector>

namespace cubist::volume::detail {

class SlabBuilder {
public:
    /// comps: 1 (FloatGrid) or 3 (Vec3fGrid). `path` names the source in errors.
    /// zStart: the t of the first slice (a chunk of a longer cube).
    SlabBuilder(int width, int height, int comps, std::string name, std::string path, int zStart = 0);
    /// Adds slice z = zStart + slicesAdded(): width*height*comps floats, row j at data + j*width*comps.
    /// Throws ValueError naming the path, field and voxel of the first NaN or Inf (checked
    /// when a slab of eight slices is flushed: here or in finish()).
    void addSlice(const float* data);
    int slicesAdded() const { return mAdded; }
    /// Flushes, prunes and returns the grid with value_min/value_max metadata.
    openvdb::GridBase::Ptr finish();

private:
    int mW, mH, mC, mZStart = 0;
    std::string mName, mPath;
    std::vector<float> mSlab; // 8 slices
    int mInSlab = 0, mAdded = 0;
    double mMin = std::numeric_limits<double>::infinity();
    double mMax = -std::numeric_limits<double>::infinity();
    openvdb::FloatGrid::Ptr mFloat;
    openvdb::Vec3fGrid::Ptr mVec;
    void flush();
};

/// Shifts every voxel of `grid` by -offset (so that offset becomes the origin) and keeps the
/// world positions through the transform. Returns a new grid.
openvdb::GridBase::Ptr shiftGrid(const openvdb::GridBase& grid, const openvdb::Coord& offset);

} // namespace cubist::volume::detail
