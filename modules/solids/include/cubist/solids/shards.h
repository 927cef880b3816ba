#pragma once
// Shard-like rendering solids (Klein et al. 2002, section 3.2, @cite klein2002): cutting lines
// key-framed by an artist (a centre point and a direction), linearly interpolated between key
// frames and held outside them, with the video's boundary as four more cutting surfaces. At
// any t the shards' cross-sections are the convex faces of the lines' arrangement inside the
// frame, each named by a bit code of which side of every line it lies on.
#include <cubist/solids/solid.h>

#include <array>
#include <functional>
#include <map>
#include <cstdint>
#include <string>
#include <vector>

namespace cubist::solids {

using Point2 = std::array<double, 2>;

struct CuttingLineKey {
    double frame = 0;
    Point2 center{0, 0};
    Point2 direction{1, 0}; ///< need not be unit length; must not be zero
};

/// One swept cutting surface: its keys sorted by frame.
struct CuttingSurface {
    std::vector<CuttingLineKey> keys;
    /// Centre and unit direction at time t (linear between keys, held outside them).
    void at(double t, Point2& center, Point2& direction) const;
};

/// Largest |frame| of a cutting-line key, and largest |component| of its direction and of its
/// centre. A centre may lie outside the frame: a line entering from outside (a mosaic's edge,
/// a sweep that starts off-screen) is a line like any other, and one that misses the frame
/// cuts nothing.
inline constexpr long long kMaxKeyFrame = 1000000;
inline constexpr long long kMaxDirection = 1000000;
inline constexpr long long kMaxCentre = 1000000;

/// Reads {"lines": [{"keys": [{"frame": 0, "center": [x, y], "direction": [dx, dy]}, ...]}, ...]}.
/// Throws IoError/ValueError naming the file, the line and the key: no lines, a line without
/// keys, a zero-length direction, more than 64 lines, a frame, centre or direction beyond the
/// limits above. Only regular files of at most kMaxTextInputBytes
/// (16 MiB) are read; JSON nested deeper than 64 levels is refused.
std::vector<CuttingSurface> readCuttingLines(const std::string& path, int W, int H);
/// The same from JSON text (a solids file's metadata embeds its lines); `name` is what errors
/// name. Touches no file; throws only cubist::Error (a fuzzer's entry point).
std::vector<CuttingSurface> parseCuttingLines(const std::string& json, const std::string& name, int W, int H);

/// One shard's cross-section at a time t.
struct ShardPolygon {
    std::uint64_t id = 0;          ///< bit i set: the shard lies left of line i (cross(d, p - c) > 0)
    std::vector<Point2> vertices;  ///< convex, counter-clockwise in (x, y) with y down as stored
    std::vector<int> edgeLine;     ///< per edge (vertices[k] -> vertices[k+1]): the line it lies on, -1 the frame
    double area = 0;
};

/// The shards at time t: the frame [0, W] x [0, H] split by every line in turn (each face
/// clipped to both half-planes), faces thinner than 1e-9 of the frame's area dropped. Areas
/// sum to W * H; parallel, coincident, nearly parallel lines and lines through corners give
/// no slivers of negative area and no gaps. Deterministic.
std::vector<ShardPolygon> shardsAt(const std::vector<CuttingSurface>&, double W, double H, double t);

/// Shard `id`'s cross-section at t exactly as shardsAt gives it (the same clips in the same
/// order), into `out`; false where shardsAt has none. One clip per line: for callers that need
/// a few shards of many times.
bool shardAt(const std::vector<CuttingSurface>&, double W, double H, double t, std::uint64_t id, ShardPolygon& out);
/// The bit code of a point: which side of each line at time t it lies on.
std::uint64_t shardIdAt(const std::vector<CuttingSurface>&, double t, Point2 p);

/// The paper's shard flow at p in frame t (section 3.2): over the edges of the shard holding
/// p that lie on cutting lines (frame edges weigh 0), weight = edge length / (distance from
/// p to the edge's line + eps), velocity = the line centre's displacement from t to t + 1 plus
/// the rotation of the line's direction applied about its centre, omega z x (p - centre)
/// (the paper writes the lever arm as p's vector to the centre; this is the rigid-motion
/// form); the weighted mean, in voxels per frame. (0, 0) where the shard has no cutting edge.
/// `shards` are the cross-sections at t (shardsAt), passed in so callers can reuse them.
/// Shard solids over frames 0..D-1: one Shard solid per bit-code ID that appears, its interval
/// from the first to the last frame it is present (a shard may vanish and reappear: track
/// "present" is 1 or 0 per frame), with tracks "cx", "cy" (centroid), "area", and, when a
/// colour sampler is given, "r", "g", "b" at the centroid. The cross-sections themselves are
/// recomputed from the cutting surfaces at any t (shardsAt).
std::vector<Solid> shardSolids(const std::vector<CuttingSurface>&, int W, int H, int D,
                               const std::function<std::array<float, 3>(double x, double y, double t)>& colour = {},
                               double spacing = 4);

Point2 shardFlow(const std::vector<CuttingSurface>&, const std::vector<ShardPolygon>& shards, double t, Point2 p,
                 double eps = 1.0);

} // namespace cubist::solids
