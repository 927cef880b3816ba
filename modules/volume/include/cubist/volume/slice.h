#pragma once
// Sampling a cube's fields along a cutting plane: the speed-accuracy knob is the
// interpolation (nearest, trilinear, tricubic Catmull-Rom).
#include <cubist/core/image.h>
#include <cubist/volume/io.h>
#include <cubist/volume/plane.h>

#include <string>
#include <vector>

namespace cubist::volume {

enum class Interp { Nearest, Linear, Cubic };
/// "nearest" | "linear" (or "trilinear") | "cubic" (or "tricubic"); throws ValueError.
Interp parseInterp(const std::string&);
const char* toString(Interp);
/// Voxels beyond a sample point that an interpolation reads (0, 1, 2).
int interpRadius(Interp);

/// The voxels a set of lattices read, clipped to the cube: the window to load from a .vdb.
/// Throws ValueError ("plane ... misses the volume") when no pixel centre lies inside.
VoxelBox sliceWindow(const std::vector<SliceGeometry>&, const CubeInfo& dims, Interp);

struct SliceOptions {
    Interp interp = Interp::Linear;
    std::string field;               ///< empty: the cube's default field
    std::vector<std::string> extra;  ///< more fields, as extra channels named after them
    bool alpha = false;  ///< add an "A" channel: 1 inside the cube, 0 outside (and the
                         ///< cube's own alpha multiplied in where it has one)
};

/// Samples the slice. A Vec3 field gives channels R,G,B; a float field one channel named
/// after it. Pixels outside the cube are 0. Deterministic; parallel over rows (TBB).
/// Tricubic uses Catmull-Rom weights and clamps taps at the cube's edges.
Image sliceCube(const Cube&, const SliceGeometry&, const SliceOptions& = {});

/// One sample of a field at index-space point p (same rules as sliceCube); for tests and
/// for modules that probe a few points. Returns up to 3 components.
std::array<float, 3> sampleAt(const Cube&, const std::string& field, Vec3 p, Interp);

} // namespace cubist::volume
