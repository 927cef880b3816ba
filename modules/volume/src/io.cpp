#include "detail/loaders.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cmath>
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
    std::error_code ec;
    if (fs::is_directory(path, ec)) {
        for (fs::directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec))
            if (lower(it->path().extension().string()) == ".exr") return SourceKind::ExrSequence;
        return SourceKind::ImageSequence;
    }
    const std::string ext = lower(fs::path(path).extension().string());
    if (ext == ".vdb") return SourceKind::Vdb;
    if (ext == ".vti" || ext == ".vtk" || ext == ".mha" || ext == ".mhd" || ext == ".nrrd" ||
        ext == ".nhdr")
        return SourceKind::VtkImage;
    if (ext == ".exr") return SourceKind::ExrSequence; // a single EXR is a one-frame sequence
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" ||
        ext == ".bmp")
        return SourceKind::ImageSequence;
    if (ext == ".raw") return SourceKind::Raw;
    return SourceKind::Video;
}

namespace {

std::string trim(const std::string& s)
{
    const auto a = s.find_first_not_of(" \t\r\n");
    if (a == std::string::npos) return {};
    const auto b = s.find_last_not_of(" \t\r\n");
    return s.substr(a, b - a + 1);
}

/// The value of the first "key = value" (MetaImage) or "key: value" (NRRD) line of a header
/// among the first 64 KiB of `path`; empty when absent or unreadable. Never blocks: only
/// regular files are opened.
std::string headerValue(const std::string& path, const std::vector<std::string>& keys, char sep)
{
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) return {};
    std::ifstream in(path, std::ios::binary);
    std::string text(64 * 1024, '\0');
    in.read(text.data(), std::streamsize(text.size()));
    text.resize(std::size_t(std::max<std::streamsize>(in.gcount(), 0)));
    std::size_t pos = 0;
    while (pos < text.size()) {
        std::size_t nl = text.find('\n', pos);
        if (nl == std::string::npos) nl = text.size();
        const std::string line = text.substr(pos, nl - pos);
        pos = nl + 1;
        const auto eq = line.find(sep);
        if (eq == std::string::npos) continue;
        const std::string key = trim(line.substr(0, eq));
        for (const auto& k : keys)
            if (lower(key) == lower(k)) return trim(line.substr(eq + 1));
    }
    return {};
}

bool hasExtension(const fs::path& p, const std::vector<std::string>& exts)
{
    const std::string e = lower(p.extension().string());
    return std::find(exts.begin(), exts.end(), e) != exts.end();
}

} // namespace

std::vector<std::string> inputFiles(const std::string& input)
{
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
        std::vector<std::string> files;
        for (fs::directory_iterator it(input, ec), end; !ec && it != end; it.increment(ec)) {
            std::error_code ec2;
            if ((hasExtension(it->path(), detail::imageExtensions()) ||
                 hasExtension(it->path(), detail::exrExtensions())) &&
                fs::is_regular_file(it->path(), ec2))
                files.push_back(it->path().string());
        }
        std::sort(files.begin(), files.end());
        return files;
    }
    if (isSequencePattern(input) && !fs::exists(input, ec)) {
        std::vector<std::string> files;
        for (const auto& [n, f] : detail::matchPattern(input)) files.push_back(f);
        return files;
    }
    const std::string ext = lower(fs::path(input).extension().string());
    const fs::path dir = fs::path(input).parent_path();
    auto beside = [&](const std::string& name) { return fs::path(name).is_absolute() ? name : (dir / name).string(); };
    if (ext == ".mhd" || ext == ".mha") {
        const std::string data = headerValue(input, {"ElementDataFile"}, '=');
        // LOCAL: the data follows the header; LIST and file patterns are not loaded
        if (data.empty() || data == "LOCAL" || data.compare(0, 4, "LIST") == 0 ||
            data.find_first_of(" \t") != std::string::npos)
            return {input};
        return {input, beside(data)};
    }
    if (ext == ".nhdr") {
        const std::string data = headerValue(input, {"data file", "datafile"}, ':');
        if (data.empty() || data.compare(0, 4, "LIST") == 0 || data.find_first_of(" \t") != std::string::npos)
            return {input};
        return {input, beside(data)};
    }
    return {input};
}

Cube loadCube(const std::string& path, const LoadOptions& opts)
{
    silenceLibraryLogs();
    const SourceKind kind = detectSource(path, opts.raw.has_value());
    std::error_code ec;
    const bool sequence = kind == SourceKind::ImageSequence || kind == SourceKind::ExrSequence;
    // A single image file (no pattern) is a one-frame sequence; every other kind is one file,
    // which must be a regular file: a FIFO would block and a device read forever.
    if (!sequence || (!fs::is_directory(path, ec) && !isSequencePattern(path))) {
        if (!fs::exists(path, ec)) throw IoError(printable(path) + ": no such file");
        static const char* what[] = {"video", "image", "EXR image", ".vdb", "volume", "raw data"};
        requireRegularFile(path, what[int(kind)]);
    }
    try {
        switch (kind) {
        case SourceKind::Video: return detail::loadVideo(path, opts);
        case SourceKind::ImageSequence: return detail::loadImageSequence(path, opts);
        case SourceKind::ExrSequence: return detail::loadExrSequence(path, opts);
        case SourceKind::Vdb: return detail::loadVdb(path, opts);
        case SourceKind::VtkImage: return detail::loadVtkImage(path, opts);
        case SourceKind::Raw: return detail::loadRaw(path, opts);
        }
    } catch (const Error&) {
        throw;
    } catch (const std::bad_alloc&) {
        throw ValueError(printable(path) + ": not enough memory to load it (set a smaller LoadOptions::frames range, or "
                                           "check the memory limit)");
    } catch (const std::exception&) {
        throw IoError(printable(path) + ": cannot read it as " + std::string(toString(kind)) +
                      " (corrupt, truncated or unsupported file)");
    }
    throw ValueError(printable(path) + ": unknown source kind");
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
