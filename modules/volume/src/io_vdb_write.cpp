// Writing .vdb cubes atomically: every grid with the cube's metadata, compressed as asked.
#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

namespace cubist::volume {

void saveVdb(const Cube& cube, const std::string& path, const VdbWriteOptions& opts)
{
    initOpenVdb();
    ensureNotAnInput(path, {cube.info.source});
    if (cube.grids()->grids.empty()) throw ValueError(path + ": cube has no fields to write");
    AtomicFile out(path);
    openvdb::GridPtrVec grids;
    for (const auto& g : cube.grids()->grids) {
        auto copy = g->copyGrid(); // shares the tree; metadata edits stay on the copy
        writeInfoMetadata(cube.info, *copy);
        copy->setSaveFloatAsHalf(opts.half);
        grids.push_back(copy);
    }
    openvdb::MetaMap fileMeta;
    writeInfoMetadata(cube.info, fileMeta);
    try {
        openvdb::io::File file(out.tempPath());
        std::uint32_t c = openvdb::io::COMPRESS_ACTIVE_MASK;
        if (opts.compression == VdbCompression::Zip) c |= openvdb::io::COMPRESS_ZIP;
        if (opts.compression == VdbCompression::Blosc) c |= openvdb::io::COMPRESS_BLOSC;
        file.setCompression(c);
        file.write(grids, fileMeta);
        file.close();
    } catch (const std::exception& e) {
        throw IoError(path + ": cannot write .vdb (" + std::string(e.what()) + ")");
    }
    out.commit();
}

} // namespace cubist::volume
