// Writing chunked .vdb cubes (io.h: ChunkedVdbWriter): chunk files as temporaries in a fresh
// folder beside the index, committed together with the index at the end. The reader is in
// io_vdb.cpp (loadVdb), beside the one-file reader it calls for each chunk.
#include <cubist/core/atomic_file.h>
#include <cubist/core/cleanup.h>
#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/volume/io.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/vdb.h>

#include "detail/loaders.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <random>
#include <vector>

namespace fs = std::filesystem;

namespace cubist::volume {

struct ChunkedVdbWriter::Impl {
    std::string path, dirName;
    int K = 0, added = 0;
    VdbWriteOptions opts;
    AtomicFileSet chunks;
    struct Field {
        openvdb::GridBase::Ptr empty; // name, type, transform, class; no voxels
        double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
        std::int64_t voxels = 0, bytes = 0;
    };
    std::vector<Field> fields;
    std::unique_ptr<AtomicFile> index; // prepare()'s temporary
    std::string oldDir;                // the chunk folder of the index it replaces
    bool finished = false;
};

namespace {

/// The folder name of a new index's chunks: PATH's file name, ".chunks-", 8 hex digits, not
/// yet present beside it.
std::string freshDirName(const fs::path& index)
{
    std::random_device rd;
    for (int tries = 0; tries < 64; ++tries) {
        char token[16];
        std::snprintf(token, sizeof token, "%08x", unsigned(rd()));
        const std::string name = index.filename().string() + ".chunks-" + token;
        std::error_code ec;
        if (!fs::exists(index.parent_path() / name, ec)) return name;
    }
    throw IoError(printable(index.string()) + ": cannot choose a chunk folder name beside it");
}

/// The range of a grid's voxels: its value_min/value_max metadata where recorded, else its
/// active values (all components of a vec3), background included where voxels are inactive.
void rangeOf(const openvdb::GridBase& g, double& lo, double& hi)
{
    if (auto m = g.getMetadata<openvdb::DoubleMetadata>("value_min")) {
        lo = std::min(lo, m->value());
        if (auto M = g.getMetadata<openvdb::DoubleMetadata>("value_max")) hi = std::max(hi, M->value());
        return;
    }
    if (auto f = dynamic_cast<const openvdb::FloatGrid*>(&g)) {
        for (auto it = f->cbeginValueOn(); it; ++it) {
            lo = std::min<double>(lo, *it);
            hi = std::max<double>(hi, *it);
        }
    } else if (auto v = dynamic_cast<const openvdb::Vec3fGrid*>(&g)) {
        for (auto it = v->cbeginValueOn(); it; ++it)
            for (int c = 0; c < 3; ++c) {
                lo = std::min<double>(lo, (*it)[c]);
                hi = std::max<double>(hi, (*it)[c]);
            }
    }
}

/// An empty grid like `g` (background, name, class, metadata) whose voxels are `g`'s moved by
/// `shift` frames: its transform moved the other way, so that world positions stay.
template <typename GridT>
typename GridT::Ptr emptyShifted(const GridT& g, int shift)
{
    auto out = GridT::create(g.background());
    auto xf = g.transform().copy();
    if (shift != 0) xf->preTranslate(openvdb::Vec3d(0, 0, -shift));
    out->setTransform(xf);
    out->setName(g.getName());
    out->setGridClass(g.getGridClass());
    for (auto it = g.beginMeta(); it != g.endMeta(); ++it) out->insertMeta(it->first, *it->second);
    return out;
}

/// `g`'s active tiles cut to t in [z0, z1], filled into `out` moved by `shift` frames.
template <typename GridT>
void addTilesShifted(const GridT& g, GridT& out, int z0, int z1, int shift)
{
    const openvdb::Coord by(0, 0, shift);
    auto it = g.tree().cbeginValueOn();
    it.setMaxDepth(GridT::TreeType::ValueOnCIter::LEAF_DEPTH - 1); // tiles only
    for (; it; ++it) {
        openvdb::CoordBBox box;
        it.getBoundingBox(box);
        box.intersect(openvdb::CoordBBox(openvdb::Coord(box.min().x(), box.min().y(), z0),
                                         openvdb::Coord(box.max().x(), box.max().y(), z1)));
        if (!box.empty()) out.tree().fill(openvdb::CoordBBox(box.min() + by, box.max() + by), *it, true);
    }
}

/// The part of `g` with t in [z0, z1] (z0 a multiple of 8), moved to t + shift (a multiple
/// of 8; the transform moved the other way, so that world positions stay): leaves copied,
/// tiles cut to the range.
template <typename GridT>
openvdb::GridBase::Ptr framesOf(const GridT& g, int z0, int z1, int shift = 0)
{
    auto out = emptyShifted(g, shift);
    using LeafT = typename GridT::TreeType::LeafNodeType;
    const openvdb::Coord by(0, 0, shift);
    for (auto leaf = g.tree().cbeginLeaf(); leaf; ++leaf) {
        const int z = leaf->origin().z();
        if (z >= z0 && z <= z1) {
            auto* copy = new LeafT(*leaf);
            copy->setOrigin(leaf->origin() + by);
            out->tree().addLeaf(copy);
        }
    }
    addTilesShifted(g, *out, z0, z1, shift);
    return out;
}

/// framesOf, the leaves moved out of `g` instead of copied: `g` keeps its other leaves and
/// all its tiles (an inactive background tile where a leaf left).
template <typename GridT>
openvdb::GridBase::Ptr takeFramesOf(GridT& g, int z0, int z1, int shift)
{
    auto out = emptyShifted(g, shift);
    using LeafT = typename GridT::TreeType::LeafNodeType;
    const openvdb::Coord by(0, 0, shift);
    std::vector<LeafT*> leaves;
    g.tree().stealNodes(leaves);
    for (LeafT* leaf : leaves) {
        const int z = leaf->origin().z();
        if (z >= z0 && z <= z1) {
            leaf->setOrigin(leaf->origin() + by);
            out->tree().addLeaf(leaf);
        } else {
            g.tree().addLeaf(leaf); // back where it was
        }
    }
    addTilesShifted(g, *out, z0, z1, shift);
    return out;
}

/// Chunk folders of `index` (NAME.chunks-TOKEN beside it, not links) that a killed writer
/// left: their temporaries of processes that are gone are removed, then each folder that this
/// emptied. Folders holding anything else (a live writer's temporaries, chunk files) stay.
void removeKilledChunkFolders(const fs::path& index)
{
    const std::string prefix = index.filename().string() + ".chunks-";
    std::error_code ec;
    const fs::path parent = index.parent_path().empty() ? fs::path(".") : index.parent_path();
    std::vector<fs::path> dirs;
    for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        std::error_code sec;
        if (name.rfind(prefix, 0) == 0 && fs::is_directory(fs::symlink_status(it->path(), sec))) dirs.push_back(it->path());
    }
    for (const auto& d : dirs)
        if (removeStaleTemporaries(d.string()) > 0) fs::remove(d, ec); // only when empty
}

/// After an index of `index` was committed naming the folder `current`: its other chunk
/// folders (NAME.chunks-TOKEN beside it, not links) that hold only chunk files
/// (chunk_NNNNNN.vdb) and temporaries of processes that are gone, which no index names any
/// more (the index that named one was replaced by a FIFO or a folder and then by this one, or
/// a run was killed between its chunks' renames and its index's), are removed. A folder
/// holding anything else (a live writer's temporaries, a file not cubist's) stays.
void removeUnnamedChunkFolders(const fs::path& index, const std::string& current)
{
    const std::string prefix = index.filename().string() + ".chunks-";
    const fs::path parent = index.parent_path().empty() ? fs::path(".") : index.parent_path();
    std::error_code ec;
    std::vector<fs::path> dirs;
    for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        std::error_code sec;
        if (name != current && name.rfind(prefix, 0) == 0 && fs::is_directory(fs::symlink_status(it->path(), sec)))
            dirs.push_back(it->path());
    }
    for (const auto& d : dirs) {
        removeStaleTemporaries(d.string());
        bool onlyChunks = true;
        std::error_code dec;
        for (fs::directory_iterator it(d, dec), end; onlyChunks && !dec && it != end; it.increment(dec)) {
            const std::string n = it->path().filename().string();
            std::error_code sec;
            onlyChunks = fs::is_regular_file(fs::symlink_status(it->path(), sec)) && n.size() == 16 &&
                         n.rfind("chunk_", 0) == 0 && n.substr(12) == ".vdb" &&
                         std::all_of(n.begin() + 6, n.begin() + 12, [](char c) { return c >= '0' && c <= '9'; });
        }
        if (onlyChunks && !dec) fs::remove_all(d, ec);
    }
}

} // namespace

ChunkedVdbWriter::ChunkedVdbWriter(std::string path, int chunkFrames, const VdbWriteOptions& opts, std::vector<std::string> inputs)
    : mImpl(std::make_unique<Impl>())
{
    initOpenVdb();
    if (chunkFrames < 8 || chunkFrames % 8 != 0 || chunkFrames > kMaxVolumeSide)
        throw ValueError(printable(path) + ": chunk frames " + std::to_string(chunkFrames) +
                         " (expected a multiple of 8, from 8 to " + std::to_string(kMaxVolumeSide) + ")");
    ensureNotAnInput(path, inputs);
    mImpl->path = path;
    mImpl->K = chunkFrames;
    mImpl->opts = opts;
    removeKilledChunkFolders(fs::path(path));
    mImpl->dirName = freshDirName(fs::path(path));
}

ChunkedVdbWriter::~ChunkedVdbWriter() = default; // the uncommitted chunks remove themselves

int ChunkedVdbWriter::chunkFrames() const { return mImpl->K; }

void ChunkedVdbWriter::add(const Cube& chunk)
{
    Impl& m = *mImpl;
    if (m.finished || m.index) throw ValueError(printable(m.path) + ": chunk added after finish() or prepare()");
    const int z0 = m.added * m.K, z1 = z0 + m.K - 1;
    const auto& grids = chunk.grids()->grids;
    if (grids.empty()) throw ValueError(printable(m.path) + ": chunk of frames from " + std::to_string(z0) + " has no fields");
    if (m.added == 0) {
        for (const auto& g : grids) m.fields.push_back({g->copyGridWithNewTree(), std::numeric_limits<double>::infinity(),
                                                        -std::numeric_limits<double>::infinity(), 0, 0});
    } else {
        bool same = grids.size() == m.fields.size();
        for (std::size_t i = 0; same && i < grids.size(); ++i)
            same = grids[i]->getName() == m.fields[i].empty->getName() && grids[i]->type() == m.fields[i].empty->type();
        if (!same)
            throw ValueError(printable(m.path) + ": chunk of frames from " + std::to_string(z0) +
                             " has other fields than the first chunk (expected the same fields in every chunk)");
    }
    for (std::size_t i = 0; i < grids.size(); ++i) {
        const auto& g = *grids[i];
        const openvdb::CoordBBox b = g.evalActiveVoxelBoundingBox();
        if (!b.empty() && (b.min().z() < z0 || b.max().z() > z1))
            throw ValueError(printable(m.path) + ": chunk " + std::to_string(m.added) + " of field '" + printable(g.getName()) +
                             "' holds frames " + std::to_string(b.min().z()) + " to " + std::to_string(b.max().z()) +
                             " (expected only frames " + std::to_string(z0) + " to " + std::to_string(z1) + ")");
        rangeOf(g, m.fields[i].lo, m.fields[i].hi);
        m.fields[i].voxels += std::int64_t(g.activeVoxelCount());
        m.fields[i].bytes += std::int64_t(g.memUsage());
    }
    char name[32];
    std::snprintf(name, sizeof name, "chunk_%06d.vdb", z0);
    const std::string target = (fs::path(m.path).parent_path() / m.dirName / name).string();
    AtomicFile& f = m.chunks.add(target);
    openvdb::MetaMap extra;
    extra.insertMeta("cubist_chunk_first", openvdb::Int32Metadata(z0));
    extra.insertMeta("cubist_chunk_frames", openvdb::Int32Metadata(m.K));
    detail::writeVdbFile(chunk, f.tempPath(), target, m.opts, &extra, true);
    ++m.added;
}

void ChunkedVdbWriter::finish(const CubeInfo& info)
{
    prepare(info);
    commit();
}

void ChunkedVdbWriter::prepare(const CubeInfo& info)
{
    Impl& m = *mImpl;
    if (m.finished || m.index) throw ValueError(printable(m.path) + ": finish() or prepare() called twice");
    if (m.added == 0) throw ValueError(printable(m.path) + ": no chunks to write (expected at least one)");
    const std::int64_t covered = std::int64_t(m.added) * m.K;
    if (info.depth < 1 || info.depth > covered || info.depth <= covered - m.K)
        throw ValueError(printable(m.path) + ": a cube of " + std::to_string(info.depth) + " frames in " +
                         std::to_string(m.added) + " chunks of " + std::to_string(m.K) + " (expected " +
                         std::to_string(covered - m.K + 1) + " to " + std::to_string(covered) + " frames)");
    // the index: empty grids carrying each field's range and voxel count
    Cube index;
    index.info = info;
    for (auto& f : m.fields) {
        auto g = f.empty->copyGridWithNewTree();
        if (f.lo <= f.hi) {
            g->insertMeta("value_min", openvdb::DoubleMetadata(f.lo));
            g->insertMeta("value_max", openvdb::DoubleMetadata(f.hi));
        }
        g->insertMeta("file_voxel_count", openvdb::Int64Metadata(f.voxels));
        g->insertMeta("file_mem_bytes", openvdb::Int64Metadata(f.bytes));
        setGrid(index, g);
    }
    openvdb::MetaMap extra;
    extra.insertMeta("cubist_chunk_frames", openvdb::Int32Metadata(m.K));
    extra.insertMeta("cubist_chunk_count", openvdb::Int32Metadata(m.added));
    extra.insertMeta("cubist_chunk_dir", openvdb::StringMetadata(m.dirName));
    // the chunks of the index this replaces, removed once the new one is in place
    std::error_code ec;
    m.oldDir.clear();
    if (fs::is_regular_file(m.path, ec)) {
        try {
            m.oldDir = detail::readVdbChunking(m.path).dir;
        } catch (const std::exception&) {
            m.oldDir.clear(); // not a readable index: nothing of ours to remove
        }
    }
    auto out = std::make_unique<AtomicFile>(m.path);
    detail::writeVdbFile(index, out->tempPath(), m.path, m.opts, &extra, false);
    m.index = std::move(out);
}

void ChunkedVdbWriter::commit()
{
    Impl& m = *mImpl;
    if (m.finished || !m.index) throw ValueError(printable(m.path) + ": commit() without prepare()");
    m.chunks.commit();
    m.index->commit();
    m.finished = true;
    const std::string prefix = fs::path(m.path).filename().string() + ".chunks-";
    std::error_code ec;
    const std::string& oldDir = m.oldDir;
    if (!oldDir.empty() && oldDir != m.dirName && oldDir.rfind(prefix, 0) == 0 && oldDir.find('/') == std::string::npos)
        fs::remove_all(fs::path(m.path).parent_path() / oldDir, ec);
    removeUnnamedChunkFolders(fs::path(m.path), m.dirName);
}

/// cubeFrames' and takeFrames' shared frame: every check made before any leaf is copied or
/// moved, then each grid's part from `gridPart` (without the whole cube's value range).
template <typename GridPart>
Cube framesPart(const Cube& cube, int first, int last, int shift, GridPart&& gridPart)
{
    if (first % 8 != 0 || shift % 8 != 0 || last < first)
        throw ValueError(printable(cube.info.source) + ": frames " + std::to_string(first) + " to " + std::to_string(last) +
                         " moved by " + std::to_string(shift) + " (expected a first frame and a shift that are multiples of 8)");
    for (const auto& g : cube.grids()->grids)
        if (!openvdb::gridConstPtrCast<openvdb::FloatGrid>(g) && !openvdb::gridConstPtrCast<openvdb::Vec3fGrid>(g))
            throw ValueError(printable(cube.info.source) + ": field '" + printable(g->getName()) + "' is neither float nor vec3");
    Cube part;
    part.info = cube.info;
    for (const auto& g : cube.grids()->grids) {
        const openvdb::GridBase::Ptr p = gridPart(g);
        p->removeMeta("value_min");
        p->removeMeta("value_max");
        setGrid(part, p);
    }
    return part;
}

Cube cubeFrames(const Cube& cube, int first, int last, int shift)
{
    return framesPart(cube, first, last, shift, [&](const openvdb::GridBase::Ptr& g) -> openvdb::GridBase::Ptr {
        if (auto f = openvdb::gridConstPtrCast<openvdb::FloatGrid>(g)) return framesOf(*f, first, last, shift);
        return framesOf(*openvdb::gridConstPtrCast<openvdb::Vec3fGrid>(g), first, last, shift);
    });
}

Cube takeFrames(Cube& cube, int first, int last, int shift)
{
    // A grid seen through another cube (a copy of this one shares its grid list), held
    // elsewhere or sharing its tree with another grid is copied: moving its leaves would
    // change what the other holder sees.
    const bool ownList = cube.grids().use_count() == 1;
    return framesPart(cube, first, last, shift, [&](const openvdb::GridBase::Ptr& g) -> openvdb::GridBase::Ptr {
        // (baseTreePtr() returns a copy of the grid's pointer: 2 when the grid alone holds its tree)
        const bool own = ownList && g.use_count() == 1 && g->baseTreePtr().use_count() == 2;
        if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) return own ? takeFramesOf(*f, first, last, shift) : framesOf(*f, first, last, shift);
        auto v = openvdb::gridPtrCast<openvdb::Vec3fGrid>(g);
        return own ? takeFramesOf(*v, first, last, shift) : framesOf(*v, first, last, shift);
    });
}

void saveChunkedVdb(const Cube& cube, const std::string& path, int chunkFrames, const VdbWriteOptions& opts)
{
    if (cube.grids()->grids.empty()) throw ValueError(printable(path) + ": cube has no fields to write");
    ChunkedVdbWriter w(path, chunkFrames, opts, {cube.info.source});
    for (int z0 = 0; z0 < cube.info.depth; z0 += chunkFrames) {
        Cube part;
        part.info = cube.info;
        for (const auto& g : cube.grids()->grids) {
            openvdb::GridBase::Ptr p;
            if (auto f = openvdb::gridConstPtrCast<openvdb::FloatGrid>(g)) p = framesOf(*f, z0, z0 + chunkFrames - 1);
            else if (auto v = openvdb::gridConstPtrCast<openvdb::Vec3fGrid>(g)) p = framesOf(*v, z0, z0 + chunkFrames - 1);
            else throw ValueError(printable(path) + ": field '" + printable(g->getName()) + "' is neither float nor vec3");
            setGrid(part, p);
        }
        w.add(part);
    }
    w.finish(cube.info);
}

} // namespace cubist::volume
