// Writing .vdb cubes atomically: every grid with the cube's metadata, compressed as asked.
// OpenVDB's own File::write never looks at its stream's state after writing, so a full disk
// gave a truncated file and success; here the bytes go through a stream buffer that keeps the
// first system error, and nothing is committed unless every byte (and the close) succeeded.
#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "detail/checked_file.h"

#include <cerrno>
#include <cstring>
#include <ostream>

namespace cubist::volume {
namespace {

/// OpenVDB's seekable archive writer (what io::File::write does), onto any stream.
class ArchiveWriter : public openvdb::io::Archive {
public:
    void writeTo(std::ostream& os, const openvdb::GridCPtrVec& grids, const openvdb::MetaMap& meta) const
    {
        openvdb::io::Archive::write(os, grids, /*seekable=*/true, meta);
    }
};

} // namespace

void saveVdb(const Cube& cube, const std::string& path, const VdbWriteOptions& opts)
{
    initOpenVdb();
    ensureNotAnInput(path, {cube.info.source});
    if (cube.grids()->grids.empty())
        throw ValueError(printable(path) + ": cube has no fields to write");
    AtomicFile out(path);
    openvdb::GridCPtrVec grids;
    for (const auto& g : cube.grids()->grids) {
        auto copy = g->copyGrid(); // shares the tree; metadata edits stay on the copy
        writeInfoMetadata(cube.info, *copy);
        copy->setSaveFloatAsHalf(opts.half);
        grids.push_back(copy);
    }
    openvdb::MetaMap fileMeta;
    writeInfoMetadata(cube.info, fileMeta);
    int err = 0;
    try {
        detail::CheckedFileBuf buf(out.tempPath());
        std::ostream os(&buf);
        ArchiveWriter archive;
        std::uint32_t c = openvdb::io::COMPRESS_ACTIVE_MASK;
        if (opts.compression == VdbCompression::Zip) c |= openvdb::io::COMPRESS_ZIP;
        if (opts.compression == VdbCompression::Blosc) c |= openvdb::io::COMPRESS_BLOSC;
        archive.setCompression(c);
        archive.writeTo(os, grids, fileMeta);
        os.flush();
        err = buf.finish();
        if (err == 0 && !os) err = EIO;
    } catch (const std::bad_alloc&) {
        throw ValueError(printable(path) + ": cannot write .vdb (out of memory)");
    } catch (const std::exception&) {
        throw IoError(printable(path) + ": cannot write .vdb (OpenVDB failed while writing)");
    }
    if (err != 0)
        throw IoError(printable(path) + ": cannot write (" + std::strerror(err) + ")");
    out.commit();
}

} // namespace cubist::volume
