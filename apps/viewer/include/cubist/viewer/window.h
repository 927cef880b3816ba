#pragma once
// The viewer's VTK window (cubist view): a 3D view of the cube with the cutting plane as a
// widget, textured with the stylized image, and a 2D view of that image, with sliders, keys
// and a help overlay. It shows what a ViewerModel renders; no VTK header is included here.
#include <cubist/viewer/model.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cubist::viewer {

struct WindowOptions {
    int width = 1280, height = 640;
    bool offscreen = false;           ///< no window on screen (benchmarks); still needs a display
    /// Speed-accuracy knob: while the plane is dragged the style draws at this fraction of
    /// full resolution, and refines to full resolution when the drag ends (1: always full).
    double dragScale = 0.5;
    std::string screenshot = "view_%04d.png"; ///< printf pattern of the p key's PNG files
    /// Render on the model's render thread (requestFrame), the window taking finished frames
    /// on a 15 ms timer, so that events are answered while a frame is drawn; false: each
    /// event draws its frame before it returns (tests, benchmarks).
    bool background = false;
};

/// Milliseconds per frame of the --benchmark sweep (medians over the frames).
struct BenchReport {
    int frames = 0, width = 0, height = 0;
    double styleMs = 0, drawMs = 0, uploadMs = 0, presentMs = 0, totalMs = 0;
    /// The process's CPU time in present (every thread, Mesa llvmpipe's included): steadier
    /// than the wall time on a loaded machine, for comparing two builds.
    double presentCpuMs = 0;
    /// The offline renderer (pipeline::Player) on the same planes, interleaved frame by frame.
    double offlineMs = 0;
    std::size_t primitives = 0; ///< in a frame's draw list (median over the frames)
    /// Style plus draw at WindowOptions::dragScale on the same planes (what a drag costs),
    /// and that frame's width.
    double dragMs = 0;
    int dragWidth = 0;
    double fps() const { return totalMs > 0 ? 1000.0 / totalMs : 0; }
};

/// Throws ValueError when no X display can be opened ($DISPLAY unset or refusing): the
/// window needs one (xvfb-run gives one headless).
void checkDisplay();

class ViewerWindow {
public:
    /// Builds the window, renderers, widgets and callbacks and shows the first frame. Throws
    /// ValueError when no OpenGL window can be made (no display).
    ViewerWindow(ViewerModel&, const WindowOptions& = {});
    ~ViewerWindow();
    ViewerWindow(const ViewerWindow&) = delete;
    ViewerWindow& operator=(const ViewerWindow&) = delete;

    /// The interactive loop, until q or Escape or the window closes.
    void run();
    /// Plays a vtkInteractorEventRecorder log (text: "# StreamVersion 1.1" then lines
    /// "EventName X Y ctrl shift keycode repeatCount keySym") through the window's
    /// interactor: the same callbacks as a user's events.
    void playEvents(const std::string& log);
    /// Moves the plane widget to the model's plane, renders it (at `scale` of full
    /// resolution) and shows it (background: asks for it; see settle).
    void refresh(double scale = 1);
    /// Background rendering: waits for the frames asked for and shows the last.
    void settle();
    /// Milliseconds from a frame's request to its being shown, the last one (background).
    double lastLatencyMs() const;
    /// Writes the window as PNG.
    void screenshot(const std::string& path);

    /// Display coordinates (pixels from the bottom left) of a point of index space in the 3D
    /// view, of image pixel (u, v) (from the top left) in the 2D view, and of a slider's value.
    std::array<double, 2> displayOf3d(Vec3 p);
    std::array<double, 2> displayOf2d(double u, double v);
    std::array<double, 2> sliderDisplay(int slider, double value);
    /// Where the plane widget's normal arrow ends, in index space (grab it to tilt the plane).
    Vec3 normalTip() const;
    /// The style keys the sliders now show (model.sliders()), in order.
    std::vector<std::string> sliderKeys() const;
    bool helpShown() const;
    /// The kd-tree's cuts swept over t as the 3D view shows them (key v, tiles): each quad's
    /// corners in index space, in the order `grow --vtp` writes them; empty while hidden.
    std::vector<std::array<Vec3, 4>> kdSurfaceQuads() const;
    /// The size of the picture the 2D view shows (and the 3D plane's texture): the model's
    /// image as last shown, with --with the two inputs composed.
    std::array<int, 2> pictureSize() const;
    bool lineMode() const;
    /// How many times the window was drawn (vtkRenderWindow::Render, by the viewer or a widget).
    std::int64_t windowRenders() const;
    bool playing() const;

    /// Sweeps the plane over `frames` frames offscreen (time planes through the clip, or
    /// `oblique` planes tilted about the x axis) and times each part.
    BenchReport benchmark(int frames, bool oblique);

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace cubist::viewer
