// Headerless raw volumes with a layout given by the user.
#include "detail/loaders.h"

#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/vdb.h>

#include <cstring>
#include <filesystem>
#include <fstream>

namespace cubist::volume::detail {
namespace {

struct RawType {
    int bytes = 0;
    char kind = 0; // 'u', 'i', 'f'
    bool big = false;
};

RawType parseRawType(const std::string& t, const std::string& path)
{
    std::string s = t;
    RawType r;
    if (s.size() > 2 && (s.compare(s.size() - 2, 2, "le") == 0 || s.compare(s.size() - 2, 2, "be") == 0)) {
        r.big = s.compare(s.size() - 2, 2, "be") == 0;
        s = s.substr(0, s.size() - 2);
    }
    if (s == "uint8") r = {1, 'u', r.big};
    else if (s == "int8") r = {1, 'i', r.big};
    else if (s == "uint16") r = {2, 'u', r.big};
    else if (s == "int16") r = {2, 'i', r.big};
    else if (s == "uint32") r = {4, 'u', r.big};
    else if (s == "int32") r = {4, 'i', r.big};
    else if (s == "float32" || s == "float") r = {4, 'f', r.big};
    else if (s == "float64" || s == "double") r = {8, 'f', r.big};
    else
        throw ValueError(path + ": RawLayout::type '" + t +
                         "' is not one of uint8 int8 uint16 int16 uint32 int32 float32 float64 "
                         "(with an optional le/be suffix)");
    return r;
}

double decode(const unsigned char* p, const RawType& t)
{
    unsigned char b[8];
    std::memcpy(b, p, t.bytes);
    if (t.big) std::reverse(b, b + t.bytes); // this machine is little-endian
    switch (t.kind) {
    case 'u':
        if (t.bytes == 1) return b[0];
        if (t.bytes == 2) { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
        { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
    case 'i':
        if (t.bytes == 1) return std::int8_t(b[0]);
        if (t.bytes == 2) { std::int16_t v; std::memcpy(&v, b, 2); return v; }
        { std::int32_t v; std::memcpy(&v, b, 4); return v; }
    default:
        if (t.bytes == 4) { float v; std::memcpy(&v, b, 4); return v; }
        { double v; std::memcpy(&v, b, 8); return v; }
    }
}

} // namespace

Cube loadRaw(const std::string& path, const LoadOptions& opts)
{
    initOpenVdb();
    if (!opts.raw) throw ValueError(printable(path) + ": raw input needs LoadOptions::raw");
    const RawLayout& L = *opts.raw;
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(printable(path) + ": no such file");
    requireRegularFile(path, "raw data");
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    if (ec) throw IoError(printable(path) + ": cannot read its size (" + ec.message() + ")");
    checkRawLayout(L, size, path);
    const RawType t = parseRawType(L.type, path);
    const auto [z0, z1] = selectFrames(opts.frames, L.shape[2], path);
    checkMemory(double(L.shape[0]) * L.shape[1] * double(z1 - z0 + 1) * 4.0 +
                    double(L.shape[0]) * L.shape[1] * (t.bytes + 4 + 8 * 4),
                printable(path) + ": a " + std::to_string(L.shape[0]) + "x" + std::to_string(L.shape[1]) + "x" +
                    std::to_string(z1 - z0 + 1) + " cube");
    std::ifstream in(path, std::ios::binary);
    const std::size_t slice = std::size_t(L.shape[0]) * L.shape[1];
    in.seekg(std::streamoff(L.headerBytes + std::int64_t(z0) * slice * t.bytes));
    std::vector<unsigned char> bytes(slice * t.bytes);
    std::vector<float> vals(slice);
    SlabBuilder b(L.shape[0], L.shape[1], 1, L.name, path);
    for (int z = z0; z <= z1; ++z) {
        in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size()));
        if (!in) throw IoError(printable(path) + ": read failed at slice " + std::to_string(z));
        for (std::size_t i = 0; i < slice; ++i) vals[i] = float(decode(&bytes[i * t.bytes], t));
        b.addSlice(vals.data());
        reportProgress(opts.progress, z - z0 + 1, z1 - z0 + 1);
    }
    Cube cube;
    auto& info = cube.info;
    info.kind = "volume";
    info.width = L.shape[0];
    info.height = L.shape[1];
    info.depth = z1 - z0 + 1;
    info.firstFrame = z0;
    info.sourceFrames = L.shape[2];
    info.source = path;
    for (int a = 0; a < 3; ++a) {
        const double s = opts.spacing[a];
        if (s < 0) throw ValueError(path + ": LoadOptions::spacing must be positive");
        info.spacing[a] = s > 0 ? s : 1.0;
    }
    info.origin.z = z0 * info.spacing.z;
    auto g = b.finish();
    g->setTransform(cubeTransform(info));
    setGrid(cube, g);
    return cube;
}

} // namespace cubist::volume::detail
