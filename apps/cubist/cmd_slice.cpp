#include "commands.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/progress.h>
#include <cubist/output/writers.h>
#include <cubist/pipeline/sweep.h>
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>

#include <iostream>

namespace cubist::app {

void addSlice(CLI::App& app)
{
    auto* c = app.add_subcommand("slice", "Cut planes through a cube into EXR, PNG or a video (.mp4 .avi .mov .mkv)");
    struct Args {
        std::string input, output, sample = "linear", field, range, frames, sweep = "z";
        PlaneArgs plane;
        std::vector<std::string> extra;
        bool alpha = false, floatExr = false;
        int startFrame = 1;
        double fps = 0;
    };
    auto a = std::make_shared<Args>();
    c->add_option("input", a->input, "a .vdb cube (only the voxels the planes touch are read) or any input ingest takes")->required();
    c->add_option("-o,--output", a->output, "out.exr | out.png | frames.####.exr | frames.%04d.png | a video, all frames in one file: "
                                           "out.mp4, .avi, .mov or .mkv (mp4v in each)")->required();
    addPlaneOptions(c, a->plane, true);
    c->add_option("--sample", a->sample, "nearest | linear (trilinear, default) | cubic (Catmull-Rom)");
    c->add_option("--field", a->field, "field to slice (default: color, or the only field)");
    c->add_option("--extra", a->extra, "more fields as extra EXR channels");
    c->add_flag("--alpha", a->alpha, "add an A channel: coverage of the cube (times its alpha)");
    c->add_flag("--float", a->floatExr, "32-bit float EXR channels (default half)");
    c->add_option("--start-frame", a->startFrame, "number of the first file of a sequence (default 1; film pipelines use 1001)");
    auto* fpsOpt = c->add_option("--fps", a->fps, "frame rate of a video output (default: the cube's)");
    c->add_option("--range", a->range, "lo:hi mapped to black..white in PNG and video previews of data fields");
    c->add_option("--frames", a->frames, "non-.vdb inputs: source frames A:B to load");
    c->add_option("--sweep", a->sweep, "volumes: the axis (x, y or z) swept like t: the planes cut the cube turned as ingest "
                                       "--sweep turns it (loaded whole)");
    c->callback([a, fpsOpt] {
        checkFps(*fpsOpt, a->fps);
        using namespace volume;
        const pipeline::SweepAxis sweep = pipeline::parseSweepAxis(a->sweep, "--sweep");
        // a turned cube is read whole (its planes' voxels are not a box of the file's)
        const SourceKind kind = detectSource(a->input);
        const bool vdb = kind == SourceKind::Vdb && sweep == pipeline::SweepAxis::Z;
        // A video without --frames: the container's header first, then only the frames the
        // planes' window spans (decoded up to its end, held from its start).
        const bool video = kind == SourceKind::Video && sweep == pipeline::SweepAxis::Z && a->frames.empty();
        Cube header;
        if (vdb) {
            header = readVdbHeader(a->input);
        } else if (video) {
            header = readVideoHeader(a->input);
        } else {
            ProgressBar bar("load " + a->input);
            LoadOptions o;
            o.progress = bar.fn();
            if (!a->frames.empty()) o.frames = parseFrameRange(a->frames, "--frames");
            header = pipeline::sweepCube(loadCube(a->input, o), sweep);
        }
        const CubeInfo& dims = header.info;
        const Interp interp = parseInterp(a->sample);

        // Resolve every output frame's lattice first: they decide which voxels to read.
        std::vector<SliceGeometry> geoms = resolvePlanes(a->plane, dims, a->input);

        // Validate the output before reading any voxel data.
        output::WriteOptions w;
        w.exrHalf = !a->floatExr;
        w.startFrame = a->startFrame;
        w.fps = a->fps > 0 ? a->fps : (dims.fps > 0 ? dims.fps : 24);
        w.straightAlpha = a->alpha; // EXR frames premultiplied by A, as render writes them
        const std::string field = a->field.empty() ? header.defaultField() : a->field;
        if (!a->range.empty()) {
            const auto parts = split(a->range, ':');
            double lo = 0, hi = 0;
            try {
                if (parts.size() != 2) throw std::invalid_argument("parts");
                lo = std::stod(parts[0]);
                hi = std::stod(parts[1]);
            } catch (const std::exception&) {
                throw ValueError("--range " + a->range + ": expected two numbers lo:hi");
            }
            if (!(hi > lo)) throw ValueError("--range " + a->range + ": hi must be above lo");
            w.previewRange = {lo, hi};
        } else if (header.fieldType(field) == FieldType::Float) {
            for (const auto& f : header.fields())
                if (f.name == field && f.rangeKnown) w.previewRange = {f.min, f.max};
        }
        InputSet inputs; // every frame and file read, so that no output frame replaces one
        inputs.add(inputFilesOf(a->input));
        inputs.add(a->plane.keys);
        output::FrameWriter writer(a->output, int(geoms.size()), w, inputs);

        const VoxelBox window = sliceWindow(geoms, dims, interp);
        Cube cube;
        if (vdb) {
            LoadOptions o;
            o.window = window;
            o.fields = {field};
            for (const auto& e : a->extra) o.fields.push_back(e);
            if (a->alpha && header.hasField(kAlphaField)) o.fields.push_back(kAlphaField);
            cube = loadCube(a->input, o);
        } else if (video) {
            ProgressBar bar("load " + a->input);
            LoadOptions o;
            o.progress = bar.fn();
            o.frames = {window.min[2], window.max[2]};
            try {
                cube = loadCube(a->input, o);
            } catch (const ValueError&) { // the stream is shorter than its header says
                cube = Cube();
            }
            bar.finish();
            if (cube.info.depth == window.max[2] - window.min[2] + 1 && cube.info.sourceFrames == dims.depth) {
                for (auto& g : geoms) g.origin.z -= window.min[2]; // frame window.min[2] is the cube's 0
            } else { // the header's frame count was not the stream's: the whole video, as before
                cube = loadCube(a->input, LoadOptions());
                auto whole = resolvePlanes(a->plane, cube.info, a->input);
                if (whole.size() != geoms.size())
                    throw ValueError(a->input + ": the container says " + std::to_string(dims.depth) + " frames but holds " +
                                     std::to_string(cube.info.depth) + ", which changes the planes asked for (expected a "
                                     "header that counts its frames; pick them with --frames A:B)");
                geoms = std::move(whole);
            }
        } else {
            cube = header;
        }
        SliceOptions so;
        so.interp = interp;
        so.field = field;
        so.extra = a->extra;
        so.alpha = a->alpha;
        ProgressBar bar("slice " + a->output);
        for (std::size_t k = 0; k < geoms.size(); ++k) {
            writer.write(int(k), sliceCube(cube, geoms[k], so));
            bar.update(std::int64_t(k + 1), std::int64_t(geoms.size()));
        }
        bar.finish();
        const auto paths = writer.commit();
        std::cout << "wrote " << paths.size() << " file" << (paths.size() == 1 ? "" : "s") << ": "
                  << paths.front();
        if (paths.size() > 1) std::cout << " .. " << paths.back();
        std::cout << " (" << geoms.front().width << "x" << geoms.front().height << ", "
                  << toString(interp) << ")\n";
    });
}

} // namespace cubist::app
