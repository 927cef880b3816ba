#pragma once
// What a style is drawn from, built from files: loads, computes and caches only what the
// chosen style needs (needsOf): worms grown along the optical flow for paint and Voronoi, the
// kd-tree from importance for tiles, the video streamed through a ring for shards and mosaics,
// the cube for slices. Derived fields and the solids made from them are cached in the input's
// cache folder (analysis::cacheDir: <input>.cubist-cache/ by default). The CLI and, later, the
// viewer build their scenes here.
#include <cubist/core/progress.h>
#include <cubist/pipeline/recipes.h>
#include <cubist/pipeline/sweep.h>
#include <cubist/solids/solid.h>
#include <cubist/style/params.h>
#include <cubist/style/ring.h>
#include <cubist/style/styles.h>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace cubist::pipeline {

using style::FrameSource;
using style::Scene;
using style::StyleParams;

struct SceneRequest {
    std::string input;            ///< video, image or EXR sequence, or .vdb
    std::string solids;           ///< precomputed solids (.cbs); empty: grow or build them
    bool importanceLayer = false; ///< also load the cube and its importance (an EXR layer)
    /// How the worms of paint and Voronoi are grown; none: the style's defaultRecipe.
    std::optional<WormRecipe> worms;
    /// How the kd-tree of tiles is built; none: the style's defaultRecipe.
    std::optional<KdTreeRecipe> kdTree;
    /// A volume turned so that this axis is swept like t (sweepCube) before anything is made
    /// from it: the cube is loaded whole, and neither its fields nor its solids are cached (as
    /// grow --sweep). A video refuses any axis but z.
    SweepAxis sweep = SweepAxis::Z;
};

/// Owns everything a Scene points to.
struct SceneData {
    Scene scene;
    std::unique_ptr<volume::Cube> cube;          ///< when loaded (see SceneRequest, needsOf)
    std::unique_ptr<FrameSource> video, videoB;
    std::vector<solids::Solid> solids;
    std::string solidsMetadata;
    std::vector<std::string> notes;              ///< why cached fields were recomputed, and which defaults shrank
    /// The parameters in effect: those given, with what had to shrink to fit a short clip
    /// (the shards and mosaic rings hold at most the clip's frames; notes say so). Make the
    /// style from these.
    StyleParams params;
    SceneData() = default;
    SceneData(const SceneData&) = delete;
    SceneData& operator=(const SceneData&) = delete;
};

/// Throws IoError/ValueError naming the file for unreadable input, missing cutting lines, a
/// second video that cannot be read, or a recipe field outside its range (naming the option,
/// e.g. GrowOptions::separation).
std::unique_ptr<SceneData> buildScene(const StyleParams&, const SceneRequest&, const StageProgress& = {});

/// `--recipe FILE` of `cubist render` and `cubist view`: the file's keys over the style's
/// default recipe (defaultRecipe) into `req.worms` (paint, voronoi) or `req.kdTree` (tiles).
/// The file alone is read first, so that a bad key or value is named with the file (never a
/// default's). Throws IoError naming an unreadable file, ValueError for a style that makes no
/// solids from a recipe, or for a request that has precomputed solids already.
void applyRecipeFile(const StyleParams&, const std::string& file, SceneRequest& req);

} // namespace cubist::pipeline
