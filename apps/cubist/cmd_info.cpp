// `cubist info` in the heavy half: every input (the light executable prints a .cbs and a .vdb
// header whose cache holds no derived fields itself, with info.cpp's same code).
#include "commands.h"
#include "info.h"

#include <cubist/analysis/cache.h>
#include <cubist/core/progress.h>
#include <cubist/core/text.h>
#include <cubist/core/error.h>
#include <cubist/volume/io.h>
#include <cubist/volume/precheck.h>

#include <cstdio>
#include <iostream>
#include <memory>

namespace cubist::app {

/// The derived fields cached for `path`, each with whether its key matches the cube now.
static void printDerived(const std::string& path, const volume::Cube& cube)
{
    const auto cached = analysis::listCache(path);
    if (cached.empty()) return;
    std::printf("derived (cached in %s)\n", analysis::cacheDir(path).c_str());
    for (const auto& g : cached) {
        std::string grids;
        for (const auto& n : g.grids) grids += (grids.empty() ? "" : ", ") + n;
        const bool fresh = g.key == analysis::cacheKey(cube, path, g.group, analysis::requestFromParams(g.params));
        std::printf("  %-12s %s  [%s]  %s\n", g.group.c_str(), grids.c_str(),
                    g.legacy ? "not read: an older cubist's plain name" : fresh ? "current" : "stale: input changed",
                    g.params.c_str());
    }
}

static void printCube(const std::string& path, const volume::Cube& cube, bool decoded = true)
{
    printCube(path, cube, decoded, [&] { printDerived(path, cube); });
}

void addInfo(CLI::App& app)
{
    auto a = std::make_shared<InfoArgs>();
    auto* c = addInfoOptions(app, *a);
    c->callback([a] {
        const std::string* path = &a->input;
        const std::string* resample = &a->resample;
        const std::string* q = &a->q;
        if (isSolidsFile(*path)) {
            printSolidsInfo(*path);
            return;
        }
        const volume::SourceKind kind = volume::detectSource(*path);
        if (kind == volume::SourceKind::Vdb && resample->empty() && q->empty()) {
            printCube(*path, volume::readVdbHeader(*path));
            return;
        }
        if (kind == volume::SourceKind::Video) { // the header, not the frames
            printCube(*path, volume::readVideoHeader(*path), false);
            return;
        }
        volume::LoadOptions o;
        if (!resample->empty()) {
            const auto parts = split(*resample, 'x');
            if (parts.size() != 3) throw ValueError("--resample " + printable(*resample) + ": expected WxHxD (three sizes)");
            for (int i = 0; i < 3; ++i)
                o.resample[std::size_t(i)] = int(parseInteger(parts[std::size_t(i)], "--resample " + printable(*resample) +
                                                 ": size", 1, volume::kMaxVolumeSide));
        }
        o.plot3dQ = *q;
        std::vector<std::string> notes;
        o.note = [&notes](const std::string& n) { notes.push_back(n); };
        ProgressBar bar("load " + *path);
        o.progress = bar.fn();
        const auto cube = volume::loadCube(*path, o);
        bar.finish();
        for (const auto& n : notes) std::cerr << "cubist: note: " << inCliWords(n) << "\n";
        printCube(*path, cube);
    });
}

} // namespace cubist::app
