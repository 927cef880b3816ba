#include "commands.h"

#include <cubist/analysis/cache.h>
#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/core/progress.h>
#include <cubist/core/text.h>
#include <cubist/pipeline/sweep.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include <iostream>

namespace cubist::app {

void addAnalyze(CLI::App& app)
{
    auto* c = app.add_subcommand("analyze", "Compute derived fields (importance, orientation, flow), cached in the input's cache folder (beside it by default)");
    struct Args {
        std::string input, output, fields = "importance,orientation", flow = "dis", flowConfidence = "change", frames, field,
            sweep = "z";
        double eps = analysis::kDefaultIsoEps;
        double sigmaD = 1.0, sigmaS = 2.0, sigmaT = 1.0;
        int disPreset = 1;
        double flowNoise = 0;
        int chunkFrames = 0;
        bool noCache = false;
    };
    auto a = std::make_shared<Args>();
    c->add_option("input", a->input, "a .vdb cube or any input ingest takes")->required();
    c->add_option("-o,--output", a->output, "also write the derived grids to this .vdb");
    c->add_option("--fields", a->fields, "importance, orientation, flow, or all (comma separated; default importance,orientation)");
    c->add_option("--sigma-d", a->sigmaD, "derivative (pre-smoothing) scale in voxels (default 1)");
    c->add_option("--sigma-s", a->sigmaS, "spatial integration scale in voxels (default 2)");
    c->add_option("--sigma-t", a->sigmaT, "temporal integration scale in frames (default 1)");
    c->add_option("--flow", a->flow, "flow method: dis (default) or farneback (optical flow), or isodensity (the field along "
                                     "which --field stays constant as z advances)");
    c->add_option("--field", a->field, "the field to analyse (default: the colour, or the only field)");
    c->add_option("--eps", a->eps, "isodensity: regulariser, in units of the field's range per voxel (default 0.001)");
    c->add_option("--dis-preset", a->disPreset, "DIS preset: 0 ultrafast, 1 fast (default), 2 medium");
    c->add_option("--flow-confidence", a->flowConfidence,
                  "what the flow is multiplied by: none, change (default: 0 where the frames change no more than "
                  "their noise) or change+structure (also 0 where the frame is flat)");
    c->add_option("--flow-noise", a->flowNoise, "the frames' noise in 8-bit levels for the confidence (default 0: estimated)");
    c->add_option("--frames", a->frames, "source frames A:B to load");
    c->add_option("--sweep", a->sweep, "volumes: the axis (x, y or z) swept like t (see ingest --sweep); not z: needs -o");
    c->add_flag("--no-cache", a->noCache, "neither read nor write the cache");
    c->add_option("--chunk-frames", a->chunkFrames,
                  "a chunked .vdb (ingest --chunk-frames): the frames of each window it is analysed in, and of each "
                  "chunk of its cached fields (a multiple of 8; default: the input's chunk size)");
    c->callback([a] {
        analysis::AnalysisRequest r = analysis::parseFieldList(a->fields);
        const pipeline::SweepAxis sweep = pipeline::parseSweepAxis(a->sweep, "--sweep");
        for (double s : {a->sigmaD, a->sigmaS, a->sigmaT})
            if (!(s >= 0 && s <= 100)) throw ValueError("--sigma-*: " + std::to_string(s) + " is outside [0, 100]");
        r.fields.derivativeSigma = a->sigmaD;
        r.fields.spatialSigma = a->sigmaS;
        r.fields.temporalSigma = a->sigmaT;
        r.flowOptions.method = analysis::parseFlowMethod(a->flow);
        r.flowOptions.disPreset = a->disPreset;
        r.flowOptions.confidence = analysis::parseFlowConfidence(a->flowConfidence);
        r.flowOptions.noiseLevel = a->flowNoise;
        r.flowOptions.eps = a->eps;
        r.fields.field = r.flowOptions.field = a->field;
        if (!a->output.empty()) {
            if (a->output.size() < 4 || a->output.substr(a->output.size() - 4) != ".vdb")
                throw ValueError(printable(a->output) + ": output must end in .vdb");
            InputSet inputs; // the input's files and its cache: -o may replace neither
            inputs.add(volume::inputFiles(a->input));
            inputs.add(analysis::cacheDir(a->input));
            inputs.check(a->output);
        } else if (a->noCache || !a->frames.empty()) {
            // Without the cache and without -o the result would be computed and thrown away.
            throw ValueError(std::string(a->noCache ? "--no-cache" : "--frames " + printable(a->frames)) +
                             " without -o: nothing would be kept (" +
                             (a->noCache ? "the cache is off" : "results for part of the frames are not cached") +
                             "; expected -o FILE.vdb)");
        } else if (a->sweep != "z") {
            throw ValueError("--sweep " + printable(a->sweep) +
                             " without -o: nothing would be kept (the fields of a turned cube are not cached; expected -o FILE.vdb)");
        }
        const bool useCache = !a->noCache && a->frames.empty() && sweep == pipeline::SweepAxis::Z;
        // A chunked cube (ingest --chunk-frames) is analysed window by window into chunked
        // cache files: memory is one window's, whatever its length. With -o or --frames it is
        // loaded as any cube.
        bool chunked = false;
        try {
            chunked = volume::detectSource(a->input) == volume::SourceKind::Vdb && volume::vdbChunkFrames(a->input) > 0;
        } catch (const Error&) {
            // an unreadable input: loading it below says what is wrong
        }
        if (a->chunkFrames != 0 && (a->chunkFrames < 8 || a->chunkFrames % 8 != 0 || a->chunkFrames > (1 << 20)))
            throw ValueError("--chunk-frames " + std::to_string(a->chunkFrames) + ": expected a multiple of 8 from 8 to 1048576");
        if (a->chunkFrames != 0 && !(chunked && useCache && a->output.empty()))
            throw ValueError("--chunk-frames " + std::to_string(a->chunkFrames) + ": " + printable(a->input) +
                             (chunked ? " is streamed only into the cache (expected no -o, --frames, --sweep or --no-cache)"
                                      : " is not a chunked .vdb (expected a cube written by ingest --chunk-frames)"));
        // A hit decided from headers (the input's and the cache files'): no voxel is read but
        // what -o writes, the cached grids. An input with fields of its own (a scalar volume)
        // is loaded, as -o writes them too.
        analysis::CacheReport hit;
        if (useCache && analysis::cacheHits(a->input, r, &hit)) {
            const auto head = analysis::keyCube(a->input);
            bool own = false;
            for (const auto& name : head->fieldNames())
                own = own || (name != volume::kColorField && name != volume::kAlphaField);
            if (a->output.empty() || !own) {
                for (const auto& g : hit.reused) std::cout << g << ": reused from " << analysis::cacheDir(a->input) << "\n";
                if (a->output.empty()) return;
                volume::Cube out;
                out.info = head->info;
                for (const auto& g : hit.reused) {
                    volume::LoadOptions lo;
                    lo.fields = analysis::cacheGridsOf(g);
                    const volume::Cube cached = volume::loadCube(analysis::cacheFileOf(*head, a->input, g, r), lo);
                    for (const auto& name : lo.fields) volume::setGrid(out, volume::findGrid(cached, name));
                }
                volume::saveVdb(out, a->output);
                std::cout << "wrote " << a->output << "\n";
                return;
            }
        }
        if (chunked && useCache && a->output.empty()) {
            ProgressBar bar("analyze " + a->input + " (streamed)");
            const auto report = analysis::ensureFieldsStreamed(a->input, r, a->chunkFrames, bar.fn());
            bar.finish();
            if (!report.uncached.empty()) { // one line: why, and that nothing was kept
                std::string why;
                for (const auto& n : report.notes)
                    if (n.rfind(report.uncached.front() + ": ", 0) == 0 || why.empty()) why = n;
                throw IoError(printable(a->input) + ": the fields of " + report.uncached.front() +
                              " could not be cached (" + why + "), and a streamed cube's fields are not held: nothing was kept");
            }
            for (const auto& g : report.reused) std::cout << g << ": reused from " << analysis::cacheDir(a->input) << "\n";
            for (const auto& g : report.computed)
                std::cout << g << ": computed, cached in " << analysis::cacheDir(a->input) << " (chunked)\n";
            for (const auto& n : report.notes) std::cerr << "cubist: note: " << n << "\n";
            return;
        }
        // A miss: the grids are computed. With CUBIST_HUGE_PAGES=1, run again with glibc's malloc
        // on transparent huge pages first (reexecWithHugePageHeap): 39x fewer page faults, but
        // no time saved where it was measured (README). Nothing is written yet, and the run
        // again decides the same miss (a hit costs one start, never two).
        reexecWithHugePageHeap(programArgv());
        ProgressBar load("load " + a->input);
        volume::LoadOptions o;
        o.progress = load.fn();
        if (!a->frames.empty()) o.frames = parseFrameRange(a->frames, "--frames");
        volume::Cube cube = pipeline::sweepCube(volume::loadCube(a->input, o), sweep);
        load.finish();
        ProgressBar bar("analyze " + a->input);
        const auto report = analysis::ensureFields(cube, useCache ? a->input : "", r, bar.fn());
        bar.finish();
        for (const auto& g : report.reused) std::cout << g << ": reused from " << analysis::cacheDir(a->input) << "\n";
        for (const auto& g : report.computed)
            std::cout << g << ": computed"
                      << (useCache && report.cached(g) ? ", cached in " + analysis::cacheDir(a->input) : "") << "\n";
        // Notes (a cache not used, or not written) after the results: on success only, and
        // never before an error line (the -o write below may still fail).
        if (a->output.empty())
            for (const auto& n : report.notes) std::cerr << "cubist: note: " << n << "\n";
        if (!a->output.empty()) {
            volume::Cube out;
            out.info = cube.info;
            for (const auto& name : cube.fieldNames())
                if (name != volume::kColorField && name != volume::kAlphaField)
                    volume::setGrid(out, volume::findGrid(cube, name));
            volume::saveVdb(out, a->output);
            for (const auto& n : report.notes) std::cerr << "cubist: note: " << n << "\n";
            std::cout << "wrote " << a->output << "\n";
        }
    });
}

} // namespace cubist::app
