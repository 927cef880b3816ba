// `cubist info`, the part both halves of the command link (info.h): light, no VTK or OpenCV.
#include "info.h"

#include <cubist/analysis/cache.h>
#include <cubist/core/text.h>
#include <cubist/solids/solids_file.h>
#include <cubist/volume/io.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

namespace cubist::app {

CLI::App* addInfoOptions(CLI::App& app, InfoArgs& a)
{
    auto* c = app.add_subcommand("info", "Print what a cube (or any loadable input) holds");
    c->add_option("input", a.input, ".vdb cube (header only, no voxels read), or any input ingest takes")->required();
    c->add_option("--resample", a.resample, "grids (.vtr .vts, legacy .vtk grids, PLOT3D): image points WxHxD to resample onto (default: the grid's point counts)");
    c->add_option("--q", a.q, "PLOT3D: the solution (q) file (default: the one beside the grid by name)");
    return c;
}

bool isSolidsFile(const std::string& input) { return input.size() > 4 && input.substr(input.size() - 4) == ".cbs"; }

bool infoIsLight(const InfoArgs& a)
{
    try {
        if (isSolidsFile(a.input)) return true;
        if (!a.resample.empty() || !a.q.empty() || volume::detectSource(a.input) != volume::SourceKind::Vdb)
            return false;
        // analysis::listCache's files (any variant of a derived field): any of them, and the
        // heavy half prints the cube, with them and their keys.
        return !analysis::hasCachedFields(a.input);
    } catch (...) {
        return false;
    }
}

void printSolidsInfo(const std::string& path)
{
    // A large file in format version 3: its header, head and block index, and its first
    // solid's block, not the whole file (which readSolids would hold, and refuse past the
    // memory budget).
    std::error_code ec;
    if (std::filesystem::is_regular_file(path, ec) && std::filesystem::file_size(path, ec) > solids::SolidsReader::kHoldBytes) {
        const solids::SolidsReader r(path);
        if (r.version() >= 3) {
            std::printf("file        %s\n", printable(path).c_str());
            std::printf("solids      %zu (format version %u)\n", r.size(), unsigned(r.version()));
            if (r.size() > 0) {
                const solids::Solid first = r.read(0);
                const auto [t0, t1] = r.span();
                std::printf("kind        %s\n", solids::toString(first.kind));
                std::printf("frames      %g..%g\n", t0, t1);
                std::printf("tracks      %zu a solid (", first.tracks.size());
                for (std::size_t k = 0; k < first.tracks.size(); ++k)
                    std::printf("%s%s", k ? ", " : "", printable(first.tracks[k].first).c_str());
                std::printf("; the first solid's: the file is not read whole)\n");
            }
            std::printf("made with   %s\n", printable(r.metadata()).c_str());
            return;
        }
    }
    const auto f = solids::readSolids(path);
    double t0 = 1e300, t1 = -1e300;
    std::size_t tracks = 0;
    for (const auto& s : f.solids) {
        t0 = std::min(t0, s.t0);
        t1 = std::max(t1, s.t1);
        tracks += s.tracks.size();
    }
    std::printf("file        %s\n", printable(path).c_str());
    std::printf("solids      %zu (format version %u)\n", f.solids.size(), unsigned(f.version));
    if (!f.solids.empty()) {
        std::printf("kind        %s\n", solids::toString(f.solids.front().kind));
        std::printf("frames      %g..%g\n", t0, t1);
        std::printf("tracks      %zu (", tracks);
        for (std::size_t k = 0; k < f.solids.front().tracks.size(); ++k)
            std::printf("%s%s", k ? ", " : "", printable(f.solids.front().tracks[k].first).c_str());
        std::printf(" per solid)\n");
    }
    std::printf("made with   %s\n", printable(f.metadata).c_str()); // metadata is input: no raw control characters
}

void printCube(const std::string& path, const volume::Cube& cube, bool decoded, const std::function<void()>& derived)
{
    const auto& i = cube.info;
    std::printf("file        %s\n", printable(path).c_str());
    std::printf("kind        %s%s%s\n", i.kind.c_str(), i.colorSpace.empty() ? "" : ", ",
                i.colorSpace.c_str());
    std::printf("size        %d x %d x %d voxels (x, y, %s)\n", i.width, i.height, i.depth,
                i.kind == "video" ? "t" : "z");
    if (i.kind == "video") {
        if (decoded)
            std::printf("frames      %d (source frames %d..%d of %d)\n", i.depth, i.firstFrame,
                        i.firstFrame + i.depth - 1, i.sourceFrames);
        else
            std::printf("frames      %d (as the container's header says; not decoded: ingest checks them)\n", i.depth);
        std::printf("fps         %g (%.3f s)\n", i.fps, i.fps > 0 ? i.depth / i.fps : 0.0);
        if (i.scale != 1) std::printf("scale       %g\n", i.scale);
    } else {
        std::printf("slices      %d (source slices %d..%d of %d)\n", i.depth, i.firstFrame,
                    i.firstFrame + i.depth - 1, i.sourceFrames);
    }
    std::printf("spacing     %g %g %g\n", i.spacing.x, i.spacing.y, i.spacing.z);
    std::printf("origin      %g %g %g\n", i.origin.x, i.origin.y, i.origin.z);
    std::printf("source      %s\n", printable(i.madeFrom.empty() ? i.source : i.madeFrom).c_str());
    if (volume::detectSource(path) == volume::SourceKind::Vdb)
        if (const int k = volume::vdbChunkFrames(path); k > 0)
            std::printf("stored      chunked: %d files of %d frames beside the index\n", (i.depth + k - 1) / k, k);
    std::printf("fields\n");
    for (const auto& f : cube.fields()) {
        std::printf("  %-12s %-5s", printable(f.name).c_str(), volume::toString(f.type));
        if (!decoded) {
            std::printf("  not decoded\n");
            continue;
        }
        if (f.rangeKnown) std::printf("  range [%g, %g]", f.min, f.max);
        else std::printf("  range unknown");
        std::printf("  active %lld voxels", static_cast<long long>(f.activeVoxels));
        if (f.memoryBytes > 0) std::printf("  %.1f MiB", f.memoryBytes / 1048576.0);
        std::printf("\n");
    }
    if (derived) derived();
    // solids that `cubist render` made from this cube (keyed in their names and metadata)
    std::vector<std::pair<std::string, std::uintmax_t>> solidsFiles;
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(analysis::cacheDir(path), ec))
        if (e.path().extension() == ".cbs") solidsFiles.emplace_back(e.path().filename().string(), e.file_size(ec));
    std::sort(solidsFiles.begin(), solidsFiles.end());
    if (!solidsFiles.empty()) {
        std::printf("solids (cached in %s)\n", analysis::cacheDir(path).c_str());
        for (const auto& [name, size] : solidsFiles) std::printf("  %s  %.1f MiB\n", name.c_str(), size / 1048576.0);
    }
}

} // namespace cubist::app
