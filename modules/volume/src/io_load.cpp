// loadCube: every input kind through its loader (OpenCV, VTK, OpenEXR, OpenVDB), and the
// files an input reads (inputFiles). Kept apart from io.cpp's detectSource so that the light
// `cubist info` of a .vdb links no loader.
#include "detail/loaders.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace cubist::volume {

static std::string lower(std::string s)
{
    std::transform(s.begin(), s.end(), s.begin(), ::tolower);
    return s;
}

namespace {

/// Formats cubist knows and does not read: the refusal names them.
const char* knownUnsupported(const std::string& ext)
{
    static const std::vector<std::pair<std::string, const char*>> m = {
        {".vtu", "a VTK XML unstructured grid (.vtu)"},   {".vtp", "VTK XML polygonal data (.vtp)"},
        {".vtm", "a VTK XML multiblock set (.vtm)"},      {".vthb", "a VTK XML hierarchical box set (.vthb)"},
        {".pvti", "a VTK parallel image (.pvti)"},        {".pvtr", "a VTK parallel rectilinear grid (.pvtr)"},
        {".pvts", "a VTK parallel structured grid (.pvts)"}, {".pvtu", "a VTK parallel unstructured grid (.pvtu)"},
        {".pvtp", "VTK parallel polygonal data (.pvtp)"}, {".stl", "an STL surface mesh (.stl)"},
        {".ply", "a PLY mesh (.ply)"},                    {".obj", "an OBJ mesh (.obj)"},
        {".dcm", "a DICOM file (.dcm)"},                  {".nii", "a NIfTI image (.nii)"},
        {".gz", "a gzip-compressed file (.gz)"},          {".h5", "an HDF5 file (.h5)"},
        {".hdf5", "an HDF5 file (.hdf5)"},                {".nc", "a netCDF file (.nc)"},
        {".cbs", "a cubist solids file (.cbs: give it to render --solids)"},
        {".json", "a JSON file (.json)"}};
    for (const auto& [e, what] : m)
        if (e == ext) return what;
    return nullptr;
}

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
    if (detectSource(input) == SourceKind::Plot3d && !detail::plot3dSolutionName(input)) {
        const std::string q = plot3dSolutionFor(input);
        if (!q.empty()) return {input, q};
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
        static const char* what[] = {"video", "image", "EXR image", ".vdb", "volume", "raw data",
                                     "SLC volume", "VTK grid", "PLOT3D grid", "input"};
        requireRegularFile(path, what[int(kind)]);
    }
    const std::string file = printable(path);
    if (kind == SourceKind::Unknown) {
        std::string ext = fs::path(path).extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
        const char* known = knownUnsupported(ext);
        throw ValueError(file + ": " +
                         (known ? std::string(known) + " is not an input cubist reads"
                          : ext.empty() ? std::string("no extension names its format")
                                        : "extension '" + printable(ext) + "' names no input format") +
                         " (cubist reads " + supportedFormats() + ")");
    }
    const bool grid = kind == SourceKind::VtkGrid || kind == SourceKind::Plot3d;
    const std::string kindName = toString(kind);
    const std::string isA = kind == SourceKind::Video ? std::string("a video")
                            : std::string(std::strchr("AEIOUSaeiou", kindName[0]) ? "an " : "a ") + kindName + " input";
    if (opts.resample != std::array<int, 3>{0, 0, 0} && !grid)
        throw ValueError(file + ": LoadOptions::resample " + std::to_string(opts.resample[0]) + "x" +
                         std::to_string(opts.resample[1]) + "x" + std::to_string(opts.resample[2]) +
                         " applies to rectilinear and structured grids and PLOT3D; this is " + isA +
                         ", read at its own samples");
    if (opts.chunkFrames != 0 && kind != SourceKind::Video && !sequence)
        throw ValueError(file + ": LoadOptions::chunkFrames " + std::to_string(opts.chunkFrames) +
                         " streams videos and image or EXR sequences; this is " + isA + ", read whole");
    if (!opts.plot3dQ.empty() && kind != SourceKind::Plot3d)
        throw ValueError(file + ": LoadOptions::plot3dQ " + printable(opts.plot3dQ) +
                         " applies to PLOT3D grids; this is " + isA);
    try {
        switch (kind) {
        case SourceKind::Video: return detail::loadVideo(path, opts);
        case SourceKind::ImageSequence: return detail::loadImageSequence(path, opts);
        case SourceKind::ExrSequence: return detail::loadExrSequence(path, opts);
        case SourceKind::Vdb: return detail::loadVdb(path, opts);
        case SourceKind::VtkImage: return detail::loadVtkImage(path, opts);
        case SourceKind::Raw: return detail::loadRaw(path, opts);
        case SourceKind::Slc: return detail::loadSlc(path, opts);
        case SourceKind::VtkGrid: return detail::loadVtkGrid(path, opts);
        case SourceKind::Plot3d: return detail::loadPlot3d(path, opts);
        case SourceKind::Unknown: break;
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

} // namespace cubist::volume
