#pragma once
// Dense access to one time slice (frame) of a field, for analysis that works frame by frame.
#include <cubist/volume/cube.h>

#include <memory>
#include <string>
#include <vector>

namespace cubist::volume {

/// Copies frame t of `field` into `out` as width*height*comps floats (comps 1 or 3, row 0 at
/// the top, interleaved), reading the grid leaf by leaf (parallel over leaves, TBB).
/// Voxels not stored are the background (0). Returns comps. Throws ValueError for a missing
/// field or t outside 0..depth-1.
int readFrame(const Cube&, const std::string& field, int t, std::vector<float>& out);

/// Frames t0 .. t0+count-1 (clipped to the cube) one after another in `out`, as readFrame
/// would give them. Reading eight frames that share leaves (t0 a multiple of 8) touches
/// each leaf once instead of eight times. Returns comps.
int readFrames(const Cube&, const std::string& field, int t0, int count, std::vector<float>& out);

/// Builds a field from frames given in order t = 0, 1, ... (see detail::SlabBuilder);
/// `add` takes width*height*comps floats. Used by analysis to store derived grids.
class FieldWriter {
public:
    FieldWriter(const CubeInfo& info, int comps, std::string name);
    ~FieldWriter();
    FieldWriter(const FieldWriter&) = delete;
    FieldWriter& operator=(const FieldWriter&) = delete;
    /// Throws ValueError (naming the field and voxel) on NaN or Inf, here or in finishInto.
    void add(const float* frame);
    /// Adds the finished grid (with the cube's transform) to `cube`, replacing one of the same name.
    void finishInto(Cube& cube);

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace cubist::volume
