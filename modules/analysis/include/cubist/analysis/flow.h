#pragma once
// Dense optical flow between consecutive frames through OpenCV, stored as a vec3 field
// (dx, dy, 1) in voxels per frame, so that solids can be grown along it (paper section 3.2).
#include <cubist/core/progress.h>
#include <cubist/volume/cube.h>

#include <string>

namespace cubist::analysis {

inline constexpr const char* kFlowField = "flow"; ///< Vec3 (dx, dy, 1)

enum class FlowMethod { Dis, Farneback };
/// "dis" | "farneback"; throws ValueError.
FlowMethod parseFlowMethod(const std::string&);
const char* toString(FlowMethod);

struct FlowOptions {
    FlowMethod method = FlowMethod::Dis;
    int disPreset = 1;   ///< DIS: 0 ultrafast, 1 fast, 2 medium
    std::string field;   ///< colour field (default: the cube's default field)
};

/// flow(x, y, t) is the forward motion from frame t to t + 1 of the pixel at (x, y), computed
/// on the frames' sRGB-encoded luma (8-bit, as OpenCV's methods expect). The last frame
/// repeats the flow of the one before (constant velocity); a one-frame cube gets (0, 0, 1).
/// Adds the grid "flow" to `cube`.
void computeFlow(volume::Cube& cube, const FlowOptions& = {}, const ProgressFn& = {});

} // namespace cubist::analysis
