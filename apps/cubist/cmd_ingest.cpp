#include "commands.h"

#include <cubist/pipeline/sweep.h>

#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/core/progress.h>
#include <cubist/volume/io.h>
#include <cubist/volume/precheck.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>

namespace cubist::app {

namespace {
/// ingest's default for --chunk-frames: a video whose float RGB cube (the frames and scale
/// asked for, as its container's header counts them) exceeds CUBIST_CHUNK_ABOVE (default
/// 2 GiB) is written chunked, with chunks of at most 256 MiB (8 to 64 frames), so that ingest
/// and every command after it holds a chunk, not the cube; anything else as one file. Says so
/// in a note.
int defaultChunkFrames(const std::string& input, volume::SourceKind kind, const std::string& ext, const std::string& sweep,
                       const volume::LoadOptions& o)
{
    if (kind != volume::SourceKind::Video || ext != ".vdb" || sweep != "z") return 0;
    std::uint64_t above = std::uint64_t(2) << 30;
    if (const char* e = std::getenv("CUBIST_CHUNK_ABOVE"); e && *e) above = parseMemorySize(e, "CUBIST_CHUNK_ABOVE");
    volume::Cube head;
    try {
        head = volume::readVideoHeader(input);
    } catch (const Error&) {
        return 0; // loading it says what is wrong
    }
    const int n = head.info.depth;
    const int first = std::clamp(o.frames.first, 0, std::max(0, n - 1));
    const int last = o.frames.last < 0 ? n - 1 : std::min(o.frames.last, n - 1);
    const double frame = std::round(head.info.width * o.scale) * std::round(head.info.height * o.scale) * 12.0;
    const double bytes = frame * std::max(0, last - first + 1);
    if (!(frame > 0) || bytes <= double(above)) return 0;
    const int k = std::clamp(int(double(256 << 20) / frame) / 8 * 8, 8, 64);
    std::cerr << "cubist: note: " << printable(input) << ": " << formatBytes(bytes)
              << " as float RGB, over CUBIST_CHUNK_ABOVE's " << formatBytes(double(above)) << ": written chunked, " << k
              << " frames a file, so that memory holds a chunk, not the cube (--chunk-frames 0: one file)\n";
    return k;
}
} // namespace

void addIngest(CLI::App& app)
{
    auto* c = app.add_subcommand("ingest", "Turn a video, image/EXR sequence or volume into a .vdb (or .vti) cube");
    struct Args {
        std::string input, output, frames, rawShape, rawType, rawName = "value", spacing,
            compression = "blosc", rawHeader, resample, q, sweep = "z";
        int chunkFrames = -1; ///< -1: chosen (a long video is chunked), 0: one file
        std::vector<std::string> fields;
        double scale = 1, fps = 0;
        bool half = false, noAlpha = false;
    };
    auto a = std::make_shared<Args>();
    c->add_option("input", a->input, "video, image or EXR sequence (folder or frame.%04d.png), .vdb, .vti, .vtk, .mha/.mhd, .nrrd, .slc, .vtr, .vts, PLOT3D grid (.xyz, NAMExyz.bin), or raw")->required();
    c->add_option("-o,--output", a->output, "output cube: .vdb (OpenVDB) or .vti (ParaView)")->required();
    c->add_option("--frames", a->frames, "source frames (or z slices) A:B to load, inclusive");
    c->add_option("--scale", a->scale, "spatial scale of video frames, in (0, 4]");
    auto* fpsOpt = c->add_option("--fps", a->fps, "frame rate (image sequences default to 24)");
    c->add_option("--field", a->fields, "volumes: arrays or grids to load (default: all)");
    c->add_option("--raw-shape", a->rawShape, "raw input: NXxNYxNZ samples");
    c->add_option("--raw-type", a->rawType, "raw input: uint8 int8 uint16 int16 uint32 int32 float32 float64 [le|be]");
    c->add_option("--raw-name", a->rawName, "raw input: field name");
    c->add_option("--raw-header", a->rawHeader, "raw input: bytes to skip");
    c->add_option("--spacing", a->spacing, "raw input: voxel spacing sx,sy,sz");
    c->add_option("--compression", a->compression, "vdb compression: none, zip, blosc");
    c->add_flag("--half", a->half, "store floats as 16-bit half in the .vdb");
    c->add_flag("--no-alpha", a->noAlpha, "do not keep an alpha channel from RGBA sources");
    c->add_option("--resample", a->resample, "grids (.vtr .vts, legacy .vtk grids, PLOT3D): image points WxHxD to resample onto (default: the grid's point counts)");
    c->add_option("--sweep", a->sweep, "volumes: the axis (x, y or z) that becomes the cube's depth, swept like a video's t "
                                       "(the index axes turned cyclically: x gives (y, z, x)); default z");
    auto* chunkOpt = c->add_option("--chunk-frames", a->chunkFrames, "write a chunked .vdb for long cubes: an index OUTPUT beside OUTPUT.chunks-TOKEN/, "
                                                    "K frames a file (a multiple of 8; 64 is a good size); videos and image or EXR "
                                                    "sequences are streamed, one chunk held at a time; 0: one file. Default: a video "
                                                    "whose float cube would exceed 2 GiB (CUBIST_CHUNK_ABOVE) is chunked, one file otherwise");
    c->add_option("--q", a->q, "PLOT3D: the solution (q) file (default: the one beside the grid by name, NAMExyz.bin -> NAMEq.bin)");
    c->callback([a, fpsOpt, chunkOpt] {
        checkFps(*fpsOpt, a->fps);
        volume::LoadOptions o;
        if (!a->frames.empty()) o.frames = parseFrameRange(a->frames, "--frames");
        o.scale = a->scale;
        o.fps = a->fps;
        o.fields = a->fields;
        o.keepAlpha = !a->noAlpha;
        if (!a->resample.empty()) {
            const auto parts = split(a->resample, 'x');
            if (parts.size() != 3)
                throw ValueError("--resample " + printable(a->resample) + ": expected WxHxD (three sizes)");
            for (int i = 0; i < 3; ++i)
                o.resample[std::size_t(i)] = int(parseInteger(parts[std::size_t(i)], "--resample " + printable(a->resample) +
                                                 ": size", 1, volume::kMaxVolumeSide));
        }
        o.plot3dQ = a->q;
        std::vector<std::string> notes;
        o.note = [&notes](const std::string& n) { notes.push_back(n); };
        if (!a->rawShape.empty() || !a->rawType.empty()) {
            volume::RawLayout L;
            const auto parts = split(a->rawShape, 'x');
            if (parts.size() != 3)
                throw ValueError("--raw-shape " + printable(a->rawShape) + ": expected NXxNYxNZ (three sizes)");
            for (int i = 0; i < 3; ++i)
                L.shape[i] = int(parseInteger(parts[i], "--raw-shape " + printable(a->rawShape) + ": size", 1,
                                              volume::kMaxVolumeSide));
            L.type = a->rawType;
            L.name = a->rawName;
            if (!a->rawHeader.empty())
                L.headerBytes = parseInteger(a->rawHeader, "--raw-header", 0, std::numeric_limits<std::int64_t>::max());
            o.raw = L;
            if (!a->spacing.empty()) o.spacing = parseVec3(a->spacing, "--spacing");
        }
        const std::string ext = std::filesystem::path(a->output).extension().string();
        if (ext != ".vdb" && ext != ".vti")
            throw ValueError(a->output + ": output must end in .vdb or .vti");
        InputSet inputs; // every file the input reads (a sequence's frames, a header's data file)
        inputs.add(volume::inputFiles(a->input));
        if (!a->q.empty()) inputs.add({a->q});
        inputs.check(a->output);
        volume::VdbWriteOptions w;
        w.half = a->half;
        if (a->compression == "none") w.compression = volume::VdbCompression::None;
        else if (a->compression == "zip") w.compression = volume::VdbCompression::Zip;
        else if (a->compression == "blosc") w.compression = volume::VdbCompression::Blosc;
        else throw ValueError("--compression " + a->compression + ": expected none, zip or blosc");
        ProgressBar bar("ingest " + a->input);
        o.progress = bar.fn();
        const pipeline::SweepAxis sweep = pipeline::parseSweepAxis(a->sweep, "--sweep");
        const volume::SourceKind kind = volume::detectSource(a->input, o.raw.has_value());
        if (chunkOpt->count() > 0 && a->chunkFrames < 0)
            throw ValueError("--chunk-frames " + std::to_string(a->chunkFrames) + ": expected 0 (one file) or a multiple of 8 (8, 16, ... 64)");
        if (a->chunkFrames < 0) a->chunkFrames = defaultChunkFrames(a->input, kind, ext, a->sweep, o);
        if (a->chunkFrames != 0) {
            if (ext != ".vdb") throw ValueError("--chunk-frames " + std::to_string(a->chunkFrames) + ": writes a chunked .vdb, not " + ext);
            if (a->chunkFrames < 8 || a->chunkFrames % 8 != 0)
                throw ValueError("--chunk-frames " + std::to_string(a->chunkFrames) + ": expected a multiple of 8 (8, 16, ... 64)");
        }
        const bool stream = a->chunkFrames != 0 && (kind == volume::SourceKind::Video || kind == volume::SourceKind::ImageSequence ||
                                                    kind == volume::SourceKind::ExrSequence);
        volume::Cube cube;
        std::unique_ptr<volume::ChunkedVdbWriter> writer;
        if (stream) {
            if (a->sweep != "z")
                throw ValueError("--sweep " + a->sweep + ": a video or image sequence is swept along t (z) alone when streamed with --chunk-frames");
            std::vector<std::string> ins = volume::inputFiles(a->input);
            writer = std::make_unique<volume::ChunkedVdbWriter>(a->output, a->chunkFrames, w, ins);
            o.chunkFrames = a->chunkFrames;
            o.chunkSink = [&writer](const volume::Cube& chunk) { writer->add(chunk); };
            cube = volume::loadCube(a->input, o);
        } else {
            cube = pipeline::sweepCube(volume::loadCube(a->input, o), sweep);
        }
        bar.finish();
        for (const auto& n : notes) std::cerr << "cubist: note: " << inCliWords(n) << "\n";
        if (writer) {
            writer->finish(cube.info);
        } else if (ext == ".vdb" && a->chunkFrames != 0) {
            volume::saveChunkedVdb(cube, a->output, a->chunkFrames, w);
        } else if (ext == ".vdb") {
            volume::saveVdb(cube, a->output, w);
        } else {
            ProgressBar wbar("write " + a->output);
            volume::saveVti(cube, a->output, wbar.fn());
        }
        const auto& i = cube.info;
        std::cout << "wrote " << a->output << ": " << i.kind << " " << i.width << "x" << i.height
                  << "x" << i.depth;
        if (a->chunkFrames != 0) std::cout << " in chunks of " << a->chunkFrames << " frames";
        if (i.kind == "video") std::cout << ", " << i.fps << " fps";
        std::cout << ", fields";
        for (const auto& n : cube.fieldNames()) std::cout << " " << n;
        std::cout << "\n";
    });
}

} // namespace cubist::app
