// Input kinds and names: detectSource, the PLOT3D pairing, checkFinite. No loader is
// referenced here (they are in io_load.cpp with loadCube), so a program that only detects
// kinds and reads .vdb headers (the light `cubist info`) links none of OpenCV, VTK or EXR.
#include "detail/loaders.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace cubist::volume {

const char* toString(SourceKind k)
{
    switch (k) {
    case SourceKind::Video: return "video";
    case SourceKind::ImageSequence: return "image sequence";
    case SourceKind::ExrSequence: return "EXR sequence";
    case SourceKind::Vdb: return "OpenVDB";
    case SourceKind::VtkImage: return "VTK image";
    case SourceKind::Raw: return "raw";
    case SourceKind::Slc: return "SLC";
    case SourceKind::VtkGrid: return "VTK grid";
    case SourceKind::Plot3d: return "PLOT3D";
    case SourceKind::Unknown: return "unknown";
    }
    return "unknown";
}

const std::string& supportedFormats()
{
    // the videos are videoExtensions() itself, so the refusal cannot name fewer than are read
    static const std::string s = [] {
        std::string v;
        for (const auto& e : videoExtensions()) v += (v.empty() ? "" : " ") + e;
        return "videos (" + v + "), ";
    }() +
        "image sequences (.png .jpg .jpeg .tif .tiff .bmp: a file, a folder or a frame_%04d/#### pattern), "
        "EXR (.exr), OpenVDB (.vdb), VTK images (.vti, legacy .vtk STRUCTURED_POINTS), MetaImage (.mha .mhd), "
        "NRRD (.nrrd .nhdr), SLC (.slc), VTK grids resampled onto an image (.vtr .vts, legacy .vtk "
        "RECTILINEAR_GRID and STRUCTURED_GRID), binary PLOT3D grids with their q file (.xyz .x .g .grd .p3d, "
        "NAMExyz.bin) and raw samples (.raw, or LoadOptions::raw)";
    return s;
}

static std::string lower(std::string s)
{
    std::transform(s.begin(), s.end(), s.begin(), ::tolower);
    return s;
}

const std::vector<std::string>& videoExtensions()
{
    static const std::vector<std::string> v = {".mp4", ".mov", ".avi", ".mkv", ".webm", ".m4v", ".mpg",
                                               ".mpeg", ".ts",  ".mts", ".m2ts", ".wmv", ".flv", ".ogv",
                                               ".3gp", ".mxf", ".y4m", ".gif", ".mjpeg", ".mjpg", ".nut", ".dv"};
    return v;
}

namespace {

bool plot3dGridName(const fs::path& p)
{
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    std::string stem = p.stem().string();
    std::transform(stem.begin(), stem.end(), stem.begin(), ::tolower);
    if (ext == ".xyz" || ext == ".x" || ext == ".g" || ext == ".grd" || ext == ".p3d") return true;
    return ext == ".bin" && stem.size() >= 3 && stem.compare(stem.size() - 3, 3, "xyz") == 0;
}

} // namespace

namespace detail {
bool plot3dSolutionName(const std::string& path)
{
    const fs::path p(path);
    std::string ext = p.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".q") return true;
    const std::string stem = p.stem().string();
    if (ext != ".bin" || stem.empty() || (stem.back() != 'q' && stem.back() != 'Q')) return false;
    std::error_code ec;
    return fs::exists(p.parent_path() / (stem.substr(0, stem.size() - 1) + (stem.back() == 'Q' ? "XYZ" : "xyz") +
                                         p.extension().string()),
                      ec);
}
} // namespace detail

std::string plot3dSolutionFor(const std::string& grid)
{
    const fs::path p(grid);
    const std::string name = p.filename().string();
    std::string low = name;
    std::transform(low.begin(), low.end(), low.begin(), ::tolower);
    std::vector<std::string> tries;
    const auto at = low.rfind("xyz");
    if (at != std::string::npos) tries.push_back(name.substr(0, at) + "q" + name.substr(at + 3));
    tries.push_back(p.stem().string() + ".q");
    std::error_code ec;
    for (const auto& t : tries) {
        const fs::path q = p.parent_path() / t;
        if (t != name && fs::exists(q, ec)) return q.string();
    }
    return {};
}

SourceKind detectSource(const std::string& path, bool rawGiven)
{
    if (rawGiven) return SourceKind::Raw;
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
        for (fs::directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec))
            if (lower(it->path().extension().string()) == ".exr") return SourceKind::ExrSequence;
        return SourceKind::ImageSequence;
    }
    const std::string ext = lower(fs::path(path).extension().string());
    if (ext == ".vdb") return SourceKind::Vdb;
    if (ext == ".vtk" && fs::is_regular_file(path, ec)) {
        // a legacy file says what it holds on its DATASET line (after a title of at most 256)
        std::ifstream in(path, std::ios::binary);
        std::string head(1024, '\0');
        in.read(head.data(), std::streamsize(head.size()));
        head.resize(std::size_t(std::max<std::streamsize>(in.gcount(), 0)));
        const std::string ds = legacyVtkDataset(head);
        if (ds == "RECTILINEAR_GRID" || ds == "STRUCTURED_GRID") return SourceKind::VtkGrid;
    }
    if (ext == ".vti" || ext == ".vtk" || ext == ".mha" || ext == ".mhd" || ext == ".nrrd" ||
        ext == ".nhdr")
        return SourceKind::VtkImage;
    if (ext == ".vtr" || ext == ".vts") return SourceKind::VtkGrid;
    if (ext == ".slc") return SourceKind::Slc;
    if (plot3dGridName(path) || detail::plot3dSolutionName(path)) return SourceKind::Plot3d;
    if (ext == ".exr") return SourceKind::ExrSequence; // a single EXR is a one-frame sequence
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" ||
        ext == ".bmp")
        return SourceKind::ImageSequence;
    if (ext == ".raw") return SourceKind::Raw;
    if (std::find(videoExtensions().begin(), videoExtensions().end(), ext) != videoExtensions().end())
        return SourceKind::Video;
    return SourceKind::Unknown;
}

void checkFinite(const Cube& cube, const std::string& path)
{
    for (const auto& g : cube.grids()->grids) {
        auto report = [&](const openvdb::Coord& c, double v) {
            throw ValueError(path + ": " + (std::isnan(v) ? "NaN" : "Inf") + " in field '" +
                             g->getName() + "' at voxel (" + std::to_string(c.x()) + ", " +
                             std::to_string(c.y()) + ", " + std::to_string(c.z()) +
                             "); expected finite values");
        };
        if (auto f = openvdb::gridConstPtrCast<openvdb::FloatGrid>(g)) {
            if (!std::isfinite(f->background())) report(openvdb::Coord(0), f->background());
            for (auto it = f->cbeginValueAll(); it; ++it)
                if (!std::isfinite(*it)) report(it.getCoord(), *it);
        } else if (auto v = openvdb::gridConstPtrCast<openvdb::Vec3fGrid>(g)) {
            for (auto it = v->cbeginValueAll(); it; ++it)
                for (int k = 0; k < 3; ++k)
                    if (!std::isfinite((*it)[k])) report(it.getCoord(), (*it)[k]);
        }
    }
}

} // namespace cubist::volume
