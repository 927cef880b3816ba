#pragma once
// Vector fields for growth: an interface, not a type. Optical flow from the analysis module,
// any vec3 grid of a cube, a constant, or a function (analytic tests) plug in alike.
#include <cubist/core/vec3.h>
#include <cubist/solids/shards.h>
#include <cubist/volume/cube.h>

#include <array>
#include <functional>
#include <memory>
#include <string>

namespace cubist::growth {

/// A field over an index-space box [-0.5, W-0.5] x [-0.5, H-0.5] x [-0.5, D-0.5]; at(p) is
/// (dx, dy, dt) in voxels, with dt > 0 where curves are grown. Not thread-safe.
class VectorField {
public:
    virtual ~VectorField() = default;
    virtual Vec3 at(const Vec3& p) = 0;
    virtual std::array<int, 3> extent() const = 0;
    /// The cube the field is a grid of (gridField), else null: the grower reads where its
    /// video holds still from the cube's colour (GrowOptions::still).
    virtual const volume::Cube* cube() const { return nullptr; }
};

/// The same vector everywhere in a W x H x D box.
std::unique_ptr<VectorField> constantField(Vec3 v, int W, int H, int D);
/// f(p) over a W x H x D box.
std::unique_ptr<VectorField> functionField(std::function<Vec3(const Vec3&)> f, int W, int H, int D);
/// A vec3 grid of a cube sampled trilinearly (e.g. the analysis module's "flow"). The cube
/// must outlive the field. Throws ValueError when the field is missing or not vec3.
std::unique_ptr<VectorField> gridField(const volume::Cube&, const std::string& name);

/// A dataset's vector field (a velocity, say: world components, any sign along the sweep)
/// projected into the sweep's plane: its two in-plane world components (the cube's axes:
/// x and y index axes run along world axes info.axes[0] and [1]) in voxels (divided by the
/// spacing), scaled so that the fastest in-plane motion anywhere in the grid is `speed`
/// voxels a slice, and one slice along the sweep: (k vx / sx, k vy / sy, 1). Where the field
/// is 0 (outside a resampled domain) worms stand still; an all-zero field gives k = 0. The
/// cube must outlive the field. Throws ValueError when the field is missing or not vec3,
/// holds a non-finite value, or speed is not in (0, 10^6].
std::unique_ptr<VectorField> projectedField(const volume::Cube&, const std::string& name, double speed = 1.0);

/// The shard flow of key-framed cutting lines over a W x H frame and D frames (section 3.2:
/// the paper grows its worms along it), (dx, dy, 1). Cross-sections are cached per time.
std::unique_ptr<VectorField> shardFlowField(std::vector<solids::CuttingSurface> lines, int W, int H, int D,
                                            double eps = 1.0);

} // namespace cubist::growth
