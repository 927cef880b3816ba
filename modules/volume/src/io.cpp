#include "detail/loaders.h"

#include <cubist/core/error.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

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
    }
    return "unknown";
}

static std::string lower(std::string s)
{
    std::transform(s.begin(), s.end(), s.begin(), ::tolower);
    return s;
}

SourceKind detectSource(const std::string& path, bool rawGiven)
{
    if (rawGiven) return SourceKind::Raw;
    if (fs::is_directory(path)) {
        for (const auto& e : fs::directory_iterator(path))
            if (lower(e.path().extension().string()) == ".exr") return SourceKind::ExrSequence;
        return SourceKind::ImageSequence;
    }
    const std::string ext = lower(fs::path(path).extension().string());
    if (ext == ".vdb") return SourceKind::Vdb;
    if (ext == ".vti" || ext == ".vtk" || ext == ".mha" || ext == ".mhd" || ext == ".nrrd" ||
        ext == ".nhdr")
        return SourceKind::VtkImage;
    if (ext == ".exr") {
        if (isSequencePattern(path)) return SourceKind::ExrSequence;
        return SourceKind::ExrSequence; // a single EXR is a one-frame sequence
    }
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" ||
        ext == ".bmp")
        return SourceKind::ImageSequence;
    if (ext == ".raw") return SourceKind::Raw;
    return SourceKind::Video;
}

Cube loadCube(const std::string& path, const LoadOptions& opts)
{
    const SourceKind kind = detectSource(path, opts.raw.has_value());
    // A single image file (no pattern) is a one-frame sequence: list it as its own folder would.
    const bool singleImage = (kind == SourceKind::ImageSequence || kind == SourceKind::ExrSequence) &&
                             !fs::is_directory(path) && !isSequencePattern(path);
    if (singleImage && !fs::exists(path)) throw IoError(path + ": no such file");
    switch (kind) {
    case SourceKind::Video: return detail::loadVideo(path, opts);
    case SourceKind::ImageSequence: return detail::loadImageSequence(path, opts);
    case SourceKind::ExrSequence: return detail::loadExrSequence(path, opts);
    case SourceKind::Vdb: return detail::loadVdb(path, opts);
    case SourceKind::VtkImage: return detail::loadVtkImage(path, opts);
    case SourceKind::Raw: return detail::loadRaw(path, opts);
    }
    throw ValueError(path + ": unknown source kind");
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
