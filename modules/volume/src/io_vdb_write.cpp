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
#include "detail/loaders.h"

#include <openvdb/math/Half.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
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

/// Half float stores finite magnitudes up to 65504, rounding to nearest: from 65520 on a
/// value becomes Inf; at or below 2^-25 it becomes 0 (ties to even).
constexpr double kHalfInf = 65520.0;
constexpr double kHalfZero = 2.98023223876953125e-08; // 2^-25

template <typename GridT, int Components>
void checkHalfTyped(const GridT& g, const std::string& path, std::int64_t voxels, openvdb::GridBase& copy)
{
    // Inactive voxels hold the background, 0.
    const bool gaps = std::int64_t(g.activeVoxelCount()) < voxels;
    double lo = gaps ? 0 : std::numeric_limits<double>::infinity(), hi = gaps ? 0 : -lo;
    for (auto it = g.cbeginValueOn(); it; ++it) {
        const auto v = *it;
        for (int c = 0; c < Components; ++c) {
            const double x = reinterpret_cast<const float*>(&v)[c];
            const double a = std::fabs(x);
            if (a >= kHalfInf || (x != 0 && a <= kHalfZero)) {
                const auto p = it.getCoord();
                char num[64];
                std::snprintf(num, sizeof num, "%g", x);
                throw ValueError(printable(path) + ": VdbWriteOptions::half cannot store field '" + printable(g.getName()) +
                                 "' value " + num + " at voxel (" + std::to_string(p.x()) + ", " +
                                 std::to_string(p.y()) + ", " + std::to_string(p.z()) + "): it would become " +
                                 (a >= kHalfInf ? "Inf" : "0") +
                                 " (expected magnitudes within half's 3e-8..65504, or VdbWriteOptions::half = false for 32-bit float)");
            }
            lo = std::min(lo, x);
            hi = std::max(hi, x);
        }
    }
    // The recorded range is that of the values stored: the extremes rounded to half (rounding
    // is monotonic, so they stay the extremes).
    if (lo > hi) return; // no voxels at all
    auto toHalf = [](double x) { return double(float(openvdb::math::half(float(x)))); };
    copy.insertMeta("value_min", openvdb::DoubleMetadata(toHalf(lo)));
    copy.insertMeta("value_max", openvdb::DoubleMetadata(toHalf(hi)));
}

/// With --half: refuses a value that half would turn into Inf or 0, and records the range of
/// the half values actually stored (issue 10).
void checkHalf(const openvdb::GridBase& g, const std::string& path, std::int64_t voxels, openvdb::GridBase& copy)
{
    if (auto f = dynamic_cast<const openvdb::FloatGrid*>(&g))
        checkHalfTyped<openvdb::FloatGrid, 1>(*f, path, voxels, copy);
    else if (auto v = dynamic_cast<const openvdb::Vec3fGrid*>(&g))
        checkHalfTyped<openvdb::Vec3fGrid, 3>(*v, path, voxels, copy);
}

} // namespace

namespace detail {

void writeVdbFile(const Cube& cube, const std::string& tempPath, const std::string& path, const VdbWriteOptions& opts,
                  const openvdb::MetaMap* extraFileMeta, bool gridStats)
{
    openvdb::GridCPtrVec grids;
    for (const auto& g : cube.grids()->grids) {
        auto copy = g->copyGrid(); // shares the tree; metadata edits stay on the copy
        writeInfoMetadata(cube.info, *copy);
        copy->setSaveFloatAsHalf(opts.half);
        if (opts.half) checkHalf(*g, path, cube.info.voxelCount(), *copy);
        grids.push_back(copy);
    }
    openvdb::MetaMap fileMeta;
    writeInfoMetadata(cube.info, fileMeta);
    if (extraFileMeta)
        for (auto it = extraFileMeta->beginMeta(); it != extraFileMeta->endMeta(); ++it)
            fileMeta.insertMeta(it->first, *it->second);
    int err = 0;
    try {
        detail::CheckedFileBuf buf(tempPath);
        std::ostream os(&buf);
        ArchiveWriter archive;
        std::uint32_t c = openvdb::io::COMPRESS_ACTIVE_MASK;
        if (opts.compression == VdbCompression::Zip) c |= openvdb::io::COMPRESS_ZIP;
        if (opts.compression == VdbCompression::Blosc) c |= openvdb::io::COMPRESS_BLOSC;
        archive.setCompression(c);
        archive.setGridStatsMetadataEnabled(gridStats);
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
}

} // namespace detail

void saveVdb(const Cube& cube, const std::string& path, const VdbWriteOptions& opts)
{
    initOpenVdb();
    ensureNotAnInput(path, {cube.info.source});
    if (cube.grids()->grids.empty())
        throw ValueError(printable(path) + ": cube has no fields to write");
    AtomicFile out(path);
    detail::writeVdbFile(cube, out.tempPath(), path, opts, nullptr, true);
    out.commit();
}

} // namespace cubist::volume
