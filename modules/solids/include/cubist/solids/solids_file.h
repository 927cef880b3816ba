#pragma once
// The solids file (.cbs): a documented, versioned binary container of rendering solids with a
// checksum, so truncation and corruption are detected and named.
//
// Layout (little-endian):
//   8 bytes  magic "CBSOLIDS"
//   u32      format version (3; 1 and 2 are read too; 0 and versions above this build's are refused)
//   u32      flags (0; any flag set is refused)
//   u64      payload size in bytes
//   u64      FNV-1a 64 checksum: of the whole payload in versions 1 and 2; from version 3 of
//            the payload's head and block index only (each block carries its own)
//   payload: u32 metadata length, metadata (UTF-8 text, e.g. JSON of how the solids were made),
//            u64 solid count, from version 3 u64 block count, then per solid: u8 kind (0 worm,
//            1 shard, 2 kd-cell), u64 id, f64 t0, f64 t1, u32 track count, then per track: u16
//            name length, name bytes, f64 layout t0, f64 layout t1, u32 control point count,
//            f64 control points, and from version 2 f64 lo, f64 hi: the range evaluation is
//            clamped to (-inf and +inf for none; lo <= hi, never NaN). Version 1 tracks have no
//            range.
//   version 3 ends the payload with the block index, 36 bytes a block: u64 offset of its first
//            record (from the payload's start), u32 solid count, f64 least t0, f64 greatest t1
//            of its solids, u64 FNV-1a 64 of its records' bytes. Blocks are runs of consecutive
//            records of at most kSolidsBlockBytes (a larger record is a block of its own); they
//            tile the records in order. So a reader of a time window reads the header, the head,
//            the index and the blocks whose interval meets the window, and checks each of them
//            whole (SolidsReader).
// Reading gives back exactly what was written (every double bit for bit).
#include <cubist/solids/solid.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace cubist::solids {

inline constexpr std::uint32_t kSolidsFormatVersion = 3;
/// The most bytes of records a version 3 block holds (a larger record is a block of its own).
inline constexpr std::uint64_t kSolidsBlockBytes = std::uint64_t(16) << 10;

struct SolidsFile {
    std::string metadata;
    std::vector<Solid> solids;
    /// The format version the file was in, as read (1, 2 or 3); writeSolids ignores it and always
    /// writes kSolidsFormatVersion.
    std::uint32_t version = kSolidsFormatVersion;
};

/// Writes atomically, in format version kSolidsFormatVersion. Throws IoError naming the path.
void writeSolids(const SolidsFile&, const std::string& path);

/// Writes a solids file a solid at a time, for solids too many to hold (issue 15: the worms
/// of a long video). add() takes them in any order, each spilled at once to a temporary file
/// beside the target; finish() writes the file ordered by id (solids of one id in the order
/// added), byte for byte what writeSolids writes of those solids sorted so, and renames it
/// into place. Held: 32 bytes a solid. Until finish() returns nothing is at the target, and
/// a writer destroyed unfinished (an exception, a full disk) leaves nothing behind. Throws
/// IoError naming the path.
class SolidsWriter {
public:
    SolidsWriter(const std::string& path, std::string metadata);
    ~SolidsWriter();
    SolidsWriter(const SolidsWriter&) = delete;
    SolidsWriter& operator=(const SolidsWriter&) = delete;
    void add(const Solid&);
    void finish();
    std::uint64_t count() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};
/// A solids file opened to read a few of its solids at a time (issue 15: the worms of a long
/// video, more than memory holds, of which a frame needs those alive near it). The file stays
/// open: one replaced after opening (an atomic rename, a cache rewritten) is not seen. Throws
/// IoError naming the path with readSolids' messages.
/// - A file of at most `holdBytes` is read once and its bytes kept, checked whole when opened
///   (read() decodes from them: a small file is never read twice).
/// - A larger version 3 file: opening reads and checks the header, the head and the block index
///   alone; a block is read, and checked whole (its checksum, its records, its interval), when
///   a solid of it is first asked for (meeting(), t0(), t1(), read()), and meeting() lets go of
///   the blocks that do not meet its span. A render of a time window reads only that window's
///   blocks. Held: 16 bytes a solid of the blocks read, about 130 a block.
/// - A larger version 1 or 2 file: opening checks everything readSolids checks, the checksum
///   included, in one pass that holds a buffer of 1 MiB, and keeps per solid its interval and
///   where its record lies (16 bytes a solid).
/// read() then decodes one record, and throws IoError if the file changed in place since it
/// was opened (a block checked after the change names its checksum). Safe to call from many
/// threads.
class SolidsReader {
public:
    static constexpr std::uint64_t kHoldBytes = std::uint64_t(8) << 20;
    explicit SolidsReader(const std::string& path, std::uint64_t holdBytes = kHoldBytes);
    ~SolidsReader();
    SolidsReader(const SolidsReader&) = delete;
    SolidsReader& operator=(const SolidsReader&) = delete;
    const std::string& path() const;
    const std::string& metadata() const;
    /// The file's format version (1, 2 or 3), as SolidsFile::version.
    std::uint32_t version() const;
    /// The bytes of the file read so far (for tests and benchmarks of what a window costs).
    std::uint64_t bytesRead() const;
    /// The number of solids in the file.
    std::size_t size() const;
    /// The least t0 and the greatest t1 of all the solids: exact for version 3 (from its block
    /// index: no record read), widened outward to floats for versions 1 and 2. {0, -1} for none.
    std::pair<double, double> span() const;
    /// Solid i's interval, widened to floats outward: t0(i) <= its t0, t1(i) >= its t1.
    float t0(std::size_t i) const;
    float t1(std::size_t i) const;
    /// The indices, ascending, of the solids whose interval meets [a, b] (a superset by at
    /// most the widening of t0() and t1(): a float's rounding). Reads the blocks that meet
    /// [a, b] and lets go of the others (a large version 3 file).
    std::vector<std::uint32_t> meeting(double a, double b) const;
    /// Solid i, exactly as readSolids gives it.
    Solid read(std::size_t i) const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// Throws IoError naming the path for a missing, foreign, truncated, corrupt or newer file,
/// and for anything but a regular file (a FIFO, a device, a folder). The file's size is
/// checked against the memory budget (checkMemory) before it is read.
SolidsFile readSolids(const std::string& path);
/// The same from the file's bytes, touching no file (a fuzzer's entry point); `name` is what
/// errors name. Every count and length is checked against the bytes that remain before
/// anything is allocated for it, so no input takes more memory than about its own size.
/// Throws only IoError.
SolidsFile parseSolids(const std::string& bytes, const std::string& name);

} // namespace cubist::solids
