#pragma once
// Recipes for solids (issue 11, item 2): how a style's worms, kd-tree or shards are made, one
// struct per kind. Every field is declared once, in recipes.cpp's visit (JSON name, default,
// range, and the library option it sets, e.g. GrowOptions::separation): reading, writing,
// checking and hashing all go through that declaration, so no field can be left out of the
// cache key of the solids made from it. `cubist grow` and `cubist render` both build here.
#include <cubist/core/progress.h>
#include <cubist/solids/shards.h>
#include <cubist/solids/solid.h>
#include <cubist/style/params.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace cubist::volume {
class Cube;
}

namespace cubist::pipeline {

/// Reports progress of one named stage ("analyze ...", "grow worms", ...); the returned
/// function is called with (done, total) until the next stage starts.
using StageProgress = std::function<ProgressFn(const std::string& stage)>;

/// Worms grown along a vector field (growth::growCurves, growth::makeWorms).
struct WormRecipe {
    /// "flow" (optical flow, computed and cached), "isodensity:NAME" (the constant-density
    /// field of the float field NAME, analysis::computeIsoDensityFlow, computed and cached as
    /// the cube's "flow"), "constant:dx,dy", "shards:LINES.json" (the shard flow of cutting
    /// lines; the file is an input, hashed by content) or the name of a vec3 field of the cube.
    std::string field = "flow";
    double separation = 8;        ///< d_sep, voxels
    double minSeparation = 3;     ///< d_sep where importance is highest (with density)
    bool density = false;         ///< importance-driven density ("density": "importance")
    double importanceRef = 0;     ///< importance where d_sep reaches minSeparation; 0: the field's maximum
    double testRatio = 0.5;       ///< a curve ends closer than testRatio * d_sep to an older one
    double step = 1;              ///< integration step, frames
    std::string integrator = "rk2";
    int minFrames = 2;            ///< shorter curves are dropped
    double spacing = 4;           ///< B-spline control points every `spacing` frames
    bool orientation = false;     ///< compute orientation: the worms get an "orientation" track
    bool importanceTrack = false; ///< compute importance (also without density): an "importance" track
    /// The field that "flow" is computed from (optical flow, when the cube has no "flow");
    /// "": see flowFieldOf. ("isodensity:NAME" names its own field.)
    std::string flowField;
    double eps = 1e-3;            ///< "isodensity:NAME"'s regulariser (FlowOptions::eps)
    /// "isodensity:NAME" only: each worm is moved back onto the density it was born at after
    /// each frame's step (GrowOptions::level).
    bool keepLevel = true;
    /// "[MAP:]FIELD": a float field whose value the worms record ("value" track) and take
    /// their colour from through the colour map MAP (ColourMap::named; default viridis), as
    /// on a scalar volume (issue 14); "": the cube's colour. Needed on a cube without colour.
    std::string colour;
    double colourMin = 0, colourMax = 0; ///< the map's range; both 0: the field's range
    bool operator==(const WormRecipe&) const;
    bool operator!=(const WormRecipe& o) const { return !(*this == o); }
};

/// Kd-tree cells from importance (solids::buildKdTree).
struct KdTreeRecipe {
    int depth = 6;
    double slab = -1;     ///< slab half-width, frames; < 0: a quarter second at the cube's fps
    double balance = 0.1;
    double spacing = 4;
    /// What the cuts balance: "colour" (the colour's importance, analysis::computeImportance,
    /// computed and cached) or "gradient:NAME" (the importance of the float field NAME,
    /// analysis::scalarImportance, cached as that field's importance; issue 14 item 3). Cells get r, g, b
    /// tracks only from a cube with colour: on a scalar volume colour them by a field
    /// (the style file's data.colour).
    std::string importance = "colour";
    bool operator==(const KdTreeRecipe&) const;
    bool operator!=(const KdTreeRecipe& o) const { return !(*this == o); }
};

/// Shard solids of cutting lines (solids::shardSolids); the lines are an input, not a field.
struct ShardRecipe {
    double spacing = 4;
    bool operator==(const ShardRecipe&) const;
    bool operator!=(const ShardRecipe& o) const { return !(*this == o); }
};

/// One field of a recipe as its declaration names it: for walking every field (tests, docs).
struct RecipeField {
    std::string key;    ///< JSON name
    std::string option; ///< library option, e.g. "GrowOptions::separation"
};
std::vector<RecipeField> fieldsOf(const WormRecipe&);
std::vector<RecipeField> fieldsOf(const KdTreeRecipe&);
std::vector<RecipeField> fieldsOf(const ShardRecipe&);

/// JSON object of every field (compact, keys sorted: the canonical text that hash() hashes).
std::string toJson(const WormRecipe&);
std::string toJson(const KdTreeRecipe&);
std::string toJson(const ShardRecipe&);
/// Reads a JSON object; missing keys keep their defaults. Throws ValueError "NAME: KEY = VALUE:
/// expected ..." for an unknown key, a value of another type or one outside its range.
WormRecipe wormRecipeFromJson(const std::string& json, const std::string& name);
KdTreeRecipe kdTreeRecipeFromJson(const std::string& json, const std::string& name);
ShardRecipe shardRecipeFromJson(const std::string& json, const std::string& name);
/// fnv1a64 of toJson.
std::uint64_t hash(const WormRecipe&);
std::uint64_t hash(const KdTreeRecipe&);
std::uint64_t hash(const ShardRecipe&);
/// Throws ValueError naming the library option ("GrowOptions::separation 0 is outside ...")
/// for a field outside its range (what the build functions check first).
void validate(const WormRecipe&);
void validate(const KdTreeRecipe&);
void validate(const ShardRecipe&);

/// The field a worm recipe's flow is computed from: NAME of "isodensity:NAME", else flowField
/// when set, else the cube's colour, else the colour's field when set, else the cube's only
/// field. Throws ValueError naming WormRecipe flow_field and listing the cube's fields when
/// none of these is there.
std::string flowFieldOf(const WormRecipe&, const volume::Cube&);

/// A recipe's "colour" split: the map's name (viridis when not given) and the field ("" when
/// the worms take the cube's colour).
struct ColourSpec {
    std::string map, field;
};
ColourSpec colourOf(const WormRecipe&);

/// What a style's solids are made from, in one place.
struct StyleRecipe {
    enum class Kind { None, Worms, KdTree, Shards } kind = Kind::None;
    WormRecipe worms;
    KdTreeRecipe kdTree;
    ShardRecipe shards;
};
/// paint: worms of separation 6, density from importance down to 3 (when paint.importance_scale
/// < 1) and an orientation track (paint.orientation "track"); voronoi: worms of separation 14;
/// tiles: a kd-tree as deep as the deepest tiles.depth / depth_keys; shards: shard solids (the
/// style itself draws from the cutting lines and the video); mosaic, slice: none.
StyleRecipe defaultRecipe(const style::StyleParams&);

/// The cache key of solids made from a recipe: "<kind> recipe v1|" + the recipe's hash + the
/// cache keys of the fields they were made from (analysis::cacheKey; the cube's identity for
/// a field of the cube itself; the content of a lines file).
std::string cacheKey(const WormRecipe&, const volume::Cube&, const std::string& inputPath);
std::string cacheKey(const KdTreeRecipe&, const volume::Cube&, const std::string& inputPath);

struct BuildReport {
    std::vector<std::string> notes; ///< why cached fields were recomputed
    std::int64_t born = 0, tooClose = 0, leftVolume = 0, dropped = 0; ///< worms: growth::GrowStats
};

/// Worms from the cube (which must hold colour): computes (and caches beside `cachePath`,
/// when not empty) the fields the recipe needs that the cube lacks, then grows and fits.
/// Throws ValueError naming the option for a recipe outside its ranges.
std::vector<solids::Solid> buildWorms(volume::Cube&, const std::string& cachePath, const WormRecipe&,
                                      const StageProgress& = {}, BuildReport* = nullptr);
/// Whether buildWormsStreamed makes this recipe's worms of `input` (issue 15, item 4): a
/// chunked .vdb (volume::vdbChunkFrames > 0) of colour video, worms along its optical flow
/// ("flow", computed from the colour) coloured by the video. Reads the header only; false for
/// anything it cannot read.
bool streamsWorms(const std::string& input, const WormRecipe&);
/// The bytes of colour and fields that a window of buildWormsStreamed holds, about
/// (CUBIST_STREAM_WINDOW, a size such as 256M, sets another).
inline constexpr std::int64_t kStreamWindowBytes = std::int64_t(512) << 20;
/// The frames a window of buildWormsStreamed advances by: a multiple of 8 from 8 to 1024 such
/// that K + 8 frames of `frameBytes` take about kStreamWindowBytes.
int streamWindowStep(double frameBytes);
/// buildWorms(loadCube(input), input, recipe) without holding the cube: its fields are
/// computed window by window into the cache (analysis::ensureFieldsStreamed) and the worms
/// grown a window at a time from it (growth::growWormsStreamed), the same worms bit for bit.
/// Memory: a window of K + 8 frames (streamWindowStep) of colour and fields, the live curves
/// and the finished worms. Throws
/// IoError when the cache cannot be written (the fields are not held), ValueError as buildWorms.
/// With `sink`, each worm goes to it as it is finished (not in id order) and none is returned.
std::vector<solids::Solid> buildWormsStreamed(const std::string& input, const WormRecipe&, const StageProgress& = {},
                                              BuildReport* = nullptr,
                                              const std::function<void(solids::Solid&&)>& sink = {});
std::vector<solids::Solid> buildKdTree(volume::Cube&, const std::string& cachePath, const KdTreeRecipe&,
                                       const StageProgress& = {}, BuildReport* = nullptr);
std::vector<solids::Solid> buildShardSolids(const volume::Cube&, const std::vector<solids::CuttingSurface>& lines,
                                            const ShardRecipe&);

} // namespace cubist::pipeline
