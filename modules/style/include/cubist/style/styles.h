#pragma once
// Styles (Klein et al. 2002, section 4, @cite klein2002): created by name from StyleParams,
// each evaluates the rendering solids at the sampling time t(T) of an output time T and says
// what the frame contains as a DrawList. Styles know nothing of EXR or OpenGL.
#include <cubist/solids/shards.h>
#include <cubist/solids/solid.h>
#include <cubist/draw/drawlist.h>
#include <cubist/style/params.h>
#include <cubist/volume/plane.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace cubist::volume {
class Cube;
}

namespace cubist::style {

using draw::DrawList;
class FrameSource;

/// What a style is drawn from. Only what the chosen style needs must be set (see needsOf).
struct Scene {
    int width = 0, height = 0, depth = 0; ///< the source video's frame size and frame count
    double fps = 24;
    const std::vector<solids::Solid>* solids = nullptr;
    /// Where `solids` are some of a larger set (pipeline::WindowedStyle: those alive near the
    /// frames drawn): each one's index in the whole set, which its sprites and cells carry as
    /// their id (1 + the index); null: its index in `solids`.
    const std::vector<std::uint32_t>* solidIndex = nullptr;
    std::string solidsName;                    ///< where the solids came from (a .cbs path), for messages
    std::vector<solids::CuttingSurface> lines; ///< shards: the cutting lines
    FrameSource* video = nullptr;              ///< shards, mosaic: the frames
    FrameSource* videoB = nullptr;             ///< shards: the second video (shards.video_b)
    const volume::Cube* cube = nullptr;        ///< slice: the cube to cut
    /// Images the parameters name by file (paint.atlas, *.texture), loaded by the pipeline
    /// (pipeline::loadStyleTextures): a style opens no file.
    std::map<std::string, draw::TexturePtr> textures;
};

/// What a style needs computed, so that a pipeline computes, loads and keeps nothing else.
struct Needs {
    bool worms = false;        ///< worm solids (grown along the flow)
    bool kdCells = false;      ///< kd-tree solids
    bool shardLines = false;   ///< cutting lines
    bool video = false;        ///< frames through a ring buffer
    bool cube = false;         ///< the whole cube in memory
    bool importance = false;   ///< worms with an "importance" track / kd-tree from importance
    bool orientation = false;  ///< worms with an "orientation" track
    int ring = 0;              ///< N of the ring buffer
    /// Float fields of the cube the style maps (StyleParams::data), where the solids lack them:
    /// the pipeline samples them along the worms (paint, voronoi) and as each kd-tree cell's
    /// mean per frame (tiles) into tracks of their names, and streams shards' frames from the
    /// field (each texel its value) instead of the colour; the style only reads them.
    std::vector<std::string> fields;
};
Needs needsOf(const StyleParams&);

class Style {
public:
    virtual ~Style() = default;
    /// The frame at output time T. Deterministic; parallel inside (TBB) where it pays.
    virtual DrawList frame(double T) = 0;
    /// The same into `out`, reusing its storage (a player drawing a sequence allocates once).
    virtual void frame(double T, DrawList& out) { out = frame(T); }
    /// What a cutting plane through the solids shows (paper section 4: the run time passes a
    /// plane through the cube and draws one primitive for each solid it meets): output pixel
    /// (i, j) shows what lies at plane.pixelCenter(i, j) in index space (x, y, t), with t in
    /// source frames (the time curve `time` is not applied: the plane says where in time it
    /// cuts; T, the output frame, drives only parameters keyed over output time). The draw
    /// list is plane.width x plane.height. The default draws time planes only (through
    /// frameAtTime) and refuses others naming the style; styles that cut at any angle
    /// override it.
    virtual void frame(const volume::SliceGeometry& plane, double T, DrawList& out);
    /// The frame at source time t for output frame T: what frame(T) draws when the time
    /// curve gives t. Default: refuses, naming the style.
    virtual void frameAtTime(double t, double T, DrawList& out);
    /// The style's name, for messages.
    virtual const char* name() const = 0;
};

/// True when `plane` is a time slice of a W x H frame at one t (du = +x, dv = +y, one voxel
/// per pixel, covering the frame exactly): `t` receives its time.
bool isTimePlane(const volume::SliceGeometry& plane, int W, int H, double& t);

/// Throws ValueError naming what is missing: zero solids, solids of the wrong kind or
/// without a needed track, a kd-tree shallower than the depth asked for, no cutting lines,
/// no video, a ring larger than the video, atlas or texture images missing from the scene.
std::unique_ptr<Style> makeStyle(const StyleParams&, const Scene&);

} // namespace cubist::style
