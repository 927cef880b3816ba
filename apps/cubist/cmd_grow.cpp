#include "commands.h"

#include <cubist/analysis/cache.h>
#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/text.h>
#include <cubist/core/progress.h>
#include <cubist/output/solids_vtp.h>
#include <cubist/pipeline/recipes.h>
#include <cubist/pipeline/sweep.h>
#include <cubist/solids/solids_file.h>
#include <cubist/solids/shards.h>
#include <cubist/volume/io.h>

#include <iostream>
#include <nlohmann/json.hpp>

namespace cubist::app {

void addGrow(CLI::App& app)
{
    auto* c = app.add_subcommand("grow", "Make rendering solids (.cbs): worms grown along a vector field, kd-tree cells or shards");
    struct Args {
        std::string input, output, kind = "worms", field = "flow", density, integrator = "rk2", vtp, frames;
        double separation = 8, minSeparation = 3, step = 1, spacing = 4;
        bool orientation = false, noKeepLevel = false;
        int depth = 6;
        std::string lines, recipe, flowField, colour, sweep = "z";
        double eps = 1e-3;
        double slab = -1;
    };
    auto a = std::make_shared<Args>();
    c->add_option("input", a->input, "a .vdb cube (or any input ingest takes) with colour, or a scalar volume with --colour")->required();
    c->add_option("-o,--output", a->output, "solids file (.cbs)")->required();
    c->add_option("--kind", a->kind, "worms (default) | kdtree | shards");
    c->add_option("--lines", a->lines, "shards: JSON key-framed cutting lines (see README)");
    c->add_option("--depth", a->depth, "kdtree: levels (the paper: 6)");
    c->add_option("--slab", a->slab, "kdtree: slab half-width in frames (default a quarter second)");
    c->add_option("--field", a->field, "flow (the default: optical flow, computed and cached), isodensity:NAME (where the float field NAME "
                                       "stays constant as z advances; computed and cached), a vec3 field of the cube (a flow: (dx, dy, dt), dt > 0), "
                                       "projected:NAME[:SPEED] (a dataset's vector field, a velocity say, projected into the "
                                       "plane, its fastest point SPEED voxels a slice, default 1), "
                                       "shards:LINES.json (the shard flow) or constant:dx,dy");
    c->add_option("--flow-field", a->flowField, "--field flow: the field the optical flow is computed from (default: the colour)");
    c->add_option("--eps", a->eps, "--field isodensity:NAME: regulariser, in units of NAME's range per voxel");
    c->add_flag("--no-keep-level", a->noKeepLevel, "--field isodensity:NAME: do not move the worms back onto their density after each step");
    c->add_option("--colour", a->colour, "a scalar volume: [MAP:]FIELD, the float field the worms record (a \"value\" track) "
                                         "and are coloured by through MAP (viridis, the default, or grey)");
    c->add_option("--separation", a->separation, "d_sep in voxels (default 8)");
    c->add_option("--density", a->density, "importance: denser where importance is high");
    c->add_option("--min-separation", a->minSeparation, "d_sep where importance is highest (with --density; default 3)");
    c->add_option("--step", a->step, "integration step in frames, (0, 1] (default 1)");
    c->add_option("--integrator", a->integrator, "euler, rk2 (default) or rk4");
    c->add_option("--spacing", a->spacing, "B-spline control point spacing in frames (default 4)");
    c->add_flag("--orientation", a->orientation, "also record stroke orientation (computed and cached)");
    c->add_option("--vtp", a->vtp, "also write VTK PolyData for ParaView: worm polylines, kd-tree cut or cutting-line swept surfaces");
    c->add_option("--frames", a->frames, "source frames A:B to load");
    c->add_option("--sweep", a->sweep, "volumes: the axis (x, y or z) swept like t (see ingest --sweep); not z: nothing is cached");
    c->add_option("--recipe", a->recipe, "JSON recipe of the solids (keys as in a solids file's \"recipe\"); flags override it");
    c->callback([a, c] {
        if (a->kind != "worms" && a->kind != "kdtree" && a->kind != "shards")
            throw ValueError("--kind " + a->kind + ": expected worms, kdtree or shards");
        if (a->kind == "shards" && a->lines.empty()) throw ValueError("--kind shards needs --lines LINES.json");
        if (a->output.size() < 4 || a->output.substr(a->output.size() - 4) != ".cbs")
            throw ValueError(a->output + ": output must end in .cbs");
        // flags -> recipe: a flag given overrides --recipe, which overrides the recipe's defaults
        const auto given = [&](const char* flag) { return c->count(flag) > 0; };
        const std::string recipeText = a->recipe.empty() ? "{}" : readInputFile(a->recipe, std::size_t(1) << 20, "recipe");
        pipeline::WormRecipe wr;
        pipeline::KdTreeRecipe kr;
        pipeline::ShardRecipe sr;
        if (a->kind == "worms") {
            wr = pipeline::wormRecipeFromJson(recipeText, a->recipe.empty() ? "--recipe" : a->recipe);
            if (given("--field")) wr.field = a->field;
            if (given("--separation")) wr.separation = a->separation;
            if (given("--density")) {
                if (a->density != "importance") throw ValueError("--density " + a->density + ": expected importance");
                wr.density = true;
            }
            if (given("--min-separation")) wr.minSeparation = a->minSeparation;
            if (given("--step")) wr.step = a->step;
            if (given("--integrator")) wr.integrator = a->integrator;
            if (given("--spacing")) wr.spacing = a->spacing;
            if (given("--orientation")) wr.orientation = a->orientation;
            if (given("--flow-field")) wr.flowField = a->flowField;
            if (given("--eps")) wr.eps = a->eps;
            if (given("--colour")) wr.colour = a->colour;
            if (given("--no-keep-level")) wr.keepLevel = false;
            pipeline::validate(wr);
        } else if (a->kind == "kdtree") {
            kr = pipeline::kdTreeRecipeFromJson(recipeText, a->recipe.empty() ? "--recipe" : a->recipe);
            if (given("--depth")) kr.depth = a->depth;
            if (given("--slab")) kr.slab = a->slab;
            if (given("--spacing")) kr.spacing = a->spacing;
            pipeline::validate(kr);
        } else {
            sr = pipeline::shardRecipeFromJson(recipeText, a->recipe.empty() ? "--recipe" : a->recipe);
            if (given("--spacing")) sr.spacing = a->spacing;
            pipeline::validate(sr);
        }
        InputSet inputs; // every file read: no output may replace one
        inputs.add(inputFilesOf(a->input));
        inputs.add(analysis::cacheDir(a->input));
        inputs.add(a->lines);
        inputs.add(a->recipe);
        if (wr.field.rfind("shards:", 0) == 0) inputs.add(wr.field.substr(7));
        inputs.check(a->output);
        if (!a->vtp.empty()) {
            inputs.check(a->vtp);
            if (a->vtp.size() < 4 || a->vtp.substr(a->vtp.size() - 4) != ".vtp")
                throw ValueError(printable(a->vtp) + ": --vtp output must end in .vtp");
        }
        const pipeline::SweepAxis sweep = pipeline::parseSweepAxis(a->sweep, "--sweep");
        // A chunked cube's worms along its flow are grown a window at a time (issue 15): the
        // cube is never held, only its header is read here.
        const bool streamed = a->kind == "worms" && a->frames.empty() && sweep == pipeline::SweepAxis::Z &&
                              pipeline::streamsWorms(a->input, wr);
        volume::Cube cube;
        if (streamed) {
            cube = volume::readVdbHeader(a->input);
        } else {
            ProgressBar load("load " + a->input);
            volume::LoadOptions lo;
            lo.progress = load.fn();
            if (!a->frames.empty()) lo.frames = parseFrameRange(a->frames, "--frames");
            cube = pipeline::sweepCube(volume::loadCube(a->input, lo), sweep);
            load.finish();
        }
        // A turned cube's fields are not the input's: the cache (keyed by the input) is not used.
        const std::string cachePath = a->frames.empty() && sweep == pipeline::SweepAxis::Z ? a->input : "";
        const nlohmann::json frames = {cube.info.firstFrame, cube.info.firstFrame + cube.info.depth - 1};
        if (a->kind == "shards") {
            const auto lines = solids::readCuttingLines(a->lines, cube.info.width, cube.info.height);
            solids::SolidsFile f;
            f.solids = pipeline::buildShardSolids(cube, lines, sr);
            nlohmann::json keyed = nlohmann::json::array(); // the lines as read, so the file is self-contained
            for (const auto& l : lines) {
                nlohmann::json keys = nlohmann::json::array();
                for (const auto& k : l.keys)
                    keys.push_back({{"frame", k.frame}, {"center", k.center}, {"direction", k.direction}});
                keyed.push_back({{"keys", keys}});
            }
            f.metadata = nlohmann::json{{"kind", "shards"}, {"input", a->input}, {"lines", keyed},
                                        {"recipe", nlohmann::json::parse(pipeline::toJson(sr))}, {"frames", frames}}
                             .dump();
            solids::writeSolids(f, a->output);
            if (!a->vtp.empty())
                output::writeCuttingSurfacesVtp(lines, cube.info.width, cube.info.height, cube.info.depth, a->vtp, &cube.info);
            std::cout << "wrote " << a->output << ": " << f.solids.size() << " shards from " << lines.size()
                      << " cutting lines\n";
            return;
        }
        // one progress bar per stage of the build, each finished when the next starts
        std::unique_ptr<ProgressBar> stageBar;
        const pipeline::StageProgress stage = [&](const std::string& name) {
            if (stageBar) stageBar->finish();
            stageBar = std::make_unique<ProgressBar>(name);
            return stageBar->fn();
        };
        pipeline::BuildReport rep;
        solids::SolidsFile f;
        if (a->kind == "kdtree") {
            f.solids = pipeline::buildKdTree(cube, cachePath, kr, stage, &rep);
            f.metadata = nlohmann::json{{"kind", "kdtree"}, {"input", a->input},
                                        {"recipe", nlohmann::json::parse(pipeline::toJson(kr))}, {"frames", frames}}
                             .dump();
        } else {
            nlohmann::json m{{"kind", "worms"}, {"input", a->input},
                             {"recipe", nlohmann::json::parse(pipeline::toJson(wr))}, {"frames", frames}};
            if (sweep != pipeline::SweepAxis::Z) m["sweep"] = pipeline::toString(sweep); // the worms' t is that axis
            f.metadata = m.dump();
        }
        std::uint64_t count = 0;
        if (streamed) {
            // each worm to the file as it is finished (a long video's worms are not all held)
            solids::SolidsWriter out(a->output, f.metadata);
            pipeline::buildWormsStreamed(a->input, wr, stage, &rep, [&](solids::Solid&& s) { out.add(s); });
            if (stageBar) stageBar->finish();
            stageBar.reset();
            out.finish();
            count = out.count();
            if (!a->vtp.empty()) f.solids = solids::readSolids(a->output).solids; // the polylines need them all
        } else {
            if (a->kind != "kdtree") f.solids = pipeline::buildWorms(cube, cachePath, wr, stage, &rep);
            if (stageBar) stageBar->finish();
            stageBar.reset();
            solids::writeSolids(f, a->output);
            count = f.solids.size();
        }
        for (const auto& n : rep.notes) std::cerr << "cubist: note: " << n << "\n";
        if (!a->vtp.empty()) output::writeSolidsVtp(f.solids, a->vtp, &cube.info); // in the dataset's world
        if (a->kind == "kdtree") {
            std::cout << "wrote " << a->output << ": " << count << " kd-tree cells, depths 1.." << kr.depth << "\n";
            return;
        }
        std::cout << "wrote " << a->output << ": " << count << " worms (" << rep.born << " born, "
                  << rep.tooClose << " ended too close, " << rep.leftVolume << " left the frame, " << rep.dropped
                  << " too short)\n";
        if (!a->vtp.empty()) std::cout << "wrote " << a->vtp << "\n";
    });
}

} // namespace cubist::app
