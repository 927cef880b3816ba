// cubist render: a style's frames as an EXR sequence (and PNG frames, an MP4 preview), from a
// video or a cube, computing and caching only what the style needs.
#include "commands.h"

#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/json.h>
#include <cubist/analysis/cache.h>
#include <cubist/core/progress.h>
#include <cubist/core/text.h>
#include <cubist/analysis/fields.h>
#include <cubist/output/writers.h>
#include <cubist/draw/brushes.h>
#include <cubist/gl/renderer.h>
#include <cubist/pipeline/assets.h>
#include <cubist/pipeline/compose.h>
#include <cubist/pipeline/data_map.h>
#include <cubist/pipeline/sweep.h>
#include <cubist/style/params.h>
#include <cubist/pipeline/player.h>
#include <cubist/pipeline/scene_builder.h>
#include <cubist/style/styles.h>
#include <cubist/volume/io.h>
#include <cubist/volume/plane.h>
#include <cubist/volume/slice.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <iostream>
#include <sstream>

namespace cubist::app {

namespace {

/// The files a style reads besides the input: cutting lines, brush masks, image textures and a
/// second video.
std::vector<std::string> styleInputFiles(const style::StyleParams& p)
{
    std::vector<std::string> files = {p.shards.lines, p.shards.videoB};
    files.insert(files.end(), p.paint.atlas.begin(), p.paint.atlas.end());
    for (const std::string& t : {p.paint.texture, p.voronoi.texture, p.shards.texture})
        if (t != "none" && t != "edges" && t != "stipple") files.push_back(t);
    if (!p.shards.videoB.empty()) {
        const auto more = inputFilesOf(p.shards.videoB);
        files.insert(files.end(), more.begin(), more.end());
    }
    return files;
}

void writeStyleFile(const style::StyleParams& p, const std::string& path)
{
    AtomicFile f(path);
    const std::string text = style::toJson(p);
    f.writeBytes(text.data(), text.size());
    f.commit();
    std::cout << "wrote " << path << "\n";
}

/// Output frames T0..T1 must sample the source: a range past the end (0:999999 of a 16-frame
/// cube) is refused before any work, naming the first frame outside. The time curve is
/// piecewise linear, so its extremes over the range are at the ends and at its keys.
void checkFramesInside(const style::TimeParams& time, int T0, int T1, int depth, const std::string& text,
                       const std::string& input)
{
    std::vector<double> probes = {double(T0), double(T1)};
    for (const auto& k : time.keys)
        if (k[0] > T0 && k[0] < T1) probes.push_back(k[0]);
    for (double T : probes) {
        const double t = time.at(T);
        if (!(t >= -0.5 && t <= depth - 0.5)) {
            // The first output frame outside: the curve is monotone between probes.
            double lo = T0, hi = T;
            const double tLo = time.at(lo);
            if (tLo >= -0.5 && tLo <= depth - 0.5)
                while (hi - lo > 1) {
                    const double mid = std::floor((lo + hi) / 2);
                    const double tm = time.at(mid);
                    (tm >= -0.5 && tm <= depth - 0.5 ? lo : hi) = mid;
                }
            else hi = lo;
            throw ValueError("--frames " + printable(text) + ": output frame " + std::to_string(int(hi)) +
                             " samples source time " + std::to_string(time.at(hi)) + ", outside the frames 0.." +
                             std::to_string(depth - 1) + " of " + printable(input) +
                             " (expected a range inside the source, through the style's time curve)");
        }
    }
}

/// The OpenGL back end (modules/gl) as the player's back end.
class GlBackend final : public pipeline::Backend {
public:
    explicit GlBackend(bool idChannel) { mOptions.idChannel = idChannel; }
    void draw(const draw::DrawList& d, Image& out) override { mRenderer.draw(d, out, mOptions); }

private:
    gl::Renderer mRenderer;
    gl::DrawOptions mOptions;
};

/// What the Player slices beside a scene's frames: its cube's importance (--layers
/// importance) and the data fields its style maps, at the source time of output frame T on
/// the style's own planes (the time curve plus the time shift of `p`, which must outlive it).
pipeline::PlayerOptions playerOptionsOf(const pipeline::SceneData& d, const style::StyleParams& p, bool importanceLayer)
{
    pipeline::PlayerOptions po;
    const volume::Cube* cube = d.cube.get();
    const auto samplingTime = [&p](double T) { return p.time.at(T) + p.transform.timeShift; };
    if (importanceLayer) {
        po.importance = cube;
        po.samplingTime = samplingTime;
    }
    // Data mapped at render time: the fields behind each pixel as "data.<field>" layers.
    const style::DataParams& dp = d.params.data;
    if (!dp.fields().empty() && cube) {
        po.dataCube = cube;
        for (const auto& f : dp.fields())
            if (cube->hasField(f)) po.dataFields.push_back(f);
        po.samplingTime = samplingTime;
    }
    return po;
}

struct Args {
    std::string input, output, style, params, saveParams, solids, lines, frames, layers, recipe, backend = "cpu", sweep = "z";
    std::string with, withParams, compose = "beside"; ///< several cubes at once (issue 14, item 5)
    bool png = false, mp4 = false, exrFloat = false, whole = false;
    int start = 1;
    double separation = 0, minSeparation = 3;
    PlaneArgs plane; ///< cutting planes instead of the style's own time planes
};

} // namespace

void addRender(CLI::App& app)
{
    auto* c = app.add_subcommand("render", "Render a style (paint, voronoi, shards, mosaic, tiles, slice) as an EXR sequence");
    auto a = std::make_shared<Args>();
    c->add_option("input", a->input, "video, image or EXR sequence, or .vdb cube");
    c->add_option("-o,--output", a->output, "output folder (frames <style>.####.exr)");
    c->add_option("--style", a->style, "paint | voronoi | shards | mosaic | tiles | slice (overrides the style file's)");
    c->add_option("--params", a->params, "style file (JSON; see README for every key and its default)");
    c->add_option("--save-params", a->saveParams, "write the complete style file in effect (defaults included) here");
    c->add_option("--solids", a->solids, "precomputed solids (.cbs from cubist grow) instead of growing them");
    c->add_option("--lines", a->lines, "shards: cutting-line JSON (overrides shards.lines)");
    c->add_option("--frames", a->frames, "output frames A:B (default: one per source frame)");
    c->add_option("--layers", a->layers, "extra EXR layers: id, importance (comma-separated)");
    c->add_flag("--whole", a->whole, "with --frames or a plane: compute the fields and solids over the whole input, not only "
                                     "the window of their frames and its margins (what the preparing job of frame-range "
                                     "chunks does: the chunks then use the whole's cached solids)");
    c->add_flag("--png", a->png, "also write sRGB PNG frames");
    c->add_flag("--mp4", a->mp4, "also write an MP4 preview");
    c->add_flag("--float", a->exrFloat, "EXR channels as 32-bit float (default half)");
    c->add_option("--start", a->start, "number of output frame 0's file (default 1): with --frames A:B the first file is numbered --start + A");
    c->add_option("--separation", a->separation, "paint/voronoi: d_sep of the grown worms, voxels (default 6 for paint, 14 for voronoi)");
    c->add_option("--min-separation", a->minSeparation, "paint: d_sep where importance is highest");
    c->add_option("--recipe", a->recipe, "JSON recipe of the solids the style makes (worms for paint and voronoi, a "
                                         "kd-tree for tiles; keys as in grow --recipe): its keys override the style's "
                                         "default recipe, --separation/--min-separation override the file");
    c->add_option("--backend", a->backend, "cpu (the rasteriser, default) | gl (OpenGL offscreen: EGL, or GLX under "
                                           "$DISPLAY; CUBIST_GL_PLATFORM picks the platform)");
    c->add_option("--sweep", a->sweep, "volumes: the axis (x, y or z) swept like t (the cube turned first, as ingest "
                                       "--sweep turns it; nothing cached)");
    c->add_option("--with", a->with, "a second input drawn by the same style beside (or blended with) the first: "
                                     "two time steps of a simulation, two fields of one dataset (--with-params)");
    c->add_option("--with-params", a->withParams, "the second input's style file (default: the first's; the same style)");
    c->add_option("--compose", a->compose, "with --with: beside (default), above, blend or blend:W (W the second's share)");
    addPlaneOptions(c, a->plane, false); // none: one time plane per output frame, through the time curve
    c->callback([a, c] {
        // A style file (or the defaults) with --style and --lines over it: the first input's
        // (--params) and the second's (--with-params).
        const auto readStyle = [&a](const std::string& file) {
            style::StyleParams q = file.empty() ? style::StyleParams{} : style::readStyleParams(file);
            if (!a->style.empty()) {
                if (!style::styleKindOf(a->style, q.style))
                    throw ValueError("--style " + printable(a->style) + ": expected paint, voronoi, shards, mosaic, tiles or slice");
                style::checkDataUse(q, file.empty() ? "--style " + a->style : file); // the data section for this style
            }
            if (!a->lines.empty()) q.shards.lines = a->lines;
            return q;
        };
        style::StyleParams p = readStyle(a->params);
        const pipeline::SweepAxis sweep = pipeline::parseSweepAxis(a->sweep, "--sweep");
        // Every file this run reads; no output may be one of them.
        InputSet inputs;
        if (!a->input.empty()) {
            inputs.add(inputFilesOf(a->input));
            inputs.add(analysis::cacheDir(a->input));
        }
        inputs.add(a->params);
        inputs.add(a->solids);
        inputs.add(a->recipe);
        inputs.add(a->plane.keys);
        inputs.add(styleInputFiles(p));
        // Several cubes at once: the second input, its own style file (or the first's) and caches.
        std::optional<style::StyleParams> pB;
        std::optional<pipeline::ComposeOptions> composed;
        if (!a->with.empty()) {
            composed = pipeline::parseCompose(a->compose, "--compose");
            if (!a->solids.empty())
                throw ValueError("--with " + printable(a->with) + " with --solids " + printable(a->solids) +
                                 ": each input grows its own solids (expected one or the other)");
            pB = a->withParams.empty() ? p : readStyle(a->withParams);
            if (pB->style != p.style)
                throw ValueError("--with-params " + printable(a->withParams) + ": style " + style::toString(pB->style) +
                                 ", the first input's is " + style::toString(p.style) +
                                 " (expected one style for both; --style sets it for both)");
            inputs.add(inputFilesOf(a->with));
            inputs.add(analysis::cacheDir(a->with));
            inputs.add(a->withParams);
            inputs.add(styleInputFiles(*pB));
        } else if (!a->withParams.empty() || c->count("--compose") > 0) {
            throw ValueError(std::string(a->withParams.empty() ? "--compose " + printable(a->compose) : "--with-params " + printable(a->withParams)) +
                             " without --with (expected a second input to compose with)");
        }
        if (!a->saveParams.empty()) inputs.check(a->saveParams);
        if (a->input.empty() && a->output.empty() && !a->saveParams.empty()) { // only the style file
            writeStyleFile(p, a->saveParams);
            return;
        }
        if (a->backend != "cpu" && a->backend != "gl")
            throw ValueError("--backend " + printable(a->backend) + ": expected cpu or gl");
        if (a->input.empty()) throw ValueError("render: no input (expected a video, sequence or .vdb)");
        if (a->output.empty()) throw ValueError("render: no output folder (-o DIR)");
        inputs.check(a->output);
        bool layerId = false, layerImportance = false;
        for (const auto& l : split(a->layers, ',')) {
            if (l == "id") layerId = true;
            else if (l == "importance") layerImportance = true;
            else if (!l.empty()) throw ValueError("--layers " + printable(a->layers) + ": unknown layer " + printable(l) + " (expected id, importance)");
        }
        // The back end first: a GL context that cannot be made fails before any work.
        std::unique_ptr<pipeline::Backend> backend;
        if (a->backend == "gl") {
            try {
                backend = std::make_unique<GlBackend>(layerId);
            } catch (const ValueError& e) {
                throw ValueError(std::string("--backend gl: ") + e.what() + " (--backend cpu needs no OpenGL)");
            }
        } else {
            backend = pipeline::cpuBackend(layerId);
        }
        std::optional<FrameRange> frames;
        if (!a->frames.empty()) frames = parseFrameRange(a->frames, "--frames");
        if (frames && a->plane.given())
            throw ValueError("--frames " + printable(a->frames) + " with a plane option: the plane options choose the "
                             "output frames (a --time range, or one frame a key of --keys; expected one or the other)");
        pipeline::SceneRequest req;
        req.input = a->input;
        req.solids = a->solids;
        req.importanceLayer = layerImportance;
        req.sweep = sweep;
        req.windowSolids = true; // paint reads its worms a window of frames at a time (issue 15)
        // The solids' recipe: the style's default, under --recipe's keys, under the flags.
        const auto given = [&](const char* flag) { return c->count(flag) > 0; };
        const pipeline::StyleRecipe defaults = pipeline::defaultRecipe(p);
        if (!a->recipe.empty()) pipeline::applyRecipeFile(p, a->recipe, req);
        if (given("--separation") || given("--min-separation")) { // onto the worms' recipe
            if (!req.worms) req.worms = defaults.worms;
            if (given("--separation")) req.worms->separation = a->separation;
            if (given("--min-separation")) req.worms->minSeparation = a->minSeparation;
            req.worms->minSeparation = std::min(req.worms->minSeparation, req.worms->separation);
        }
        // --frames A:B: only the source frames that A..B sample, and the margins each stage
        // needs, are loaded and computed from (SceneRequest::sourceTimes; for paint, voronoi
        // and tiles), unless the whole input's solids are cached or --whole asks for them. The
        // range is checked against the input's header first, before any work.
        if (frames && !a->whole && !a->plane.given() && sweep == pipeline::SweepAxis::Z) {
            if (const auto head = analysis::keyCube(a->input); head && head->info.depth > 0) {
                const int last = frames->last < 0 ? head->info.depth - 1 : frames->last;
                checkFramesInside(p.time, frames->first, last, head->info.depth, a->frames, a->input);
                req.sourceTimes = pipeline::sourceTimesOf(p, frames->first, last);
            }
        }
        // A plane's time span likewise (its corners' t).
        if (a->plane.given() && !a->whole && sweep == pipeline::SweepAxis::Z)
            if (const auto head = analysis::keyCube(a->input); head && head->info.depth > 0)
                req.sourceTimes = pipeline::sourceTimesOf(p, resolvePlanes(a->plane, head->info, a->input));
        // The style file is written only after the frames are committed: a failed render
        // leaves no style file, and one that is written describes frames that exist.
        std::unique_ptr<AtomicFile> styleFile;
        if (!a->saveParams.empty()) styleFile = std::make_unique<AtomicFile>(a->saveParams);
        std::unique_ptr<ProgressBar> stageBar; // one bar per stage, finished when the next starts
        auto data = pipeline::buildScene(p, req, [&](const std::string& name) {
            if (stageBar) stageBar->finish();
            stageBar = std::make_unique<ProgressBar>(name);
            return stageBar->fn();
        });
        if (stageBar) stageBar->finish();
        stageBar.reset();
        for (const auto& n : data->notes) std::cerr << "cubist: note: " << inCliWords(n) << "\n";
        if (styleFile) { // the parameters in effect: a default that shrank to fit the clip, shrunk
            const std::string text = style::toJson(data->params);
            styleFile->writeBytes(text.data(), text.size());
        }
        const style::Scene& scene = data->scene;
        auto styleObj = pipeline::makeSceneStyle(*data);
        // The second input (--with): its own scene from the same request (recipe, window, sweep).
        std::unique_ptr<pipeline::SceneData> dataB;
        std::unique_ptr<style::Style> styleB;
        if (pB) {
            pipeline::SceneRequest reqB = req;
            reqB.input = a->with;
            if (reqB.sourceTimes) { // the window only where the second input's header allows it
                const auto head = analysis::keyCube(a->with);
                if (!head || head->info.depth <= 0) reqB.sourceTimes.reset();
            }
            dataB = pipeline::buildScene(*pB, reqB, [&](const std::string& name) {
                if (stageBar) stageBar->finish();
                stageBar = std::make_unique<ProgressBar>(name + " (--with)");
                return stageBar->fn();
            });
            if (stageBar) stageBar->finish();
            stageBar.reset();
            for (const auto& n : dataB->notes) std::cerr << "cubist: note: " << printable(a->with) << ": " << inCliWords(n) << "\n";
            styleB = pipeline::makeSceneStyle(*dataB);
            const style::Scene& sb = dataB->scene;
            if (a->plane.given() && (sb.width != scene.width || sb.height != scene.height || sb.depth != scene.depth))
                throw ValueError("--with " + printable(a->with) + ": " + std::to_string(sb.width) + "x" + std::to_string(sb.height) +
                                 "x" + std::to_string(sb.depth) + ", the first input " + std::to_string(scene.width) + "x" +
                                 std::to_string(scene.height) + "x" + std::to_string(scene.depth) +
                                 " (expected the same size to cut both by one plane)");
        }

        // Output frames: T = A..B on the style's own time planes, or one a cutting plane.
        std::vector<volume::SliceGeometry> planes;
        if (a->plane.given()) {
            volume::CubeInfo dims;
            dims.width = scene.width;
            dims.height = scene.height;
            dims.depth = scene.depth;
            planes = resolvePlanes(a->plane, dims, a->input);
        }
        int T0 = 0, T1 = planes.empty() ? scene.depth - 1 : int(planes.size()) - 1;
        if (frames) {
            T0 = frames->first;
            T1 = frames->last < 0 ? scene.depth - 1 : frames->last;
            checkFramesInside(p.time, T0, T1, scene.depth, a->frames, a->input);
        }
        if (dataB && planes.empty()) // every output frame must sample the second input too
            checkFramesInside(pB->time, T0, T1, dataB->scene.depth, frames ? a->frames : std::to_string(T0) + ":" + std::to_string(T1) + " (the first input's frames)", a->with);
        const int count = T1 - T0 + 1;
        output::WriteOptions w;
        w.exrHalf = !a->exrFloat;
        w.startFrame = a->start + T0;
        w.fps = scene.fps > 0 ? scene.fps : 24; // a volume has no frame rate: 24, as slice takes
        const std::string base = a->output + "/" + style::toString(p.style);
        output::FrameWriter exr(base + ".####.exr", count, w, inputs);
        std::unique_ptr<output::FrameWriter> png, mp4;
        if (a->png) png = std::make_unique<output::FrameWriter>(base + ".####.png", count, w, inputs);
        if (a->mp4) mp4 = std::make_unique<output::FrameWriter>(base + ".mp4", count, w, inputs);
        // The colour legend beside the frames (committed with them).
        const style::DataParams& dp = data->params.data;
        AtomicFileSet legend;
        std::vector<std::string> legendNotes; // what `wrote` says of each legend
        const auto addLegend = [&](const style::ColourByParams& colour, const std::string& stem) {
            const Image img = pipeline::legendImage(colour);
            const std::string exrPath = stem + ".legend.exr", pngPath = stem + ".legend.png";
            inputs.check(exrPath);
            inputs.check(pngPath);
            AtomicFile& e = legend.add(exrPath);
            output::writeExr(img, e.tempPath(), false, exrPath);
            Image rgba(img.width, img.height, {"R", "G", "B", "A"});
            for (std::size_t k = 0; k < std::size_t(img.width) * img.height; ++k)
                for (int c = 0; c < 4; ++c) rgba.data[k * 4 + c] = img.data[k * 5 + c];
            const auto bytes = output::encodePng(rgba, w);
            legend.add(pngPath).writeBytes(bytes.data(), bytes.size());
            std::ostringstream note;
            note << "wrote the legend of " << colour.field << " [" << colour.range[0] << ", " << colour.range[1] << "]: " << pngPath
                 << ", " << exrPath;
            legendNotes.push_back(note.str());
        };
        if (!dp.colour.field.empty() && dp.colour.legend) addLegend(dp.colour, base);
        pipeline::Player player(*styleObj, *backend, playerOptionsOf(*data, p, layerImportance));
        std::unique_ptr<pipeline::Player> playerB;
        if (dataB) {
            const style::DataParams& dpb = dataB->params.data;
            // the second input's own legend, where its map is not the first's
            const style::ColourByParams &ca = dp.colour, &cb = dpb.colour;
            if (!cb.field.empty() && cb.legend &&
                (!ca.legend || cb.field != ca.field || cb.range != ca.range || cb.map != ca.map || cb.points != ca.points ||
                 cb.scale != ca.scale))
                addLegend(cb, base + ".b"); // each input's range is its own unless the style file sets one
            playerB = std::make_unique<pipeline::Player>(*styleB, *backend, playerOptionsOf(*dataB, *pB, layerImportance));
        }
        Image imgB;
        ProgressBar bar("render " + std::string(style::toString(p.style)));
        pipeline::play(player, T0, count, planes, [&](int i, const Image& drawn) {
            Image both;
            if (playerB) { // the second input on the same output frame and plane, composed with the first
                playerB->frame(double(T0 + i), planes.empty() ? std::nullopt : std::optional<volume::SliceGeometry>(planes[std::size_t(i)]), imgB);
                both = pipeline::compose(drawn, imgB, *composed, "--with " + printable(a->with));
            }
            const Image& img = playerB ? both : drawn;
            exr.write(i, img);
            if (png || mp4) {
                // Previews show colour and alpha only.
                Image rgba = img;
                if (img.numChannels() > 4) {
                    rgba = Image(img.width, img.height, {"R", "G", "B", "A"});
                    for (std::size_t k = 0; k < std::size_t(img.width) * img.height; ++k)
                        for (int c = 0; c < 4; ++c) rgba.data[k * 4 + c] = img.data[k * img.numChannels() + c];
                }
                if (png) png->write(i, rgba);
                if (mp4) mp4->write(i, rgba);
            }
        }, bar.fn());
        bar.finish();
        const auto paths = exr.commit();
        std::cout << "wrote " << paths.size() << " EXR frames: " << (paths.empty() ? "" : paths.front()) << " .. "
                  << (paths.empty() ? "" : paths.back()) << "\n";
        if (png) {
            const auto pp = png->commit();
            std::cout << "wrote " << pp.size() << " PNG frames: " << pp.front() << " .. " << pp.back() << "\n";
        }
        if (mp4) std::cout << "wrote " << mp4->commit().front() << "\n";
        if (legend.size()) {
            legend.commit();
            for (const auto& n : legendNotes) std::cout << n << "\n";
        }
        if (styleFile) {
            styleFile->commit();
            std::cout << "wrote " << a->saveParams << "\n";
        }
    });
}

} // namespace cubist::app

namespace cubist::app {

void addBrushes(CLI::App& app)
{
    auto* c = app.add_subcommand("brushes", "Write the built-in brush masks and textures as 8-bit PNG (data-samples/brushes)");
    auto dir = std::make_shared<std::string>();
    c->add_option("-o,--output", *dir, "output folder")->required();
    c->callback([dir] {
        std::vector<draw::TexturePtr> all = draw::builtinBrushes();
        all.push_back(draw::builtinTexture("edges"));
        all.push_back(draw::builtinTexture("stipple"));
        AtomicFileSet files;
        output::WriteOptions w;
        w.previewRange = std::make_pair(0.0, 1.0); // coverage, not colour: no sRGB curve
        std::vector<std::string> paths;
        for (const auto& t : all) {
            Image img(t->width, t->height, {"Y"});
            img.data = t->data;
            const auto bytes = output::encodePng(img, w);
            paths.push_back(*dir + "/" + t->name + ".png");
            files.add(paths.back()).writeBytes(bytes.data(), bytes.size());
        }
        files.commit();
        for (const auto& p : paths) std::cout << "wrote " << p << "\n";
    });
}

} // namespace cubist::app
