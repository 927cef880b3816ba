#pragma once
// The frame loop shared by `cubist render` and, later, the viewer: for each output frame a
// style makes a draw list (on its own time plane, or on a cutting plane given for that frame),
// a back end draws it, and the image goes to a sink (a writer, a window).
#include <cubist/core/image.h>
#include <cubist/core/progress.h>
#include <cubist/draw/drawlist.h>
#include <cubist/style/styles.h>
#include <cubist/volume/plane.h>

#include <functional>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

namespace cubist::volume {
class Cube;
class CubeSlicer;
}

namespace cubist::pipeline {

/// Draws a draw list into an RGBA (+ id) image. The CPU rasteriser is one (cpuBackend); the
/// OpenGL back end will be another.
class Backend {
public:
    virtual ~Backend() = default;
    virtual void draw(const draw::DrawList&, Image& out) = 0;
};

/// The CPU rasteriser (modules/render); `idChannel` adds the "id" channel.
std::unique_ptr<Backend> cpuBackend(bool idChannel = false);

struct PlayerOptions {
    /// Also slice this cube's importance field on each frame's plane into an "importance"
    /// channel (null: none). On the style's own time planes the plane is at `samplingTime(T)`.
    const volume::Cube* importance = nullptr;
    /// The source time of output frame T on the style's own planes (the time curve plus the
    /// style's time shift): where the importance layer is cut.
    std::function<double(double T)> samplingTime;
    /// Also slice these float fields of `dataCube` on each frame's plane into channels
    /// "data.<field>" (data_map.h's dataChannel): the data behind each pixel (issue 14).
    const volume::Cube* dataCube = nullptr;
    std::vector<std::string> dataFields;
};

class Player {
public:
    Player(style::Style&, Backend&, PlayerOptions = {});
    ~Player();
    /// Output frame T: the style's own time plane (Style::frame(T)) when `plane` is empty,
    /// else the solids cut by that plane.
    void frame(double T, const std::optional<volume::SliceGeometry>& plane, Image& out);
    /// The draw list of the last frame (for statistics and tests).
    const draw::DrawList& drawList() const { return mList; }

private:
    style::Style& mStyle;
    Backend& mBackend;
    PlayerOptions mOpt;
    draw::DrawList mList;
    Image mImage;
    /// The importance and data layers: their images, kept between frames, and from the second
    /// frame on a CubeSlicer per cube (its leaf indices shared by the later frames; the first
    /// frame's layers through sliceCube, so that a one-frame render builds no index).
    std::vector<Image> mLayers;
    std::vector<std::pair<const volume::Cube*, std::unique_ptr<volume::CubeSlicer>>> mSlicers;
    long mFrames = 0;
};

/// Plays `count` output frames T = first, first + 1, ...: frame i on planes[i] when planes
/// is not empty (then count == planes.size()), handing each image to `sink(i, image)`, with
/// progress (done, count).
void play(Player&, int first, int count, const std::vector<volume::SliceGeometry>& planes,
          const std::function<void(int i, const Image&)>& sink, const ProgressFn& progress = {});

} // namespace cubist::pipeline
