#pragma once
// Sampling a cube's fields along a cutting plane: the speed-accuracy knob is the
// interpolation (nearest, trilinear, tricubic Catmull-Rom).
#include <cubist/core/image.h>
#include <cubist/volume/io.h>
#include <cubist/volume/plane.h>

#include <array>
#include <memory>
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
/// The same slice written into `out`, whose storage is reused where it is large enough (its
/// size, channels and every value are set; nothing of its old contents is left): for a caller
/// that slices frame after frame, it saves a new image's allocation and its zero fill.
void sliceCube(const Cube&, const SliceGeometry&, const SliceOptions&, Image& out);

/// sliceCube for a cube sliced many times (a viewer's): keeps, per field, an index of the
/// buffers of all its leaves (16 bytes per 8^3 voxels; 2.9 MB for a 640x480x300 cube), built
/// at the field's first slice (for that cube 20-80 ms on 2 cores under load 3 to 6, the first
/// slice included: bench_slice_vs_vtk's cubist_slicer_index_ms), so that a slice finds its
/// leaves by arithmetic instead of through the tree. The same bits as sliceCube. Cubes of more than 2^22 leaves
/// get no index (slices as sliceCube's). Building an index reads every leaf's buffer pointer,
/// so it loads the whole of a delay-loaded cube. The cube must outlive it and its grids must
/// not change meanwhile. slice() may be called from several threads at once.
class CubeSlicer {
public:
    explicit CubeSlicer(const Cube&);
    ~CubeSlicer();
    CubeSlicer(CubeSlicer&&) noexcept;
    CubeSlicer& operator=(CubeSlicer&&) noexcept;
    Image slice(const SliceGeometry&, const SliceOptions& = {}) const;
    /// The same slice written into `out`, its storage reused (see sliceCube's overload).
    void slice(const SliceGeometry&, const SliceOptions&, Image& out) const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// One sample of a field at index-space point p (same rules as sliceCube); for tests and
/// for modules that probe a few points. Returns up to 3 components.
std::array<float, 3> sampleAt(const Cube&, const std::string& field, Vec3 p, Interp);

/// Repeated sampling of one field (same rules as sliceCube), keeping the grid accessor and
/// leaf cache between calls: for integrators that probe millions of points. Not thread-safe;
/// make one per thread. The cube must outlive it.
class FieldSampler {
public:
    FieldSampler(const Cube&, const std::string& field, Interp);
    ~FieldSampler();
    FieldSampler(FieldSampler&&) noexcept;
    FieldSampler& operator=(FieldSampler&&) noexcept;
    /// Up to 3 components; 0 outside the cube.
    std::array<float, 3> at(Vec3 p);
    int components() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace cubist::volume
