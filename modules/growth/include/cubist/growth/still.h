#pragma once
// Where a video holds still (issue 12): the static background on which worms should neither
// move, nor be born, nor end, nor change their look. The same definition as the coherence
// module's measure (analysis::staticBackgroundChange), computed here from the colour cube.
#include <cubist/volume/cube.h>

#include <cstdint>
#include <vector>

namespace cubist::growth {

/// Pixel p of frame t >= 1 is still when the source's frame difference from t - 1, the mean
/// over R, G, B of |s_t - s_{t-1}| on 8-bit sRGB codes (linear colour clamped to [0, 1],
/// encoded and rounded), averaged over the box x box window centred on p (clipped to the
/// frame), is below `levels`. Frame 0 is never still (it has no predecessor). One bit per
/// voxel; frames are processed in parallel (TBB), deterministically.
class StillMask {
public:
    StillMask() = default;
    /// From the cube's default (colour) field. Throws ValueError for a box below 1 or levels
    /// not above 0, and (checkMemory) when the bits would not fit the memory budget.
    explicit StillMask(const volume::Cube& video, int box = 15, double levels = 2.0);

    bool empty() const { return mBits.empty(); }
    int width() const { return mW; }
    int height() const { return mH; }
    int depth() const { return mD; }
    /// At the pixel nearest (x, y) of frame t; false outside the frame or for t < 1 or t >= depth.
    bool at(double x, double y, int t) const;
    /// Share of the voxels of frames 1.. that are still.
    double stillFraction() const { return mFraction; }

private:
    int mW = 0, mH = 0, mD = 0;
    double mFraction = 0;
    std::vector<std::uint64_t> mBits; ///< voxel (x, y, t) at bit (t * H + y) * W + x
};

} // namespace cubist::growth
