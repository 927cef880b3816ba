#pragma once
// The viewer's state and work, without VTK (Klein et al. 2002, Figure 3 and section 4,
// @cite klein2002): the cutting plane and the output clock, the style and its parameters, the
// plane keys and the cutting lines being authored, and the rendering of the current plane
// (style -> draw list -> back end). The VTK window (window.h) only shows what this holds.
#include <cubist/core/image.h>
#include <cubist/core/vec3.h>
#include <cubist/pipeline/compose.h>
#include <cubist/pipeline/scene_builder.h>
#include <cubist/solids/shards.h>
#include <cubist/style/params.h>
#include <cubist/volume/plane.h>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace cubist::viewer {

struct ViewerOptions {
    std::string input;            ///< video, sequence or .vdb
    std::string style;            ///< paint | voronoi | ... ; empty: the style file's, else paint
    std::string params;           ///< style file
    std::string solids;           ///< precomputed solids (.cbs)
    /// Recipe of the first style's solids (worms for paint and voronoi, a kd-tree for tiles):
    /// its keys over the style's default recipe, as `cubist render --recipe` reads it.
    std::string recipe;
    std::string lines;            ///< cutting-line JSON: the lines being edited start from it
    std::string backend = "cpu";  ///< cpu | gl
    /// A volume's axis swept like t: x, y or z (pipeline::sweepCube; every style's scene is
    /// built from the turned cube, as `cubist render --sweep` builds it).
    std::string sweep = "z";
    /// Where the save keys write (the window's K, L, S keys).
    std::string saveKeys = "view_keys.json", saveLines = "view_lines.json", saveParams = "view_style.json";
    /// Render thread: a frame in flight that a newer request makes stale is abandoned at its
    /// next stage (style made, frame's draw list made), unless no frame has been finished for
    /// this long, so that a continuous drag still shows frames. 0: never abandon a frame in
    /// flight (only requests not started are dropped); huge: always abandon.
    double showEveryMs = 100;
    /// Several cubes at once (issue 14, item 5), as `cubist render --with` draws them: a second
    /// input drawn by the same style on the same plane and frame, from its own scene and style
    /// file (`withParams`; empty: the first's), composed with the first's frame
    /// (pipeline::compose: `compose` beside, above, blend or blend:W; empty: beside). Both are
    /// cut by one plane, so the second must have the first's size.
    std::string with, withParams, compose;
};

/// A slider: a continuous key of the style file, by its JSON path ("paint.fraction").
struct Slider {
    std::string key;
    double min = 0, max = 1;
};

/// Milliseconds of the last render: the style's draw list, and the back end drawing it.
struct FrameTimes {
    double styleMs = 0, drawMs = 0;
};

/// The cutting plane: a point and a unit normal in index space (x, y, t), as
/// PlaneSpec::pointNormal takes them; its lattice fits the cube (resolvePlane).
struct PlaneState {
    Vec3 center, normal{0, 0, 1};
};

class ViewerModel {
public:
    /// Checks every file first (input, style file, lines, solids): throws IoError/ValueError
    /// naming the file, before anything is built. Then builds the scene of the first style;
    /// `progress` reports its stages.
    explicit ViewerModel(const ViewerOptions&, const pipeline::StageProgress& progress = {});
    /// The same checks of the options and files alone, reading only the small files (style,
    /// lines): what `cubist view` does before it opens a display.
    static void checkInputs(const ViewerOptions&);
    ~ViewerModel();
    ViewerModel(const ViewerModel&) = delete;
    ViewerModel& operator=(const ViewerModel&) = delete;

    const volume::CubeInfo& dims() const { return mDims; }
    /// With a second input (ViewerOptions::with): the frames shown are the two composed, in
    /// this many tiles across and down (beside 2 x 1, above 1 x 2, blend 1 x 1), the first
    /// input's at the top left. Without one: 1 x 1.
    bool composed() const { return mCompose.has_value(); }
    int tilesAcross() const;
    int tilesDown() const;
    const ViewerOptions& options() const { return mOpt; }

    // --- plane and clock ---------------------------------------------------------------
    const PlaneState& plane() const { return mPlane; }
    /// Moves the plane (the normal is normalised; a zero normal is refused). The centre is
    /// kept inside the cube.
    void setPlane(Vec3 center, Vec3 normal);
    /// The time plane through the current frame.
    void resetPlane();
    /// The output frame (0 .. depth - 1): step moves it and the plane's centre along t by
    /// `frames`, wrapping at the ends.
    int frame() const { return mFrame; }
    void step(int frames);
    /// The lattice shown: the plane as a plane key resolves it (the path `slice --keys` and
    /// `render --keys` take), at `scale` times one pixel per voxel (1: full resolution; a
    /// time plane is always at full resolution, where the styles' fast path is).
    volume::SliceGeometry geometry(double scale = 1) const;
    /// The plane as the key file holds it: centre, normal, up and extent of the lattice.
    volume::PlaneKey currentKey() const;

    // --- style and parameters ----------------------------------------------------------
    style::StyleKind style() const { return mParams.style; }
    /// Builds (first time) the style's scene and makes the style. Throws what buildScene and
    /// makeStyle throw (e.g. shards without cutting lines); the previous style stays then.
    /// Once frames are drawn on the render thread (requestFrame), the scene is built and the
    /// style made there, with the next frame: this returns at once, and a style that cannot be
    /// made is reported by takeFrame (the previous style comes back, the error in message(),
    /// and cycleStyle skips it from then on).
    void setStyle(style::StyleKind);
    /// The next style that can be made (skipping those that fail, whose errors go to
    /// message()); false if none other can.
    bool cycleStyle();
    const style::StyleParams& params() const { return mParams; }
    /// The current style's solids (worms, kd cells, shards), or null (also while its scene is
    /// being built on the render thread).
    std::shared_ptr<const std::vector<solids::Solid>> solids() const;
    /// Whether the style's scene is built (scenes are built when a style is first shown).
    bool sceneReady(style::StyleKind) const;
    /// The main continuous keys of the current style, then the global time shift and jitter.
    std::vector<Slider> sliders() const;
    /// A numeric key of the style file by JSON path ("voronoi.radius"); setParam checks it as
    /// the style file's reader does (ValueError naming the key and its range) and remakes the
    /// style (on the render thread once frames are drawn there, as setStyle).
    /// With a second input the sliders and setParam act on the first input only: the second
    /// keeps its style file (but follows the style switched to and the cutting lines edited).
    double param(const std::string& key) const;
    void setParam(const std::string& key, double value);
    void saveParams(const std::string& path) const;

    // --- rendering ---------------------------------------------------------------------
    /// The current plane drawn by the current style and back end: R, G, B, A, premultiplied,
    /// linear, row 0 at the top. With a second input: both drawn on the plane, composed
    /// (tilesAcross x tilesDown tiles of the plane's lattice, or blended).
    const Image& render(double scale = 1);
    const Image& image() const { return mImage; }
    // --- rendering off the window's thread ---------------------------------------------
    /// Asks for the current plane at `scale` on the render thread and returns at once. A
    /// request that has not started when a newer one comes is dropped; one in flight is
    /// abandoned at its next stage (see ViewerOptions::showEveryMs). The render thread makes
    /// the style the request needs (building its scene the first time), then the frame. Takes
    /// what it needs (lattice, frame, style parameters, lines) now: later changes to the model
    /// do not reach it.
    void requestFrame(double scale = 1);
    /// What takeFrame found.
    enum class Taken { Nothing, Frame, Failed };
    /// On the window's thread: adopts the newest finished frame as image() (Frame), or the
    /// error of a request that failed (Failed: message() says why; a style that could not be
    /// made is replaced by the one before it, so style() may have changed). `latencyMs`
    /// receives the time from its request to now.
    Taken takeFrame(double* latencyMs = nullptr);
    /// Waits until no request is pending or being drawn, then takeFrame().
    Taken waitIdle();
    struct AsyncStats {
        /// dropped: replaced before they started; cancelled: abandoned in flight, stale;
        /// requested = drawn + dropped + cancelled + failed once idle.
        std::int64_t requested = 0, drawn = 0, dropped = 0, cancelled = 0, failed = 0;
    };
    AsyncStats asyncStats() const;
    /// Tests: called on the render thread as it starts each request, before any of its work
    /// (a latch there holds a frame in flight). Set it while no frame is asked for.
    void setRenderHook(std::function<void()>);

    /// The offline renderer's path for the same plane (pipeline::Player, what `cubist render`
    /// calls, with its own CPU rasteriser), for the benchmark's baseline: milliseconds.
    double renderOffline(double scale = 1);
    /// Primitives in the last draw list (all layers).
    std::size_t primitives() const;
    /// The lattice of image().
    const volume::SliceGeometry& shownGeometry() const { return mShown; }
    FrameTimes lastTimes() const { return mTimes; }
    const std::string& backendDescription() const { return mBackendName; }

    // --- plane keys --------------------------------------------------------------------
    /// Records the current plane as a key at the current frame (replacing one there), with
    /// the image shown for it.
    void addKey();
    std::size_t keyCount() const { return mKeys.size(); }
    /// {"keys": [{"frame", "center", "normal", "up", "extent"}...]}, sorted by frame: what
    /// `cubist slice --keys` and `cubist render --keys` read.
    std::string keysJson() const;
    void saveKeys(const std::string& path) const;
    /// The images shown when each key was recorded, in key order.
    std::vector<Image> keyImages() const;

    // --- cutting lines (Figure 3) ------------------------------------------------------
    /// A click on the 2D view at pixel (u, v) of the current image (continuous, 0..width
    /// from the left, 0..height from the top). The first click is a line's centre, the second
    /// its direction: a key of the selected line at the clicked point's frame (replacing one
    /// there), or a new line after newLine() or when there is none.
    void clickLine(double u, double v);
    /// One click that moves only the selected line's centre (`centre`) or only its direction
    /// (towards the point, from its centre), as interpolated at the clicked point's frame: a
    /// key there (the paper's "modifies either its centre point or direction").
    void moveLine(double u, double v, bool centre);
    void newLine();
    bool lineCentrePending() const { return mPendingCentre; }
    const std::vector<solids::CuttingSurface>& lines() const { return mLines; }
    int selectedLine() const { return mSelected; }
    void selectLine(int i);
    /// {"lines": [{"keys": [{"frame", "center", "direction"}]}]}: what readCuttingLines reads.
    std::string linesJson() const;
    /// Writes the lines; from then on shards can be drawn from them (shards.lines = path).
    void saveLines(const std::string& path);

    /// The last note for the status line (a style that could not be made, a file written).
    const std::string& message() const { return mMessage; }

private:
    /// The style as the window's thread has set it: what a frame is drawn with.
    struct Spec;
    Spec spec() const;
    /// After mParams or mLines changed: makes the style now (no render thread yet), or
    /// restores `before` and rethrows; with a render thread, the next frame makes it there.
    void changed(const style::StyleParams& before);
    /// After mLines changed: the shards style is made again from them.
    void linesChanged();
    /// The second input's spec (ViewerOptions::with): its own style file, the first's style
    /// kind and, once given or edited, the first's cutting lines.
    Spec specB() const;
    struct Styles;
    std::unique_ptr<Styles> mStyles; ///< scenes and the style, used by one thread at a time
    std::unique_ptr<Styles> mStylesB; ///< the second input's (ViewerOptions::with), or null
    style::StyleParams mParamsB;      ///< the second input's style file
    std::optional<pipeline::ComposeOptions> mCompose;
    bool mLinesFollow = false; ///< the second input draws the first's cutting lines (--lines, or edited)
    draw::DrawList mListB;
    Image mImageA, mImageB; ///< the two frames before they are composed
    struct Async;
    std::unique_ptr<Async> mAsync;

    ViewerOptions mOpt;
    volume::CubeInfo mDims;
    style::StyleParams mParams;
    std::uint64_t mVersion = 1; ///< of mParams and mLines: bumped at each change
    std::map<style::StyleKind, std::string> mFailed; ///< styles that could not be made, why
    struct BackendHolder;
    std::unique_ptr<BackendHolder> mBackend, mOffline;
    Image mOfflineImage;
    std::string mBackendName;
    PlaneState mPlane;
    int mFrame = 0;
    Image mImage;
    volume::SliceGeometry mShown; ///< the lattice of mImage
    draw::DrawList mList;
    FrameTimes mTimes;
    struct Key {
        volume::PlaneKey key;
        Image shown;
    };
    std::vector<Key> mKeys;
    std::vector<solids::CuttingSurface> mLines;
    int mSelected = -1;
    bool mPendingCentre = false, mNewLine = false;
    double mCentreX = 0, mCentreY = 0, mCentreFrame = 0;
    std::string mMessage;
};

} // namespace cubist::viewer
