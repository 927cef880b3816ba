// .vdb files: reading whole, clipped to a window (bounded memory), header-only; writing.
#include "detail/loaders.h"

#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/volume/vdb.h>

#include <filesystem>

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

/// The cube's info from file metadata (cubist files) or from the grids' bounding boxes.
CubeInfo infoFor(const openvdb::MetaMap& fileMeta, const openvdb::GridPtrVec& grids,
                 const std::string& path, openvdb::Coord& shift)
{
    shift = openvdb::Coord(0);
    CubeInfo info;
    if (fileMeta.getMetadata<openvdb::Int32Metadata>("cubist_version")) {
        info = readInfoMetadata(fileMeta, path);
    } else {
        openvdb::CoordBBox box;
        for (const auto& g : grids) {
            const auto b = fileBBox(*g);
            if (!b.empty()) box.expand(b);
        }
        if (box.empty()) throw ValueError(path + ": every grid is empty (no active voxels)");
        shift = box.min();
        const auto d = box.dim();
        info.kind = "volume";
        info.width = d.x();
        info.height = d.y();
        info.depth = info.sourceFrames = d.z();
        info.source = path;
    }
    const auto& xf = grids.front()->transform();
    const auto vs = xf.voxelSize();
    info.spacing = {vs.x(), vs.y(), vs.z()};
    const auto o = xf.indexToWorld(openvdb::Vec3d(shift.x(), shift.y(), shift.z()));
    info.origin = {o.x(), o.y(), o.z()};
    return info;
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
        if (chosen.empty()) throw ValueError(path + ": holds no float or vec3 grid (expected at least one)");
        return chosen;
    }
    for (const auto& name : fields) {
        openvdb::GridBase::Ptr found;
        std::string names;
        for (auto& g : metas) {
            names += (names.empty() ? "" : ", ") + g->getName();
            if (g->getName() == name) found = g;
        }
        if (!found) throw ValueError(path + ": no grid named '" + name + "' (grids: " + names + ")");
        if (!supported(*found))
            throw ValueError(path + ": grid '" + name + "' has type " + found->valueType() + ", expected float or vec3s");
        chosen.push_back(found);
    }
    return chosen;
}

} // namespace

namespace detail {

Cube loadVdb(const std::string& path, const LoadOptions& opts)
{
    initOpenVdb();
    if (!std::filesystem::exists(path)) throw IoError(path + ": no such file");
    Cube cube;
    try {
        openvdb::io::File file(path);
        // no delayed loading unless asked: a damaged file fails here, not later
        file.open(opts.delayLoad && opts.frames.all() && !opts.window);
        auto fileMeta = file.getMetadata();
        const openvdb::GridPtrVec chosen = chooseGrids(*file.readAllGridMetadata(), opts.fields, path);
        openvdb::Coord shift;
        cube.info = infoFor(*fileMeta, chosen, path, shift);
        const auto [z0, z1] = selectFrames(opts.frames, cube.info.depth, path);
        openvdb::CoordBBox clip(openvdb::Coord(0, 0, z0) + shift,
                                openvdb::Coord(cube.info.width - 1, cube.info.height - 1, z1) + shift);
        if (opts.window) {
            const auto& w = *opts.window;
            clip.intersect(openvdb::CoordBBox(openvdb::Coord(w.min[0], w.min[1], w.min[2]) + shift,
                                              openvdb::Coord(w.max[0], w.max[1], w.max[2]) + shift));
        }
        const bool partial = opts.window || !opts.frames.all();
        for (auto& meta : chosen) {
            openvdb::GridBase::Ptr g;
            if (partial) {
                // readGrid clips to a world box that it floors back to voxels
                // (worldToIndexNodeCentered): a quarter voxel inside each bound floors to it.
                const auto& xf = meta->transform();
                openvdb::BBoxd wb;
                if (!clip.empty()) {
                    wb = xf.indexToWorld(openvdb::BBoxd(clip.min().asVec3d() + openvdb::Vec3d(0.25),
                                                        clip.max().asVec3d() + openvdb::Vec3d(0.25)));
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
        throw IoError(path + ": cannot read .vdb (" + std::string(e.what()) + ")");
    }
    if (!(opts.delayLoad && opts.frames.all() && !opts.window)) checkFinite(cube, path);
    return cube;
}

} // namespace detail

Cube readVdbHeader(const std::string& path)
{
    initOpenVdb();
    if (!std::filesystem::exists(path)) throw IoError(path + ": no such file");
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
        throw IoError(path + ": cannot read .vdb header (" + std::string(e.what()) + ")");
    }
    return cube;
}

} // namespace cubist::volume
