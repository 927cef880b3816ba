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
#include <cubist/solids/solids_file.h>
#include <cubist/style/params.h>
#include <cubist/style/ring.h>
#include <cubist/style/styles.h>
#include <cubist/volume/plane.h>

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace cubist::pipeline {

using style::FrameSource;
using style::Scene;
using style::StyleParams;

/// Frames first..last of an input (inclusive); empty when last < first.
struct FrameWindow {
    int first = 0, last = -1;
    bool empty() const { return last < first; }
    int count() const { return empty() ? 0 : last - first + 1; }
};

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
    /// The source times the output samples (render --frames A:B: sourceTimesOf), in frames of
    /// the input; none: all. Paint, voronoi and tiles then load, analyse and grow only the
    /// frames of windowFrames (the window plus the margins of each stage), and shift the solids
    /// so that the style draws source frame t where the whole run draws it. Only for solids
    /// made here from an input whose header gives its frame count (a video, a .vdb), with no
    /// importance layer, no data mapped, no sweep; otherwise, and where the window with its
    /// margins covers the whole input, the whole input as before.
    std::optional<std::array<double, 2>> sourceTimes;
    /// Frames of the worms grown before the window and after it (the grower's look-back and
    /// look-ahead; README, "render --frames: the window and its margins").
    int wormLookBack = 24;
    /// Frames of the kd-tree's cells built before and after the window, beyond its slab.
    int kdLookBack = 24;
    /// Leave the worms in their solids file (SceneData::solidsFile) where the style draws
    /// each frame from those alive near it (drawsFromLiveSolids: paint) and they come whole
    /// from a file: given (`solids`), cached for the whole input, or grown streamed from a
    /// chunked cube straight into the cache (issue 15, item 4). makeSceneStyle then reads them
    /// a window of frames at a time: the same frames, holding only the live worms. Off: the
    /// scene holds every solid (SceneData::solids), as the viewer wants.
    bool windowSolids = false;
};

/// Owns everything a Scene points to.
struct SceneData {
    Scene scene;
    std::unique_ptr<volume::Cube> cube;          ///< when loaded (see SceneRequest, needsOf)
    std::unique_ptr<FrameSource> video, videoB;
    std::vector<solids::Solid> solids;
    /// The solids left in their file (SceneRequest::windowSolids); then `solids` is empty and
    /// makeSceneStyle reads them a window at a time.
    std::shared_ptr<const solids::SolidsReader> solidsFile;
    std::string solidsMetadata;
    std::vector<std::string> notes;              ///< why cached fields were recomputed, and which defaults shrank
    /// The input's frames loaded, analysed and grown over (SceneRequest::sourceTimes); empty:
    /// all of them. The cube (when kept) holds these, its frame 0 being window.first; the
    /// solids are shifted by window.first into the input's frame numbers, and scene.depth is
    /// the input's frame count.
    FrameWindow window;
    /// The parameters in effect: those given, with what had to shrink to fit a short clip
    /// (the shards and mosaic rings hold at most the clip's frames; notes say so). Make the
    /// style from these.
    StyleParams params;
    SceneData() = default;
    SceneData(const SceneData&) = delete;
    SceneData& operator=(const SceneData&) = delete;
};

/// The least and greatest source time that output frames T0..T1 sample through the style's
/// time curve (StyleParams::time, piecewise linear: its ends and keys) shifted by
/// transform.timeShift, widened by the solids' time jitter (transform.jitterTime).
std::array<double, 2> sourceTimesOf(const StyleParams&, int T0, int T1);
/// The same for cutting planes (render's plane options): the least and greatest t of the
/// planes' corner pixels (a plane is linear, so its extremes are at its corners), shifted and
/// widened as above (on a plane the time curve is not applied).
std::array<double, 2> sourceTimesOf(const StyleParams&, const std::vector<volume::SliceGeometry>& planes);

/// The frames buildScene loads for `r.sourceTimes` out of `sourceFrames`: the frames the
/// times fall between, grown by the grower's look-back (paint, voronoi: r.wormLookBack either
/// side) or the kd-tree's slab and look-back (tiles), then by the fields' margins
/// (analysis/margins.h: framesToLoad with the recipe's fields: flow, importance, orientation). Empty
/// when the request takes the whole input (no times, another style, given solids).
FrameWindow windowFrames(const StyleParams&, const SceneRequest& r, int sourceFrames, double fps);

/// Throws IoError/ValueError naming the file for unreadable input, missing cutting lines, a
/// second video that cannot be read, or a recipe field outside its range (naming the option,
/// e.g. GrowOptions::separation).
std::unique_ptr<SceneData> buildScene(const StyleParams&, const SceneRequest&, const StageProgress& = {});

/// The style of a built scene: makeStyle(d.params, d.scene), or, where the solids are left in
/// their file (SceneData::solidsFile), a WindowedStyle reading them `chunk` output frames at a
/// time (0: CUBIST_SOLIDS_CHUNK, else 16). Throws as makeStyle, and ValueError naming
/// CUBIST_SOLIDS_CHUNK for a value that is not a count from 1 to 1000000.
std::unique_ptr<style::Style> makeSceneStyle(const SceneData& d, int chunk = 0);

/// `--recipe FILE` of `cubist render` and `cubist view`: the file's keys over the style's
/// default recipe (defaultRecipe) into `req.worms` (paint, voronoi) or `req.kdTree` (tiles).
/// The file alone is read first, so that a bad key or value is named with the file (never a
/// default's). Throws IoError naming an unreadable file, ValueError for a style that makes no
/// solids from a recipe, or for a request that has precomputed solids already.
void applyRecipeFile(const StyleParams&, const std::string& file, SceneRequest& req);

} // namespace cubist::pipeline
