// cubist view: the interactive VTK viewer (apps/viewer): a 3D view of the cube with the
// cutting plane, the stylized plane beside it, sliders, plane keys and cutting lines.
#include "commands.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/progress.h>
#include <cubist/core/text.h>
#include <cubist/viewer/model.h>
#include <cubist/viewer/window.h>

#include <cstdio>
#include <iostream>
#include <memory>

namespace cubist::app {

void addView(CLI::App& app)
{
    auto* c = app.add_subcommand("view", "Explore a stylized cube interactively (VTK window: plane, styles, keys, cutting lines)");
    struct Args {
        viewer::ViewerOptions model;
        viewer::WindowOptions window;
        std::string size, events;
        int benchmark = 0;
        bool oblique = false, sync = false;
    };
    auto a = std::make_shared<Args>();
    c->add_option("input", a->model.input, "video, image or EXR sequence, or .vdb cube")->required();
    c->add_option("--style", a->model.style, "paint | voronoi | shards | mosaic | tiles | slice (overrides the style file's)");
    c->add_option("--params", a->model.params, "style file (JSON, as render reads it)");
    c->add_option("--solids", a->model.solids, "precomputed solids (.cbs from cubist grow) for the first style");
    c->add_option("--recipe", a->model.recipe, "JSON recipe of the first style's solids (worms for paint and voronoi, a "
                                               "kd-tree for tiles; as render --recipe reads it)");
    c->add_option("--lines", a->model.lines, "cutting-line JSON to start from (shards; edited with l, saved with L)");
    c->add_option("--sweep", a->model.sweep, "volumes: the axis (x, y or z) swept like t (as render --sweep)");
    c->add_option("--with", a->model.with, "a second input drawn by the same style on the same plane, composed with the "
                                           "first (as render --with; the same size; the sliders act on the first)");
    c->add_option("--with-params", a->model.withParams, "the second input's style file (default: the first's; the same style)");
    c->add_option("--compose", a->model.compose, "with --with: beside (default), above, blend or blend:W (W the second's share)");
    c->add_option("--backend", a->model.backend, "cpu (the rasteriser, default) | gl (modules/gl, offscreen, shown as a texture)");
    c->add_option("--save-keys", a->model.saveKeys, "where K writes the plane keys (default view_keys.json)");
    c->add_option("--save-lines", a->model.saveLines, "where L writes the cutting lines (default view_lines.json)");
    c->add_option("--save-params", a->model.saveParams, "where S writes the style file (default view_style.json)");
    c->add_option("--screenshot", a->window.screenshot, "printf pattern of p's PNG files (default view_%04d.png)");
    c->add_option("--window", a->size, "window size WxH (default 1280x640)");
    c->add_option("--drag-scale", a->window.dragScale, "resolution while dragging, a fraction of full (default 0.5; 1: always full)");
    c->add_option("--events", a->events, "play this vtkInteractorEventRecorder log, then quit");
    c->add_option("--benchmark", a->benchmark, "sweep the plane over N frames offscreen, print frames per second and the split");
    c->add_flag("--sync", a->sync, "draw each frame before answering the next event (default: on a render thread, "
                                   "stale requests dropped)");
    c->add_flag("--oblique", a->oblique, "benchmark: oblique planes (tilted about x) instead of time planes");
    c->callback([a] {
        if (!a->size.empty()) {
            const auto [w, h] = parseSize(a->size, "--window");
            a->window.width = w;
            a->window.height = h;
        }
        if (!(a->window.dragScale > 0 && a->window.dragScale <= 1))
            throw ValueError("--drag-scale " + std::to_string(a->window.dragScale) + ": expected a fraction in (0, 1]");
        if (a->benchmark < 0) throw ValueError("--benchmark " + std::to_string(a->benchmark) + ": expected a frame count >= 1");
        std::string log;
        if (!a->events.empty()) log = readInputFile(a->events, std::size_t(16) << 20, "event log");
        // The files first, then the display: no window, nothing built, when either fails.
        viewer::ViewerModel::checkInputs(a->model);
        viewer::checkDisplay();
        std::unique_ptr<ProgressBar> stageBar;
        viewer::ViewerModel model(a->model, [&](const std::string& name) {
            if (stageBar) stageBar->finish();
            stageBar = std::make_unique<ProgressBar>(name);
            return stageBar->fn();
        });
        if (stageBar) stageBar->finish();
        stageBar.reset();
        if (a->benchmark > 0) a->window.offscreen = true;
        a->window.background = !a->sync && a->benchmark == 0;
        viewer::ViewerWindow window(model, a->window);
        if (a->benchmark > 0) {
            const auto r = window.benchmark(a->benchmark, a->oblique);
            std::printf("view benchmark: %s, %s planes, %d frames of %dx%d (%zu primitives a frame), backend %s\n",
                        style::toString(model.style()), a->oblique ? "oblique" : "time", r.frames, r.width, r.height,
                        r.primitives, model.backendDescription().c_str());
            std::printf("  %.1f frames/s; per frame (medians): style %.1f ms, draw %.1f ms, upload %.1f ms, "
                        "present %.1f ms, total %.1f ms\n",
                        r.fps(), r.styleMs, r.drawMs, r.uploadMs, r.presentMs, r.totalMs);
            std::printf("  offline renderer (pipeline::Player, CPU) on the same planes: %.1f ms; style + draw / offline "
                        "%.2fx; plane event to image shown: %.1f ms\n",
                        r.offlineMs, r.offlineMs > 0 ? (r.styleMs + r.drawMs) / r.offlineMs : 0.0, r.totalMs);
            std::printf("  present's CPU time (every thread of the process, the software GL's included): %.1f ms a "
                        "frame\n",
                        r.presentCpuMs);
            if (r.dragWidth > 0)
                std::printf("  while dragging (--drag-scale %g, %d pixels wide): style + draw %.1f ms, %.2f of full "
                            "resolution's\n",
                            a->window.dragScale, r.dragWidth, r.dragMs,
                            r.styleMs + r.drawMs > 0 ? r.dragMs / (r.styleMs + r.drawMs) : 0.0);
            return;
        }
        if (!log.empty()) {
            window.playEvents(log);
            window.settle();
            return;
        }
        window.run();
    });
}

} // namespace cubist::app
