#include "commands.h"

#include <cubist/analysis/cache.h>
#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/text.h>
#include <cubist/core/progress.h>
#include <cubist/growth/grower.h>
#include <cubist/output/solids_vtp.h>
#include <cubist/analysis/sat.h>
#include <cubist/solids/kdtree.h>
#include <cubist/solids/solids_file.h>
#include <cubist/solids/shards.h>
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>

#include <iostream>
#include <nlohmann/json.hpp>

namespace cubist::app {

void addGrow(CLI::App& app)
{
    auto* c = app.add_subcommand("grow", "Grow rendering solids (worms) through a cube along a vector field");
    struct Args {
        std::string input, output, kind = "worms", field = "flow", density, integrator = "rk2", vtp, frames;
        double separation = 8, minSeparation = 3, step = 1, spacing = 4;
        bool orientation = false;
        int depth = 6;
        std::string lines;
        double slab = -1;
    };
    auto a = std::make_shared<Args>();
    c->add_option("input", a->input, "a .vdb cube (or any input ingest takes) with colour")->required();
    c->add_option("-o,--output", a->output, "solids file (.cbs)")->required();
    c->add_option("--kind", a->kind, "worms | kdtree | shards");
    c->add_option("--lines", a->lines, "shards: JSON key-framed cutting lines (see README)");
    c->add_option("--depth", a->depth, "kdtree: levels (the paper: 6)");
    c->add_option("--slab", a->slab, "kdtree: slab half-width in frames (default a quarter second)");
    c->add_option("--field", a->field, "flow (optical flow, computed and cached), a vec3 field of the cube, shards:LINES.json (the shard flow) or constant:dx,dy");
    c->add_option("--separation", a->separation, "d_sep in voxels");
    c->add_option("--density", a->density, "importance: denser where importance is high");
    c->add_option("--min-separation", a->minSeparation, "d_sep where importance is highest (with --density)");
    c->add_option("--step", a->step, "integration step in frames, (0, 1]");
    c->add_option("--integrator", a->integrator, "euler, rk2 or rk4");
    c->add_option("--spacing", a->spacing, "B-spline control point spacing in frames");
    c->add_flag("--orientation", a->orientation, "also record stroke orientation (computed and cached)");
    c->add_option("--vtp", a->vtp, "also write VTK PolyData for ParaView: worm polylines, kd-tree cut or cutting-line swept surfaces");
    c->add_option("--frames", a->frames, "source frames A:B to load");
    c->callback([a] {
        if (a->kind != "worms" && a->kind != "kdtree" && a->kind != "shards")
            throw ValueError("--kind " + a->kind + ": expected worms, kdtree or shards");
        if (a->kind == "shards" && a->lines.empty()) throw ValueError("--kind shards needs --lines LINES.json");
        if (a->output.size() < 4 || a->output.substr(a->output.size() - 4) != ".cbs")
            throw ValueError(a->output + ": output must end in .cbs");
        InputSet inputs; // every file read: no output may replace one
        inputs.add(inputFilesOf(a->input));
        inputs.add(analysis::cacheDir(a->input));
        inputs.add(a->lines);
        if (a->field.rfind("shards:", 0) == 0) inputs.add(a->field.substr(7));
        inputs.check(a->output);
        if (!a->vtp.empty()) {
            inputs.check(a->vtp);
            if (a->vtp.size() < 4 || a->vtp.substr(a->vtp.size() - 4) != ".vtp")
                throw ValueError(printable(a->vtp) + ": --vtp output must end in .vtp");
        }
        growth::GrowOptions o;
        o.separation = a->separation;
        o.step = a->step;
        o.integrator = growth::parseIntegrator(a->integrator);
        if (!(a->spacing > 0)) throw ValueError("--spacing " + std::to_string(a->spacing) + ": must be positive");
        ProgressBar load("load " + a->input);
        volume::LoadOptions lo;
        lo.progress = load.fn();
        if (!a->frames.empty()) lo.frames = parseFrameRange(a->frames);
        volume::Cube cube = volume::loadCube(a->input, lo);
        load.finish();
        const std::string cachePath0 = a->frames.empty() ? a->input : "";
        if (a->kind == "shards") {
            const auto lines = solids::readCuttingLines(a->lines, cube.info.width, cube.info.height);
            volume::FieldSampler colour(cube, cube.defaultField(), volume::Interp::Linear);
            solids::SolidsFile f;
            f.solids = solids::shardSolids(lines, cube.info.width, cube.info.height, cube.info.depth,
                                           [&](double x, double y, double t) { return colour.at({x, y, t}); }, a->spacing);
            nlohmann::json keyed = nlohmann::json::array(); // the lines as read, so the file is self-contained
            for (const auto& l : lines) {
                nlohmann::json keys = nlohmann::json::array();
                for (const auto& k : l.keys)
                    keys.push_back({{"frame", k.frame}, {"center", k.center}, {"direction", k.direction}});
                keyed.push_back({{"keys", keys}});
            }
            f.metadata = nlohmann::json{{"kind", "shards"}, {"input", a->input}, {"lines", keyed}}.dump();
            solids::writeSolids(f, a->output);
            if (!a->vtp.empty())
                output::writeCuttingSurfacesVtp(lines, cube.info.width, cube.info.height, cube.info.depth, a->vtp);
            std::cout << "wrote " << a->output << ": " << f.solids.size() << " shards from " << lines.size()
                      << " cutting lines\n";
            return;
        }
        if (a->kind == "kdtree") {
            // Kd-tree cells balance the importance of quarter-second slabs (section 3.2).
            analysis::AnalysisRequest imp;
            imp.importance = true;
            ProgressBar bar("analyze " + a->input);
            const auto rep = analysis::ensureFields(cube, cachePath0, imp, bar.fn());
            bar.finish();
            for (const auto& n : rep.notes) std::cerr << "cubist: note: " << n << "\n";
            const auto sat = analysis::SummedAreaTable::build(cube, analysis::kImportanceField);
            solids::KdTreeOptions ko;
            ko.depth = a->depth;
            ko.slabHalfWidth = a->slab;
            ko.spacing = a->spacing;
            ProgressBar kb("kd-tree " + a->output);
            solids::SolidsFile f;
            f.solids = solids::buildKdTree(sat, &cube, cube.info.fps, ko, kb.fn());
            kb.finish();
            f.metadata = nlohmann::json{{"kind", "kdtree"}, {"input", a->input}, {"depth", ko.depth},
                                        {"slab", ko.slabHalfWidth}, {"spacing", ko.spacing}}
                             .dump();
            solids::writeSolids(f, a->output);
            if (!a->vtp.empty()) output::writeSolidsVtp(f.solids, a->vtp);
            std::cout << "wrote " << a->output << ": " << f.solids.size() << " kd-tree cells, depths 1.." << ko.depth << "\n";
            return;
        }
        analysis::AnalysisRequest req;
        req.flow = a->field == "flow";
        req.orientation = a->orientation;
        if (!a->density.empty()) {
            if (a->density != "importance") throw ValueError("--density " + a->density + ": expected importance");
            req.importance = true;
        }
        const std::string cachePath = a->frames.empty() ? a->input : "";
        if (req.flow || req.orientation || req.importance) {
            ProgressBar bar("analyze " + a->input);
            const auto rep = analysis::ensureFields(cube, cachePath, req, bar.fn());
            for (const auto& n : rep.notes) std::cerr << "cubist: note: " << n << "\n";
        }
        if (req.importance) {
            o.importance = &cube;
            o.minSeparation = a->minSeparation;
        }
        std::unique_ptr<growth::VectorField> field;
        if (a->field.rfind("shards:", 0) == 0) { // the paper's own source of worms
            field = growth::shardFlowField(solids::readCuttingLines(a->field.substr(7), cube.info.width, cube.info.height),
                                           cube.info.width, cube.info.height, cube.info.depth);
        } else if (a->field.rfind("constant:", 0) == 0) {
            const auto parts = split(a->field.substr(9), ',');
            if (parts.size() != 2) throw ValueError("--field " + a->field + ": expected constant:dx,dy");
            const Vec3 v = parseVec3(parts[0] + "," + parts[1] + ",1", "--field");
            field = growth::constantField(v, cube.info.width, cube.info.height, cube.info.depth);
        } else {
            field = growth::gridField(cube, a->field);
        }
        ProgressBar bar("grow " + a->output);
        growth::GrowStats st;
        const auto curves = growth::growCurves(*field, o, &st, bar.fn());
        bar.finish();
        solids::SolidsFile f;
        f.solids = growth::makeWorms(curves, &cube, a->spacing);
        f.metadata = nlohmann::json{{"kind", "worms"}, {"input", a->input}, {"field", a->field},
                                    {"separation", o.separation}, {"step", o.step},
                                    {"integrator", growth::toString(o.integrator)}, {"spacing", a->spacing},
                                    {"density", a->density},
                                    {"min_separation", req.importance ? a->minSeparation : 0.0},
                                    {"frames", {cube.info.firstFrame, cube.info.firstFrame + cube.info.depth - 1}}}
                         .dump();
        solids::writeSolids(f, a->output);
        if (!a->vtp.empty()) output::writeSolidsVtp(f.solids, a->vtp);
        std::cout << "wrote " << a->output << ": " << f.solids.size() << " worms (" << st.born << " born, "
                  << st.tooClose << " ended too close, " << st.leftVolume << " left the frame, " << st.dropped
                  << " too short)\n";
        if (!a->vtp.empty()) std::cout << "wrote " << a->vtp << "\n";
    });
}

} // namespace cubist::app
