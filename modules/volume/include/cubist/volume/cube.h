#pragma once
// A space-time cube: named OpenVDB grids in index space (x, y, t) plus what the source was.
// This header is light (no OpenVDB); include <cubist/volume/vdb.h> to reach the grids.
#include <cubist/core/vec3.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cubist::volume {

/// Voxel (i, j, k) is pixel column i, row j (row 0 at the top of the frame) of frame k for a
/// video; for a scientific volume it is the sample (i, j, k) of the source grid, and
/// world = origin + spacing * index.
struct CubeInfo {
    std::string kind = "volume"; ///< "video" or "volume"
    int width = 0, height = 0, depth = 0; ///< voxels along x, y, t (or z)
    int firstFrame = 0;   ///< source frame number held at t = 0 (after --frames)
    int sourceFrames = 0; ///< frames (or slices) in the whole source
    double fps = 0;       ///< frames per second for video, 0 for volumes
    double scale = 1;     ///< spatial scale applied at ingest
    std::string source;   ///< the path it was loaded from (for a .vdb: that file, the one
                          ///< errors name, not what its metadata records)
    std::string madeFrom; ///< a .vdb's recorded source (what it was first made from); empty
                          ///< otherwise. Saved as the "source" metadata when set.
    std::string colorSpace; ///< "linear-srgb" for video colour, empty for data
    Vec3 spacing{1, 1, 1}, origin{0, 0, 0};
    /// Index to world (issue 14): index axis a (x, y, t) runs along world axis axes[a] of the
    /// dataset, so world[axes[a]] = origin[a] + spacing[a] index[a]. {0, 1, 2} except for a
    /// turned (swept) cube (pipeline::sweepCube), whose spacing and origin are permuted with
    /// its axes; saved in a .vdb's metadata ("world_axes") when not the identity.
    std::array<int, 3> axes{0, 1, 2};

    bool turned() const { return axes[0] != 0 || axes[1] != 1 || axes[2] != 2; }
    /// The dataset's world position of index-space point p (x, y, t).
    Vec3 toWorld(const Vec3& p) const
    {
        const double idx[3] = {p.x, p.y, p.z}, sp[3] = {spacing.x, spacing.y, spacing.z}, og[3] = {origin.x, origin.y, origin.z};
        double w[3];
        for (int a = 0; a < 3; ++a) w[axes[a]] = og[a] + sp[a] * idx[a];
        return {w[0], w[1], w[2]};
    }

    std::int64_t voxelCount() const { return std::int64_t(width) * height * depth; }
};

enum class FieldType { Float, Vec3 };
const char* toString(FieldType);

/// A field (grid) summary. min/max are over all voxels (for Vec3: over all components).
struct FieldInfo {
    std::string name;
    FieldType type = FieldType::Float;
    double min = 0, max = 0;
    bool rangeKnown = false;
    std::int64_t activeVoxels = 0;
    std::int64_t memoryBytes = 0;
};

/// Standard field names.
inline constexpr const char* kColorField = "color"; ///< Vec3, linear-light RGB
inline constexpr const char* kAlphaField = "alpha"; ///< Float, straight alpha in [0,1]

struct CubeGrids; // defined in vdb.h

class Cube {
public:
    Cube();
    CubeInfo info;

    std::vector<std::string> fieldNames() const;
    bool hasField(const std::string& name) const;
    /// Throws ValueError listing the fields present when `name` is absent.
    FieldType fieldType(const std::string& name) const;
    /// Summaries of every field; ranges computed from the voxels when not cached.
    std::vector<FieldInfo> fields() const;
    /// The one field to use when a caller names none: "color" if present, else the only
    /// field; throws ValueError when ambiguous.
    std::string defaultField() const;

    const std::shared_ptr<CubeGrids>& grids() const { return mGrids; }

private:
    std::shared_ptr<CubeGrids> mGrids;
};

} // namespace cubist::volume
