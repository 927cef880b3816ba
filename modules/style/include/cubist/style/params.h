#pragma once
// Style parameters: plain structs with documented defaults, read from and written to one JSON
// file (the CLI and, later, the viewer edit the same file). Every key is listed in README.md;
// unknown keys and out-of-range values are errors naming the file, the key and the range.
#include <cubist/draw/drawlist.h>
#include <cubist/volume/slice.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace cubist::style {

using draw::Rgb;

/// Which brush mask a stroke takes (paint.brush_select): by id, by size, by angle, or
/// stepping through the atlas over time.
enum class BrushSelect { Random, Size, Orientation, Time };
/// Where a stroke's angle comes from (paint.orientation): the solids' orientation track, the
/// direction of motion, or paint.angle.
enum class StrokeOrientation { Track, Motion, Fixed };
/// The styles (section 4 of the paper, and the plain cutting plane).
enum class StyleKind { Paint, Voronoi, Shards, Mosaic, Tiles, Slice };
/// Which way a Voronoi site's tangent segment reaches from the worm's point (voronoi.extend):
/// both ways, forward or backward along the motion, or not at all (a point Voronoi diagram).
enum class VoronoiExtend { Both, Forward, Backward, Off };
/// The JSON spellings (the only place strings stand for these).
const char* toString(BrushSelect);
const char* toString(StrokeOrientation);
const char* toString(StyleKind);
const char* toString(VoronoiExtend);
/// The style of a name ("paint", ...); false for another name.
bool styleKindOf(const std::string& name, StyleKind& out);

/// Output time T (frames of the output sequence) to sampling time t (frames of the source),
/// Klein et al. 2002 section 4: piecewise linear through `keys` (T, t) sorted by T, which
/// gives speed changes (slopes), holds (flat runs) and reversals (falling runs). Before the
/// first and after the last key, time runs on at speed 1 from the end keys. No keys: t = T.
struct TimeParams {
    std::vector<std::array<double, 2>> keys;
    double at(double T) const;
};

/// Moves every solid: in time by `timeShift` frames; in space about the frame centre by
/// scale, then rotation (degrees, clockwise on screen since y runs down), then translation
/// (pixels). Each solid adds its own random share, uniform in +-jitter, from its id and `seed`.
struct TransformParams {
    double timeShift = 0;
    std::array<double, 2> translate{0, 0};
    double rotate = 0;
    double scale = 1;
    double jitterTime = 0, jitterOffset = 0, jitterRotate = 0, jitterScale = 0;
    std::uint64_t seed = 1;
    bool identity() const;
};

/// Paint strokes (section 4.1) drawn from worm solids.
struct PaintParams {
    double length = 14;          ///< stroke length in pixels (at importance 0)
    double width = 5;            ///< stroke width in pixels
    double sizeJitter = 0.25;    ///< each stroke's size varies by +- this fraction (from its id)
    double importanceScale = 0.5;///< strokes where importance is 1 are this fraction of the size
    double stretch = 0;          ///< anticipation: the stroke extends ahead along its motion by
                                 ///< stretch * speed (px per frame) pixels
    double fraction = 1;         ///< share of the solids drawn (chosen by id: stable in time)
    double fadeFrames = 4;       ///< strokes born or ending inside the video fade over this many frames
    double opacity = 1;
    double saturation = 1;       ///< 0 grey, 1 as sampled, > 1 more saturated
    BrushSelect brushSelect = BrushSelect::Random; ///< JSON: random | size | orientation | time
    std::vector<std::string> atlas;     ///< opacity-mask images; empty: the built-in brushes
    std::string texture = "edges";      ///< none | edges | stipple | an image file
    double textureStrength = 0.25;
    StrokeOrientation orientation = StrokeOrientation::Track; ///< JSON: track | motion | fixed
    double angle = 0;                   ///< degrees, for orientation fixed (and where a track is missing)
    Rgb background{0.8f, 0.78f, 0.72f}; ///< the canvas, linear RGB
};

/// Voronoi cells (section 4.2): the tangent line of each worm at t.
struct VoronoiParams {
    double radius = 0;              ///< cone radius in pixels; 0: unbounded
    VoronoiExtend extend = VoronoiExtend::Both; ///< JSON: both | forward | backward | off
    double extent = 3;              ///< frames of motion the line extends each way
    double jitter = 4;              ///< pixels: each site's stable random offset (grown worms
                                    ///< start on a lattice, whose Voronoi cells are squares)
    double fraction = 1;
    double saturation = 1;
    std::string texture = "none";   ///< none | edges | stipple | an image file
    double textureStrength = 0.3;
    double textureScale = 1;        ///< texels per pixel
    Rgb background{0, 0, 0};
    double timeScale = 1;           ///< on planes other than time planes: pixels one frame of
                                    ///< time counts as in the 3D distance to a trajectory
};

/// Shards (section 4.3): cross-sections of key-framed cutting lines, textured from the video.
struct ShardParams {
    std::string lines;              ///< cutting-line JSON; empty: from the solids file
    int ring = 8;                   ///< N: the ring buffer holds frames t - N .. t + N
    double zoom = 1;                ///< texture zoom about each shard's centroid (> 1 magnifies)
    double zoomJitter = 0.15;       ///< per-shard +- fraction
    double timeOffset = 0;          ///< frames
    double timeBySize = 0;          ///< plus this many frames times sqrt(shard area / frame area)
    double timeJitter = 4;          ///< per-shard +- frames
    std::string texture = "none";
    double textureStrength = 0.3;
    std::string videoB;             ///< a second video of the same size; empty: none
    double fractionB = 0.5;         ///< share of the shards filled from it
    double outline = 1;             ///< pixels of line along the cutting lines
    Rgb outlineColour{0, 0, 0};
    double saturation = 1;
};

/// Hockney-like photo mosaics (section 4.3): a grid of cutting lines, each tile its own photo.
struct MosaicParams {
    int cols = 6, rows = 4;
    int ring = 8;
    double rotateJitter = 4;        ///< degrees, per tile
    double zoomJitter = 0.06;
    double timeJitter = 4;          ///< frames, per tile
    double border = 2;              ///< pixels
    Rgb borderColour{0.9f, 0.9f, 0.88f};
    double saturation = 1;
    std::uint64_t seed = 7;
};

/// Abstract tiles (section 4.4): kd-tree cells at a depth, filled with their mean colour.
struct TileParams {
    double depth = 6;               ///< fractional depths blend children over their parents
    std::vector<std::array<double, 2>> depthKeys; ///< (T, depth): depth over output time
    double lineWidth = 1;
    Rgb lineColour{0, 0, 0};
    double saturation = 1;
    double depthAt(double T) const;
};

/// A plain cutting plane through the cube (the foundation's slices) at each t: the plane
/// through the frame centre at time t with this normal (0, 0, 1: the frame itself).
struct SliceParams {
    std::array<double, 3> normal{0, 0, 1};
    volume::Interp interp = volume::Interp::Linear; ///< JSON: nearest | linear | cubic
    double saturation = 1;
};

/// How a data value maps onto a range (data.*.scale): linearly or by its logarithm.
enum class DataScale { Linear, Log };
const char* toString(DataScale);

/// Colour from a field at render time (issue 14, item 4): the value of `field` along each
/// solid (a track of that name; the pipeline samples the cube's float field along the worms
/// when the solids lack one) through a transfer function. Empty field: off (r, g, b tracks).
struct ColourByParams {
    std::string field;              ///< a float field of the cube (or a track of the solids)
    std::string map = "viridis";    ///< viridis | cool_to_warm | grey (unused when points are given)
    std::vector<std::array<double, 4>> points; ///< [[u, r, g, b], ...] sRGB control points, u from 0 to 1
    std::array<double, 2> range{0, 0}; ///< [lo, hi]; [0, 0]: the field's range (the pipeline fills it in)
    DataScale scale = DataScale::Linear;
    Rgb nanColour{1, 0, 1};         ///< NaN's colour, linear RGB
    bool legend = true;             ///< render writes <style>.legend.png and .exr beside the frames
};

/// A stroke parameter from a field: the value's place u in `range` (clamped, as colour) sets
/// the factor out[0] + u (out[1] - out[0]) applied to the parameter. Empty field: off.
struct ScalarByParams {
    std::string field;
    std::array<double, 2> range{0, 0}; ///< [0, 0]: the field's range
    DataScale scale = DataScale::Linear;
    std::array<double, 2> out{1, 1};   ///< factor at lo and at hi
};

/// Data mapped to rendering parameters at render time (issue 14, item 4): paint maps colour,
/// stroke size, opacity and the strength of its modulation texture (paint.texture); voronoi,
/// tiles and shards map colour only (a cell's, a tile's, a shard pixel's); mosaic and slice
/// map none (checkDataUse).
struct DataParams {
    ColourByParams colour;
    ScalarByParams size{"", {0, 0}, DataScale::Linear, {0.5, 1.5}};
    ScalarByParams opacity{"", {0, 0}, DataScale::Linear, {0.2, 1}};
    /// paint.texture_strength times the factor, clamped to [0, 1]: from a smooth stroke at 0
    /// to twice the texture at the top of the range by default.
    ScalarByParams texture{"", {0, 0}, DataScale::Linear, {0, 2}};
    /// The fields named above, each once, in the order colour, size, opacity, texture.
    std::vector<std::string> fields() const;
};

struct StyleParams {
    StyleKind style = StyleKind::Paint; ///< JSON: paint | voronoi | shards | mosaic | tiles | slice
    TimeParams time;
    TransformParams transform;
    PaintParams paint;
    VoronoiParams voronoi;
    ShardParams shards;
    MosaicParams mosaic;
    TileParams tiles;
    SliceParams slice;
    DataParams data;
};

/// The style names, in the order above.
const std::vector<std::string>& styleNames();

/// Largest style file read (a style file is a few kB; anything near this is not one).
inline constexpr std::size_t kMaxStyleFileBytes = std::size_t(1) << 20;

/// Parses a style file's JSON text; `name` is the file errors mention. Keys left out keep
/// their defaults. Throws ValueError naming the file, the key and the expected values, with
/// at most about 40 characters of a wrong value quoted and control characters escaped; JSON
/// nested deeper than 64 levels is refused. Touches no file; throws only cubist::Error (a
/// fuzzer's entry point).
StyleParams parseStyleParams(const std::string& json, const std::string& name);
/// Reads a style file: a regular file (never a FIFO or a device) of at most
/// kMaxStyleFileBytes. Throws IoError for a missing, special or oversized file.
StyleParams readStyleParams(const std::string& path);
/// Every parameter, defaults included, as JSON (what --save-params writes).
std::string toJson(const StyleParams&);

/// Refuses a data section the style cannot give a meaning to (issue 14): data.size and
/// data.opacity outside paint (voronoi's cells, tiles and shards have no stroke size or
/// opacity), any data field for mosaic and slice, and data.colour with shards.video_b (the
/// second video's shards would show no data). Throws ValueError "FILE: data.KEY.field =
/// "NAME": why (expected ...)"; `file` names the style file (or the option that set the style).
/// parseStyleParams and makeStyle call it.
void checkDataUse(const StyleParams&, const std::string& file);

} // namespace cubist::style
