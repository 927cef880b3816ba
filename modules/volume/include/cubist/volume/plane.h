#pragma once
// Cutting planes through a cube (the paper's Figure 2, after Fels and Mase): time slices,
// x-t and y-t slices, oblique planes, and planes keyframed over output time.
#include <cubist/core/vec3.h>
#include <cubist/volume/cube.h>

#include <string>
#include <vector>

namespace cubist::volume {

/// A sampling lattice on a plane, in index space: output pixel (i, j) (row j from the top)
/// samples the cube at origin + (i + 0.5) * du + (j + 0.5) * dv.
struct SliceGeometry {
    Vec3 origin, du, dv;
    int width = 0, height = 0;
    Vec3 pixelCenter(int i, int j) const { return origin + (i + 0.5) * du + (j + 0.5) * dv; }
};

struct PlaneSpec {
    enum class Kind { Time, XT, YT, PointNormal, ThreePoints };
    Kind kind = Kind::Time;
    double value = 0; ///< Time: t; XT: row y; YT: column x (index units)
    /// PointNormal: centre, normal and an up vector (default: -y, "up" on screen, or +t when
    /// the normal is along y). extentW/H: size on the plane in voxels (0: fit the volume).
    Vec3 center, normal{0, 0, 1}, up{0, 0, 0};
    double extentW = 0, extentH = 0;
    /// ThreePoints: top-left, top-right and bottom-left corners of the output.
    Vec3 p0, p1, p2;

    static PlaneSpec time(double t);
    static PlaneSpec xt(double y);
    static PlaneSpec yt(double x);
    static PlaneSpec pointNormal(Vec3 c, Vec3 n, Vec3 up = {0, 0, 0});
    static PlaneSpec threePoints(Vec3 p0, Vec3 p1, Vec3 p2);
    std::string describe() const;
};

/// Resolves a plane to a lattice. outW/outH: output pixels (0: one pixel per voxel along that
/// axis; one of them 0 keeps square pixels). Throws ValueError for a degenerate plane (zero
/// normal, up parallel to normal, collinear points), for an output larger than kMaxPlaneSide
/// on a side, and (checkMemory) for one RGBA float image of it beyond the memory budget.
/// Time slices span the frame exactly; x-t puts x across and t down; y-t puts t across and y
/// down; oblique planes are fitted to the cube's projection unless an extent is given.
SliceGeometry resolvePlane(const PlaneSpec&, const CubeInfo& dims, int outW = 0, int outH = 0);

/// A plane keyed at an output frame. Between keys, centre, normal, up and extent are
/// linearly interpolated (normal and up renormalised); before the first and after the last
/// key the nearest key holds.
struct PlaneKey {
    double frame = 0;
    PlaneSpec plane;
    std::string file; ///< the keys file it was read from (printable), for messages; may be empty
    int index = -1;   ///< its place in that file
};

/// Limits of keyed planes: output frames (the cap of --frames), coordinates and vector
/// components in voxels, and the side of a plane's extent and of its output image in pixels.
inline constexpr int kMaxPlaneFrames = 1000000;
inline constexpr long long kMaxPlaneCoordinate = 1000000;
inline constexpr int kMaxPlaneSide = 65536;

/// Reads keys from JSON: {"frames": N, "keys": [{"frame": 0, "center": [x,y,t],
/// "normal": [..], "up": [..], "extent": [w,h]} | {"frame": 0, "time": 12} | ...]}.
/// Returns keys sorted by frame; `frames` receives N (default: last key frame + 1).
/// Throws IoError/ValueError naming the file and the key at fault, including values beyond
/// the limits above (frames in [1, 10^6], key frames within +-10^6, coordinates within
/// +-10^6 voxels, extents at most 65536, a zero normal). Only regular files of at most
/// kMaxTextInputBytes (16 MiB) are read; JSON nested deeper than 64 levels is refused.
std::vector<PlaneKey> readPlaneKeys(const std::string& path, int& frames);
/// The same from JSON text, touching no file (a fuzzer's entry point); `name` is what errors
/// name. Throws only cubist::Error.
std::vector<PlaneKey> parsePlaneKeys(const std::string& text, const std::string& name, int& frames);

/// The lattice at output frame T of a keyed plane. The output size is fixed over the sequence
/// (outW/outH as in resolvePlane, taken from the first key when 0). Errors name the keys file
/// and the key (or the two keys) at fault when the keys carry them.
SliceGeometry interpolatePlane(const std::vector<PlaneKey>&, double T, const CubeInfo& dims,
                               int outW, int outH);

} // namespace cubist::volume
