// .vdb files: reading whole, clipped to a window (bounded memory), header-only; writing.
#include "detail/loaders.h"
#include "detail/quiet.h"

#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/vdb.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <sys/stat.h>
#include <unistd.h>

namespace cubist::volume {
namespace {

bool supported(const openvdb::GridBase& g)
{
    return g.isType<openvdb::FloatGrid>() || g.isType<openvdb::Vec3fGrid>();
}

openvdb::CoordBBox fileBBox(const openvdb::GridBase& g)
{
    auto lo = g.getMetadata<openvdb::Vec3IMetadata>("file_bbox_min");
    auto hi = g.getMetadata<openvdb::Vec3IMetadata>("file_bbox_max");
    if (!lo || !hi) return openvdb::CoordBBox();
    return openvdb::CoordBBox(openvdb::Coord(lo->value()), openvdb::Coord(hi->value()));
}

/// The cube's info from file metadata (cubist files) or from the grids' bounding boxes,
/// checked against both: a width the grids do not fill or a grid past the declared size is an
/// error, not a cube that runs away.
CubeInfo infoFor(const openvdb::MetaMap& fileMeta, const openvdb::GridPtrVec& grids,
                 const std::string& path, openvdb::Coord& shift)
{
    shift = openvdb::Coord(0);
    const std::string file = printable(path);
    CubeInfo info;
    if (fileMeta.getMetadata<openvdb::Int32Metadata>("cubist_version")) {
        info = readInfoMetadata(fileMeta, path);
        const std::string dims = std::to_string(info.width) + "x" + std::to_string(info.height) + "x" +
                                 std::to_string(info.depth);
        for (const auto& g : grids) {
            const auto b = fileBBox(*g);
            if (b.empty()) continue;
            const auto lo = b.min(), hi = b.max();
            if (lo.x() < 0 || lo.y() < 0 || lo.z() < 0 || hi.x() >= info.width || hi.y() >= info.height ||
                hi.z() >= info.depth)
                throw ValueError(file + ": metadata says " + dims + " voxels but grid '" +
                                 printable(g->getName()) + "' has voxels from (" + std::to_string(lo.x()) + ", " +
                                 std::to_string(lo.y()) + ", " + std::to_string(lo.z()) + ") to (" +
                                 std::to_string(hi.x()) + ", " + std::to_string(hi.y()) + ", " +
                                 std::to_string(hi.z()) + ") (corrupt or edited file)");
        }
    } else {
        openvdb::CoordBBox box;
        for (const auto& g : grids) {
            const auto b = fileBBox(*g);
            if (!b.empty()) box.expand(b);
        }
        if (box.empty()) throw ValueError(file + ": every grid is empty (no active voxels)");
        shift = box.min();
        const auto d = box.dim();
        for (int a = 0; a < 3; ++a)
            if (d[a] < 1 || std::int64_t(d[a]) > kMaxVolumeSide)
                throw ValueError(file + ": its grids span " + std::to_string(d.x()) + "x" + std::to_string(d.y()) +
                                 "x" + std::to_string(d.z()) + " voxels (expected each side 1 to " +
                                 std::to_string(kMaxVolumeSide) + ")");
        info.kind = "volume";
        info.width = d.x();
        info.height = d.y();
        info.depth = info.sourceFrames = d.z();
    }
    info.source = path;
    const auto& xf = grids.front()->transform();
    const auto vs = xf.voxelSize();
    info.spacing = {vs.x(), vs.y(), vs.z()};
    const auto o = xf.indexToWorld(openvdb::Vec3d(shift.x(), shift.y(), shift.z()));
    info.origin = {o.x(), o.y(), o.z()};
    for (int a = 0; a < 3; ++a)
        if (!std::isfinite(info.spacing[a]) || !(info.spacing[a] > 0) || !std::isfinite(info.origin[a]))
            throw ValueError(file + ": grid transform has spacing " + std::to_string(info.spacing[a]) +
                             " or origin " + std::to_string(info.origin[a]) + " (expected finite, positive spacing)");
    return info;
}

/// The .vdb's structure walked before OpenVDB reads it (see checkVdbHeader): a truncated file
/// or an inflated count is an error here instead of gigabytes allocated inside OpenVDB.
void precheckVdb(const std::string& path)
{
    requireRegularFile(path, ".vdb");
    const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) throw IoError(printable(path) + ": cannot open (" + std::strerror(errno) + ")");
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode))
        throw IoError(printable(path) + ": not a regular file (expected a .vdb file)");
    const VdbReadFn read = [fd](std::uint64_t off, unsigned char* buf, std::size_t len) -> std::size_t {
        std::size_t got = 0;
        while (got < len) {
            const ssize_t n = ::pread(fd, buf + got, len - got, off_t(off + got));
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) break;
            got += std::size_t(n);
        }
        return got;
    };
    try {
        checkVdbHeader(read, std::uint64_t(st.st_size), path);
    } catch (const Error& e) {
        // "PATH: what" becomes "PATH: cannot read .vdb (what)"
        std::string what = e.what();
        const std::string prefix = printable(path) + ": ";
        if (what.compare(0, prefix.size(), prefix) == 0) what = what.substr(prefix.size());
        throw IoError(prefix + "cannot read .vdb (" + what + ")");
    }
}

/// An OpenVDB exception in cubist's words (its own text names classes and internals).
[[noreturn]] void rethrowVdb(const std::string& path, const std::exception& e, const char* what)
{
    if (dynamic_cast<const std::bad_alloc*>(&e))
        throw ValueError(printable(path) + ": not enough memory to read " + what);
    if (dynamic_cast<const openvdb::LookupError*>(&e) || dynamic_cast<const openvdb::KeyError*>(&e))
        throw IoError(printable(path) + ": cannot read " + what +
                      " (a grid, metadata or transform type this build does not know, or a corrupt file)");
    throw IoError(printable(path) + ": cannot read " + what + " (corrupt or truncated file)");
}

/// Bytes the chosen grids take once loaded: what the file records (file_mem_bytes), else
/// its active voxels, else the whole box; scaled by the share of the box a window keeps.
double estimateBytes(const openvdb::GridPtrVec& grids, const CubeInfo& info, double share)
{
    double total = 0;
    const double box = double(info.width) * info.height * info.depth;
    for (const auto& g : grids) {
        const double comps = g->isType<openvdb::Vec3fGrid>() ? 3 : 1;
        double bytes = box * comps * 4;
        if (auto m = g->getMetadata<openvdb::Int64Metadata>("file_mem_bytes"); m && m->value() > 0)
            bytes = double(m->value());
        else if (auto v = g->getMetadata<openvdb::Int64Metadata>("file_voxel_count"); v && v->value() > 0)
            bytes = double(v->value()) * comps * 4 * 1.1;
        total += bytes * share;
    }
    return total;
}

/// The grids to load: the named ones (each must exist and be float or vec3), or every float
/// and vec3 grid when none is named. Throws ValueError naming the file.
openvdb::GridPtrVec chooseGrids(const openvdb::GridPtrVec& metas, const std::vector<std::string>& fields,
                                const std::string& path)
{
    openvdb::GridPtrVec chosen;
    if (fields.empty()) {
        for (auto& g : metas)
            if (supported(*g)) chosen.push_back(g);
        if (chosen.empty()) throw ValueError(printable(path) + ": holds no float or vec3 grid (expected at least one)");
        return chosen;
    }
    for (const auto& name : fields) {
        openvdb::GridBase::Ptr found;
        std::string names;
        for (auto& g : metas) {
            names += (names.empty() ? "" : ", ") + g->getName();
            if (g->getName() == name) found = g;
        }
        if (!found)
            throw ValueError(printable(path) + ": no grid named '" + printable(name) + "' (grids: " + printable(names) + ")");
        if (!supported(*found))
            throw ValueError(printable(path) + ": grid '" + printable(name) + "' has type " + printable(found->valueType()) +
                             ", expected float or vec3s");
        chosen.push_back(found);
    }
    return chosen;
}

/// One .vdb read as loadVdb does; `chunkFirst` >= 0: the file must be the chunk of an index
/// holding `chunkFrames` frames from chunkFirst on (never itself an index).
Cube loadVdbFile(const std::string& path, const LoadOptions& opts, int chunkFirst, int chunkFrames = 0);

/// A chunked index's layout from its metadata, checked: K frames a chunk, N chunks (the count
/// its depth needs), the folder beside it.
struct ChunkLayout {
    std::int64_t K = 0, N = 0;
    std::string dir;
};
ChunkLayout chunkLayout(const std::string& path, const openvdb::MetaMap& meta, const CubeInfo& info)
{
    const std::string file = printable(path);
    const auto kM = meta.getMetadata<openvdb::Int32Metadata>("cubist_chunk_frames");
    const auto nM = meta.getMetadata<openvdb::Int32Metadata>("cubist_chunk_count");
    const auto dM = meta.getMetadata<openvdb::StringMetadata>("cubist_chunk_dir");
    if (!kM || !nM || !dM)
        throw ValueError(file + ": chunked index without cubist_chunk_frames, cubist_chunk_count and cubist_chunk_dir "
                                "(corrupt or edited file)");
    ChunkLayout l{kM->value(), nM->value(), dM->value()};
    if (l.K < 8 || l.K % 8 != 0 || l.K > kMaxVolumeSide)
        throw ValueError(file + ": chunk frames " + std::to_string(l.K) + " (expected a multiple of 8 from 8 to " +
                         std::to_string(kMaxVolumeSide) + ")");
    const std::int64_t need = (std::int64_t(info.depth) + l.K - 1) / l.K;
    if (l.N != need)
        throw ValueError(file + ": names " + std::to_string(l.N) + " chunks of " + std::to_string(l.K) + " frames for " +
                         std::to_string(info.depth) + " frames (expected " + std::to_string(need) + ")");
    if (l.dir.empty() || l.dir == "." || l.dir == ".." || l.dir.find('/') != std::string::npos ||
        l.dir.find(".chunks-") == std::string::npos)
        throw ValueError(file + ": chunk folder '" + printable(l.dir) + "' (expected NAME.chunks-TOKEN beside the index)");
    return l;
}

/// The file of chunk `c`; IoError when it is missing.
std::string chunkFile(const std::string& path, const ChunkLayout& l, std::int64_t c)
{
    namespace fs = std::filesystem;
    char name[32];
    std::snprintf(name, sizeof name, "chunk_%06lld.vdb", static_cast<long long>(c * l.K));
    const fs::path cp = fs::path(path).parent_path() / l.dir / name;
    std::error_code ec;
    if (!fs::exists(cp, ec))
        throw IoError(printable(path) + ": chunk file " + printable(cp.string()) + " is missing (the index names " +
                      std::to_string(l.N) + " chunks of " + std::to_string(l.K) + " frames)");
    return cp.string();
}

/// A chunk read (or its header: `part`'s grids may be empty) against its index: the same
/// cube (size, first frame) and the index's fields, of the same types; its length (a chunk
/// written while its cube streamed in counts the frames up to its own last one, a field
/// cache's chunk the whole cube's) covers the frames [first, first + K) the index gives it
/// and no frame past the index's last.
void checkChunk(const Cube& part, const std::string& chunk, const CubeInfo& info, const std::string& path,
                const openvdb::GridPtrVec& chosen, std::int64_t first, std::int64_t K)
{
    const std::string shown = printable(chunk), file = printable(path);
    const CubeInfo& pi = part.info;
    const std::int64_t last = std::min<std::int64_t>(info.depth, first + K) - 1;
    if (pi.width != info.width || pi.height != info.height || pi.firstFrame != info.firstFrame || pi.depth <= last ||
        pi.depth > info.depth)
        throw ValueError(shown + ": a chunk of " + std::to_string(pi.width) + "x" + std::to_string(pi.height) +
                         " frames from source frame " + std::to_string(pi.firstFrame) + " in a cube of " +
                         std::to_string(pi.depth) + " frames, but its index " + file + " is " + std::to_string(info.width) +
                         "x" + std::to_string(info.height) + " from source frame " + std::to_string(info.firstFrame) +
                         ", " + std::to_string(info.depth) + " frames, this chunk its frames " + std::to_string(first) +
                         " to " + std::to_string(last) + " (a chunk of another cube)");
    for (const auto& want : chosen) {
        openvdb::GridBase::Ptr g;
        for (const auto& h : part.grids()->grids)
            if (h->getName() == want->getName()) g = h;
        if (!g || g->type() != want->type())
            throw ValueError(shown + ": field '" + printable(want->getName()) + "' is " +
                             (g ? printable(g->valueType()) : "missing") + ", its index " + file + " says " +
                             printable(want->valueType()));
    }
}

/// What a grid of `g`'s type takes beyond its leaves when it holds one leaf (root and internal
/// nodes): each chunk's memUsage counts it once, the merged grid once in all.
double treeOverhead(const openvdb::GridBase& g)
{
    if (g.isType<openvdb::FloatGrid>()) {
        static const double o = [] {
            openvdb::FloatTree t;
            t.setValue(openvdb::Coord(0), 1.f);
            return double(t.memUsage()) - double(sizeof(openvdb::FloatTree::LeafNodeType));
        }();
        return o;
    }
    static const double o = [] {
        openvdb::Vec3fTree t;
        t.setValue(openvdb::Coord(0), openvdb::Vec3f(1.f));
        return double(t.memUsage()) - double(sizeof(openvdb::Vec3fTree::LeafNodeType));
    }();
    return o;
}

/// A chunked index (io.h: ChunkedVdbWriter): the chunks that the frames and window meet, each
/// read clipped by the one-file reader and checked against the index, merged into one grid a
/// field.
Cube loadChunks(const std::string& path, const openvdb::MetaMap& meta, const CubeInfo& info,
                const openvdb::GridPtrVec& chosen, const LoadOptions& opts)
{
    const ChunkLayout layout = chunkLayout(path, meta, info);
    const std::int64_t K = layout.K;
    const auto [z0, z1] = detail::selectFrames(opts.frames, info.depth, path);
    std::array<int, 3> lo{0, 0, z0}, hi{info.width - 1, info.height - 1, z1};
    if (opts.window)
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::max(lo[a], opts.window->min[a]);
            hi[a] = std::min(hi[a], opts.window->max[a]);
        }
    const bool any = lo[0] <= hi[0] && lo[1] <= hi[1] && lo[2] <= hi[2];
    // The memory budget for what is merged, as the one-file reader checks it: before any chunk
    // is read, from what the index records of its fields (each chunk's own check below covers
    // only that chunk); then the chunks' real sizes as they are merged, should the index lie.
    const std::string dims = any ? std::to_string(hi[0] - lo[0] + 1) + "x" + std::to_string(hi[1] - lo[1] + 1) + "x" +
                                       std::to_string(hi[2] - lo[2] + 1)
                                 : std::string("0x0x0");
    // (The index's file_mem_bytes sum its chunks' memUsage, each with its own upper nodes: one
    // set is counted for the merged grid.)
    const double box = double(info.width) * info.height * info.depth;
    const double kept = any ? double(hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1) : 0.0;
    double overhead = 0;
    for (const auto& g : chosen) overhead += treeOverhead(*g);
    const double share = box > 0 ? std::min(1.0, kept / box) : 1.0;
    checkMemory(std::max(0.0, estimateBytes(chosen, info, share) - double(layout.N - 1) * overhead * share),
                printable(path) + ": a " + dims + " cube");
    double merged = overhead;
    std::vector<std::string> names;
    for (const auto& g : chosen) names.push_back(g->getName());
    std::vector<openvdb::GridBase::Ptr> acc(chosen.size());
    for (std::int64_t c = any ? lo[2] / K : 0; any && c <= hi[2] / K; ++c) {
        const int first = int(c * K), last = int(std::min<std::int64_t>(info.depth - 1, c * K + K - 1));
        const std::string cp = chunkFile(path, layout, c);
        LoadOptions co;
        co.fields = names;
        co.window = VoxelBox{{lo[0], lo[1], std::max(lo[2], first)}, {hi[0], hi[1], std::min(hi[2], last)}};
        const Cube part = loadVdbFile(cp, co, first, int(K));
        checkChunk(part, cp, info, path, chosen, first, K);
        for (const auto& g : part.grids()->grids) merged += std::max(0.0, double(g->memUsage()) - treeOverhead(*g));
        checkMemory(merged, printable(path) + ": a " + dims + " cube (its chunks to frame " + std::to_string(last) + ")");
        for (std::size_t i = 0; i < names.size(); ++i) {
            auto g = findGrid(part, names[i]);
            if (!acc[i]) {
                acc[i] = g;
            } else if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(acc[i])) {
                f->tree().merge(openvdb::gridPtrCast<openvdb::FloatGrid>(g)->tree());
            } else if (auto v = openvdb::gridPtrCast<openvdb::Vec3fGrid>(acc[i])) {
                v->tree().merge(openvdb::gridPtrCast<openvdb::Vec3fGrid>(g)->tree());
            }
        }
    }
    Cube cube;
    cube.info = info;
    for (std::size_t i = 0; i < chosen.size(); ++i) {
        openvdb::GridBase::Ptr g = acc[i] ? acc[i] : chosen[i]->copyGridWithNewTree();
        for (const char* key : {"file_voxel_count", "file_mem_bytes", "file_bbox_min", "file_bbox_max"}) g->removeMeta(key);
        for (const char* key : {"value_min", "value_max"})
            if (auto m = chosen[i]->getMetadata<openvdb::DoubleMetadata>(key)) g->insertMeta(key, *m);
            else g->removeMeta(key);
        if (z0 != 0) g = detail::shiftGrid(*g, openvdb::Coord(0, 0, z0));
        setGrid(cube, g);
    }
    cube.info.firstFrame += z0;
    cube.info.depth = z1 - z0 + 1;
    return cube;
}

Cube loadVdbFile(const std::string& path, const LoadOptions& opts, int chunkFirst, int chunkFrames)
{
    using namespace detail; // selectFrames, shiftGrid, silenceVdbLogs
    initOpenVdb();
    silenceVdbLogs(); // OpenVDB's only: silenceLibraryLogs would link VTK and OpenCV
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(printable(path) + ": no such file");
    precheckVdb(path);
    Cube cube;
    try {
        openvdb::io::File file(path);
        // no delayed loading unless asked: a damaged file fails here, not later
        file.open(opts.delayLoad && opts.frames.all() && !opts.window);
        auto fileMeta = file.getMetadata();
        const openvdb::GridPtrVec chosen = chooseGrids(*file.readAllGridMetadata(), opts.fields, path);
        openvdb::Coord shift;
        cube.info = infoFor(*fileMeta, chosen, path, shift);
        const bool isIndex = bool(fileMeta->getMetadata<openvdb::StringMetadata>("cubist_chunk_dir"));
        if (chunkFirst >= 0) {
            const auto f = fileMeta->getMetadata<openvdb::Int32Metadata>("cubist_chunk_first");
            if (isIndex || !f || f->value() != chunkFirst)
                throw ValueError(printable(path) + ": holds " +
                                 (isIndex ? std::string("a chunked index")
                                          : f ? "the chunk from frame " + std::to_string(f->value()) : std::string("no chunk")) +
                                 " (expected the chunk from frame " + std::to_string(chunkFirst) + ")");
            // a chunk of other frames a chunk than its index says: frames it lacks would read as
            // background, frames it has beyond them would be dropped
            const auto k = fileMeta->getMetadata<openvdb::Int32Metadata>("cubist_chunk_frames");
            if (chunkFrames > 0 && (!k || k->value() != chunkFrames))
                throw ValueError(printable(path) + ": a chunk of " + (k ? std::to_string(k->value()) : std::string("unstated")) +
                                 " frames, but its index says " + std::to_string(chunkFrames) + " frames a chunk");
        }
        if (isIndex) {
            file.close();
            return loadChunks(path, *fileMeta, cube.info, chosen, opts);
        }
        const auto [z0, z1] = selectFrames(opts.frames, cube.info.depth, path);
        openvdb::CoordBBox clip(openvdb::Coord(0, 0, z0) + shift,
                                openvdb::Coord(cube.info.width - 1, cube.info.height - 1, z1) + shift);
        if (opts.window) {
            const auto& w = *opts.window;
            clip.intersect(openvdb::CoordBBox(openvdb::Coord(w.min[0], w.min[1], w.min[2]) + shift,
                                              openvdb::Coord(w.max[0], w.max[1], w.max[2]) + shift));
        }
        const double box = double(cube.info.width) * cube.info.height * cube.info.depth;
        const double kept = clip.empty() ? 0.0 : double(clip.volume());
        const auto cd = clip.empty() ? openvdb::Coord(0) : clip.dim();
        checkMemory(estimateBytes(chosen, cube.info, box > 0 ? std::min(1.0, kept / box) : 1.0),
                    printable(path) + ": a " + std::to_string(cd.x()) + "x" + std::to_string(cd.y()) + "x" +
                        std::to_string(cd.z()) + " cube");
        const bool partial = opts.window || !opts.frames.all();
        for (auto& meta : chosen) {
            openvdb::GridBase::Ptr g;
            if (partial) {
                // readGrid clips to a world box that it floors back to voxels
                // (worldToIndexNodeCentered): a point inside each bound's voxel floors to it.
                // The box keeps half a voxel of thickness: OpenVDB 10 reads a box flat along
                // an axis (a one-frame window) unclipped, the whole grid, from t = 16 on.
                const auto& xf = meta->transform();
                openvdb::BBoxd wb;
                if (!clip.empty()) {
                    wb = xf.indexToWorld(openvdb::BBoxd(clip.min().asVec3d() + openvdb::Vec3d(0.25),
                                                        clip.max().asVec3d() + openvdb::Vec3d(0.75)));
                    g = file.readGrid(meta->getName(), wb);
                } else {
                    g = meta->copyGridWithNewTree();
                }
            } else {
                g = file.readGrid(meta->getName());
            }
            const openvdb::Coord s = shift + openvdb::Coord(0, 0, z0);
            if (s != openvdb::Coord(0)) g = detail::shiftGrid(*g, s);
            setGrid(cube, g);
        }
        file.close();
        cube.info.firstFrame += z0;
        cube.info.depth = z1 - z0 + 1;
    } catch (const cubist::Error&) {
        throw;
    } catch (const std::exception& e) {
        rethrowVdb(path, e, ".vdb");
    }
    if (!(opts.delayLoad && opts.frames.all() && !opts.window)) checkFinite(cube, path);
    return cube;
}

} // namespace

namespace detail {

Cube loadVdb(const std::string& path, const LoadOptions& opts) { return loadVdbFile(path, opts, -1); }

} // namespace detail

Cube readVdbHeader(const std::string& path)
{
    initOpenVdb();
    detail::silenceVdbLogs(); // OpenVDB's only: silenceLibraryLogs would link VTK and OpenCV
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(printable(path) + ": no such file");
    precheckVdb(path);
    Cube cube;
    try {
        openvdb::io::File file(path);
        file.open(false);
        const openvdb::GridPtrVec chosen = chooseGrids(*file.readAllGridMetadata(), {}, path);
        openvdb::Coord shift;
        cube.info = infoFor(*file.getMetadata(), chosen, path, shift);
        for (auto& g : chosen) setGrid(cube, g);
        file.close();
    } catch (const cubist::Error&) {
        throw;
    } catch (const std::exception& e) {
        rethrowVdb(path, e, ".vdb header");
    }
    return cube;
}

std::vector<Cube> readVdbChunkHeaders(const std::string& path)
{
    initOpenVdb();
    detail::silenceVdbLogs(); // OpenVDB's only
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(printable(path) + ": no such file");
    precheckVdb(path);
    std::shared_ptr<openvdb::MetaMap> meta;
    openvdb::GridPtrVec chosen;
    CubeInfo info;
    try {
        openvdb::io::File file(path);
        file.open(false);
        meta = file.getMetadata();
        chosen = chooseGrids(*file.readAllGridMetadata(), {}, path);
        openvdb::Coord shift;
        info = infoFor(*meta, chosen, path, shift);
        file.close();
    } catch (const cubist::Error&) {
        throw;
    } catch (const std::exception& e) {
        rethrowVdb(path, e, ".vdb header");
    }
    std::vector<Cube> out;
    if (!meta->getMetadata<openvdb::StringMetadata>("cubist_chunk_dir")) return out;
    const ChunkLayout layout = chunkLayout(path, *meta, info);
    LoadOptions co;
    for (const auto& g : chosen) co.fields.push_back(g->getName());
    co.window = VoxelBox{}; // empty: the grids' metadata, no voxels
    for (std::int64_t c = 0; c < layout.N; ++c) {
        const std::string cp = chunkFile(path, layout, c);
        Cube part = loadVdbFile(cp, co, int(c * layout.K), int(layout.K));
        checkChunk(part, cp, info, path, chosen, c * layout.K, layout.K);
        part.info.source = cp;
        out.push_back(std::move(part));
    }
    return out;
}

namespace detail {

VdbChunking readVdbChunking(const std::string& path)
{
    initOpenVdb();
    silenceVdbLogs(); // OpenVDB's only
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw IoError(printable(path) + ": no such file");
    precheckVdb(path);
    try {
        openvdb::io::File file(path);
        file.open(false);
        const auto meta = file.getMetadata();
        file.close();
        VdbChunking c;
        const auto d = meta->getMetadata<openvdb::StringMetadata>("cubist_chunk_dir");
        if (!d) return c;
        c.dir = d->value();
        if (const auto k = meta->getMetadata<openvdb::Int32Metadata>("cubist_chunk_frames")) c.frames = std::max(0, int(k->value()));
        return c;
    } catch (const cubist::Error&) {
        throw;
    } catch (const std::exception& e) {
        rethrowVdb(path, e, ".vdb header");
    }
}

} // namespace detail

int vdbChunkFrames(const std::string& path) { return detail::readVdbChunking(path).frames; }

} // namespace cubist::volume
