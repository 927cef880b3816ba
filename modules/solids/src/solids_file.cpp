#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/hash.h>
#include <cubist/core/input_file.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/solids/solids_file.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <algorithm>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace cubist::solids {
namespace {

constexpr char kMagic[8] = {'C', 'B', 'S', 'O', 'L', 'I', 'D', 'S'};

template <typename T>
void put(std::string& out, T v)
{
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T)); // this machine is little-endian, as the format is
    out.append(b, sizeof(T));
}

/// Reads little-endian fields from bytes [mPos, mEnd) of `data`; every count is checked
/// against the bytes that remain before anything is allocated for it.
class Reader {
public:
    Reader(const std::string& data, std::size_t begin, std::size_t end, std::string name)
        : mData(data), mPos(begin), mEnd(end), mName(std::move(name))
    {
    }
    template <typename T>
    T get()
    {
        need(sizeof(T), "a record");
        T v;
        std::memcpy(&v, mData.data() + mPos, sizeof(T));
        mPos += sizeof(T);
        return v;
    }
    std::string bytes(std::size_t n, const std::string& what)
    {
        if (n > remaining())
            throw corrupt(what + " of " + std::to_string(n) + " bytes, but only " + std::to_string(remaining()) +
                          " bytes remain");
        std::string s = mData.substr(mPos, n);
        mPos += n;
        return s;
    }
    /// Throws unless `count` records of at least `each` bytes fit in what remains.
    void fits(std::uint64_t count, std::size_t each, const std::string& what) const
    {
        if (count > remaining() / each)
            throw corrupt(std::to_string(count) + " " + what + ", but only " + std::to_string(remaining()) +
                          " bytes remain");
    }
    std::size_t remaining() const { return mEnd - mPos; }
    std::size_t offset() const { return mPos; }
    bool atEnd() const { return mPos == mEnd; }
    IoError corrupt(const std::string& what) const { return IoError(mName + ": corrupt solids file (" + what + ")"); }

private:
    const std::string& mData;
    std::size_t mPos, mEnd;
    std::string mName;
    void need(std::size_t n, const char* what) const
    {
        if (n > remaining()) throw corrupt(std::string(what) + " runs past the payload");
    }
};

constexpr std::size_t kHeader = 8 + 4 + 4 + 8 + 8;
constexpr std::size_t kSolidBytes = 1 + 8 + 8 + 8 + 4; ///< the least a solid takes
constexpr std::size_t kTrackBytesV1 = 2 + 8 + 8 + 4; ///< the least a version 1 track takes (no points)
constexpr std::size_t kTrackBytes = kTrackBytesV1 + 16; ///< the same from version 2 (its range)
constexpr std::size_t kBlockEntry = 8 + 4 + 8 + 8 + 8; ///< a version 3 block's index entry
constexpr std::uint64_t kFnvBasis = 1469598103934665603ull;

/// fnv1a64 of [p, p + n), continued from `h` (so that the hash of a || b is fnv(b, fnv(a))).
std::uint64_t fnv(const char* p, std::size_t n, std::uint64_t h = kFnvBasis)
{
    for (std::size_t i = 0; i < n; ++i) {
        h ^= static_cast<unsigned char>(p[i]);
        h *= 1099511628211ull;
    }
    return h;
}

/// fnv1a64 of s[begin..] without copying it.
std::uint64_t checksumFrom(const std::string& s, std::size_t begin)
{
    return begin < s.size() ? fnv(s.data() + begin, s.size() - begin) : kFnvBasis;
}

std::string number(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

} // namespace

namespace {

/// One solid's record of the payload.
void appendSolid(std::string& payload, const Solid& s, const std::string& path)
{
    put<std::uint8_t>(payload, std::uint8_t(s.kind));
    put<std::uint64_t>(payload, s.id);
    put<double>(payload, s.t0);
    put<double>(payload, s.t1);
    put<std::uint32_t>(payload, std::uint32_t(s.tracks.size()));
    for (const auto& [name, tr] : s.tracks) {
        if (name.size() > 65535) throw ValueError(path + ": track name longer than 65535 bytes");
        put<std::uint16_t>(payload, std::uint16_t(name.size()));
        payload += name;
        put<double>(payload, tr.layout.t0());
        put<double>(payload, tr.layout.t1());
        put<std::uint32_t>(payload, std::uint32_t(tr.control.size()));
        for (double c : tr.control) put<double>(payload, c);
        put<double>(payload, tr.lo);
        put<double>(payload, tr.hi);
    }
}

/// The payload's head: the metadata, the solid count and (version 3) the block count.
void appendHead(std::string& payload, const std::string& metadata, std::uint64_t count, std::uint64_t blocks)
{
    put<std::uint32_t>(payload, std::uint32_t(metadata.size()));
    payload += metadata;
    put<std::uint64_t>(payload, count);
    put<std::uint64_t>(payload, blocks);
}

/// The blocks of version 3: runs of consecutive records (in file order) of at most
/// kSolidsBlockBytes bytes each, a record larger than that a block of its own. Both writers
/// cut them with this from the records' lengths, so that they write the same bytes.
struct BlockPlan {
    std::size_t first = 0, count = 0; ///< the records, in file order
    std::uint64_t bytes = 0;
    double t0 = 0, t1 = 0; ///< the least t0 and the greatest t1 of its solids
};

template <typename Len, typename T0, typename T1>
std::vector<BlockPlan> planBlocks(std::size_t n, Len length, T0 t0, T1 t1)
{
    std::vector<BlockPlan> out;
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint64_t len = length(i);
        if (out.empty() || out.back().bytes + len > kSolidsBlockBytes) out.push_back({i, 0, 0, t0(i), t1(i)});
        BlockPlan& b = out.back();
        ++b.count;
        b.bytes += len;
        b.t0 = std::min(b.t0, t0(i));
        b.t1 = std::max(b.t1, t1(i));
    }
    return out;
}

/// A block's index entry: its offset in the payload, its solid count, its interval and the
/// checksum of its records' bytes.
void appendBlockEntry(std::string& index, std::uint64_t offset, const BlockPlan& b, std::uint64_t sum)
{
    put<std::uint64_t>(index, offset);
    put<std::uint32_t>(index, std::uint32_t(b.count));
    put<double>(index, b.t0);
    put<double>(index, b.t1);
    put<std::uint64_t>(index, sum);
}

/// An open file written with plain system calls, so that a failure's reason (ENOSPC, EDQUOT,
/// EIO) is the one reported under the target's name, never the temporary's.
class Fd {
public:
    Fd(const std::string& file, const std::string& target, int flags) : mTarget(target)
    {
        mFd = ::open(file.c_str(), flags | O_CLOEXEC, 0666);
        if (mFd < 0) fail(errno);
    }
    ~Fd()
    {
        if (mFd >= 0) ::close(mFd);
    }
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    void write(const void* data, std::size_t size)
    {
        const char* p = static_cast<const char*>(data);
        while (size > 0) {
            const ssize_t n = ::write(mFd, p, size);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) fail(n < 0 ? errno : ENOSPC);
            p += n;
            size -= std::size_t(n);
        }
    }
    void pwrite(const void* data, std::size_t size, off_t at)
    {
        const char* p = static_cast<const char*>(data);
        while (size > 0) {
            const ssize_t n = ::pwrite(mFd, p, size, at);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) fail(n < 0 ? errno : ENOSPC);
            p += n;
            at += n;
            size -= std::size_t(n);
        }
    }
    void pread(void* data, std::size_t size, off_t at)
    {
        char* p = static_cast<char*>(data);
        while (size > 0) {
            const ssize_t n = ::pread(mFd, p, size, at);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) throw IoError(mTarget + ": cannot read back its spilled solids (" +
                                      (n < 0 ? std::string(std::strerror(errno)) : std::string("short read")) + ")");
            p += n;
            at += n;
            size -= std::size_t(n);
        }
    }
    void close()
    {
        const int fd = mFd;
        mFd = -1;
        if (::close(fd) != 0) fail(errno);
    }

private:
    int mFd = -1;
    std::string mTarget;
    [[noreturn]] void fail(int err) { throw IoError(mTarget + ": cannot write (" + std::strerror(err) + ")"); }
};

} // namespace

struct SolidsWriter::Impl {
    std::string path, metadata;
    std::optional<AtomicFile> spill; ///< never committed: removed once the file is written
    AtomicFile out;
    std::unique_ptr<Fd> spillFd;
    struct Entry {
        std::uint64_t id;
        std::uint64_t offset; ///< in the spill; its length is the next entry's offset minus it
        double t0, t1;
    };
    std::vector<Entry> index;
    std::uint64_t spilled = 0;
    std::string buf;
    bool finished = false;
    Impl(const std::string& p, std::string m) : path(p), metadata(std::move(m)), spill(std::in_place, p + ".spill"), out(p) {}
};

SolidsWriter::SolidsWriter(const std::string& path, std::string metadata)
    : mImpl(std::make_unique<Impl>(path, std::move(metadata)))
{
    mImpl->spillFd = std::make_unique<Fd>(mImpl->spill->tempPath(), path, O_WRONLY | O_CREAT | O_TRUNC);
}

SolidsWriter::~SolidsWriter() = default; // the AtomicFiles remove what was not committed

std::uint64_t SolidsWriter::count() const { return mImpl->index.size(); }

void SolidsWriter::add(const Solid& s)
{
    Impl& m = *mImpl;
    if (m.finished) throw ValueError(m.path + ": a solid added after finish()");
    m.buf.clear();
    appendSolid(m.buf, s, m.path);
    m.spillFd->write(m.buf.data(), m.buf.size());
    m.index.push_back({s.id, m.spilled, s.t0, s.t1});
    m.spilled += m.buf.size();
}

void SolidsWriter::finish()
{
    Impl& m = *mImpl;
    if (m.finished) throw ValueError(m.path + ": finish() called twice");
    m.spillFd->close();
    std::vector<std::uint64_t> length(m.index.size());
    for (std::size_t i = 0; i < m.index.size(); ++i)
        length[i] = (i + 1 < m.index.size() ? m.index[i + 1].offset : m.spilled) - m.index[i].offset;
    std::vector<std::size_t> order(m.index.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return m.index[a].id < m.index[b].id; });
    const auto blocks = planBlocks(
        order.size(), [&](std::size_t k) { return length[order[k]]; }, [&](std::size_t k) { return m.index[order[k]].t0; },
        [&](std::size_t k) { return m.index[order[k]].t1; });
    Fd in(m.spill->tempPath(), m.path, O_RDONLY);
    Fd o(m.out.tempPath(), m.path, O_WRONLY | O_CREAT | O_TRUNC);
    std::string head(kMagic, 8);
    put<std::uint32_t>(head, kSolidsFormatVersion);
    put<std::uint32_t>(head, 0);
    put<std::uint64_t>(head, 0); // payload size and checksum, once known
    put<std::uint64_t>(head, 0);
    o.write(head.data(), head.size());
    std::string payload;
    appendHead(payload, m.metadata, m.index.size(), blocks.size());
    std::uint64_t sum = fnv(payload.data(), payload.size()), size = 0; // the head's and the index's
    std::string index;
    // records copied in id order a block at a time, written a few MB at a time
    constexpr std::size_t kFlush = std::size_t(4) << 20;
    std::string rec;
    for (const BlockPlan& b : blocks) {
        const std::uint64_t offset = size + payload.size();
        std::uint64_t blockSum = kFnvBasis;
        for (std::size_t k = b.first; k < b.first + b.count; ++k) {
            const std::size_t i = order[k];
            rec.resize(std::size_t(length[i]));
            in.pread(rec.data(), rec.size(), off_t(m.index[i].offset));
            blockSum = fnv(rec.data(), rec.size(), blockSum);
            payload += rec;
        }
        appendBlockEntry(index, offset, b, blockSum);
        if (payload.size() >= kFlush) {
            o.write(payload.data(), payload.size());
            size += payload.size();
            payload.clear();
        }
    }
    payload += index;
    sum = fnv(index.data(), index.size(), sum);
    o.write(payload.data(), payload.size());
    size += payload.size();
    std::string sizes;
    put<std::uint64_t>(sizes, size);
    put<std::uint64_t>(sizes, sum);
    o.pwrite(sizes.data(), sizes.size(), 16);
    o.close();
    m.out.commit();
    m.finished = true;
    m.spill.reset();
}

void writeSolids(const SolidsFile& f, const std::string& path)
{
    std::string records;
    std::vector<std::uint64_t> at(f.solids.size() + 1, 0);
    for (std::size_t i = 0; i < f.solids.size(); ++i) {
        appendSolid(records, f.solids[i], path);
        at[i + 1] = records.size();
    }
    const auto blocks = planBlocks(
        f.solids.size(), [&](std::size_t i) { return at[i + 1] - at[i]; }, [&](std::size_t i) { return f.solids[i].t0; },
        [&](std::size_t i) { return f.solids[i].t1; });
    std::string payload;
    appendHead(payload, f.metadata, f.solids.size(), blocks.size());
    const std::uint64_t headBytes = payload.size();
    std::string index;
    for (const BlockPlan& b : blocks)
        appendBlockEntry(index, headBytes + at[b.first], b,
                         fnv(records.data() + at[b.first], std::size_t(at[b.first + b.count] - at[b.first])));
    const std::uint64_t sum = fnv(index.data(), index.size(), fnv(payload.data(), payload.size()));
    payload += records;
    payload += index;
    std::string file(kMagic, 8);
    put<std::uint32_t>(file, kSolidsFormatVersion);
    put<std::uint32_t>(file, 0);
    put<std::uint64_t>(file, payload.size());
    put<std::uint64_t>(file, sum);
    file += payload;
    AtomicFile out(path);
    out.writeBytes(file.data(), file.size());
    out.commit();
}

namespace {

struct Head {
    std::uint32_t version = 0;
    std::uint64_t size = 0, sum = 0;
};

/// The file's header (its first kHeader bytes, `have` of them present) against a file of
/// `fileSize` bytes. Throws IoError naming `name`.
Head parseHead(const char* head, std::size_t have, std::uint64_t fileSize, const std::string& name)
{
    if (have < 8 || std::memcmp(head, kMagic, 8) != 0)
        throw IoError(name + ": not a cubist solids file (expected the magic CBSOLIDS)");
    if (have < kHeader) throw IoError(name + ": truncated solids file (header incomplete)");
    const std::string bytes(head, kHeader);
    Reader h(bytes, 8, kHeader, name);
    Head r;
    r.version = h.get<std::uint32_t>();
    if (r.version == 0)
        throw IoError(name + ": solids file of format version 0, which no cubist writes (versions start at 1)");
    if (r.version > kSolidsFormatVersion)
        throw IoError(name + ": solids file of format version " + std::to_string(r.version) +
                      " was written by a newer cubist; this build reads version " +
                      std::to_string(kSolidsFormatVersion));
    const auto flags = h.get<std::uint32_t>();
    if (flags != 0) {
        char hex[16];
        std::snprintf(hex, sizeof hex, "0x%x", unsigned(flags));
        throw IoError(name + ": solids file with unknown flags " + hex + " (this build knows no flags: expected 0)");
    }
    r.size = h.get<std::uint64_t>();
    r.sum = h.get<std::uint64_t>();
    if (fileSize - kHeader < r.size)
        throw IoError(name + ": truncated solids file (" + std::to_string(fileSize - kHeader) + " of " +
                      std::to_string(r.size) + " payload bytes)");
    if (fileSize - kHeader > r.size) throw IoError(name + ": corrupt solids file (bytes after the payload)");
    return r;
}

/// Solid k's record from `r` (a Reader, or the StreamReader of SolidsReader: the same calls).
template <typename R>
Solid parseSolid(R& r, std::uint32_t version, std::uint64_t k)
{
    const std::string which = "solid " + std::to_string(k);
    Solid s;
    const auto kind = r.template get<std::uint8_t>();
    if (kind > 2) throw r.corrupt(which + ": kind " + std::to_string(kind) + ", expected 0, 1 or 2");
    s.kind = SolidKind(kind);
    s.id = r.template get<std::uint64_t>();
    s.t0 = r.template get<double>();
    s.t1 = r.template get<double>();
    if (!std::isfinite(s.t0) || !std::isfinite(s.t1) || s.t1 < s.t0)
        throw r.corrupt(which + ": interval [" + number(s.t0) + ", " + number(s.t1) + "] is not a finite interval");
    const auto tracks = r.template get<std::uint32_t>();
    r.fits(tracks, version >= 2 ? kTrackBytes : kTrackBytesV1, "tracks in " + which);
    s.tracks.reserve(tracks);
    for (std::uint32_t j = 0; j < tracks; ++j) {
        std::string trackName = r.bytes(r.template get<std::uint16_t>(), which + " track " + std::to_string(j) + " name");
        const std::string where = which + " track \"" + printable(trackName) + "\"";
        const double a = r.template get<double>(), b = r.template get<double>();
        const auto n = r.template get<std::uint32_t>();
        r.fits(n, sizeof(double), "control points in " + where);
        if (n < 4) throw r.corrupt(where + ": " + std::to_string(n) + " control points, expected at least 4");
        if (!std::isfinite(a) || !std::isfinite(b) || b < a)
            throw r.corrupt(where + ": interval [" + number(a) + ", " + number(b) + "] is not a finite interval");
        Track tr{BSplineLayout(a, b, int(n)), {}};
        tr.control.resize(n);
        for (auto& c : tr.control) c = r.template get<double>();
        if (version >= 2) {
            tr.lo = r.template get<double>();
            tr.hi = r.template get<double>();
            if (!(tr.lo <= tr.hi)) // NaN too
                throw r.corrupt(where + ": range [" + number(tr.lo) + ", " + number(tr.hi) + "], expected lo <= hi");
        }
        s.tracks.emplace_back(std::move(trackName), std::move(tr));
    }
    return s;
}

/// A version 3 block, as its index entry says (offsets from the payload's start).
struct Block {
    std::uint64_t offset = 0, end = 0; ///< its records' bytes
    std::uint64_t first = 0;           ///< its first solid's index in the file
    std::uint32_t count = 0;
    double t0 = 0, t1 = 0;
    std::uint64_t sum = 0;
};

/// What a version 3 file's head and index say, checked against the payload's size and the
/// header's checksum, before any record is read.
struct Index3 {
    std::string metadata;
    std::uint64_t count = 0;
    std::vector<Block> blocks;
    std::uint64_t bytes = 0; ///< of the payload read for it
};

/// Bytes [at, at + n) of the payload, which the caller has checked lie within it.
using Fetch = std::function<std::string(std::uint64_t at, std::size_t n)>;

IoError corruptFile(const std::string& name, const std::string& what)
{
    return IoError(name + ": corrupt solids file (" + what + ")");
}

template <typename T>
T field(const std::string& b, std::size_t at)
{
    T v;
    std::memcpy(&v, b.data() + at, sizeof(T));
    return v;
}

/// The head (metadata, solid and block counts) and the block index of a version 3 payload of
/// `size` bytes, checked: the index's place from the block count, the checksum of the head and
/// the index (`sum`, the header's), then that the blocks tile the records in order, their
/// counts add up, and their intervals are finite. Reads the head and the index alone.
Index3 readIndex3(const Fetch& fetch, std::uint64_t size, std::uint64_t sum, const std::string& name)
{
    Index3 x;
    const IoError past = corruptFile(name, "a record runs past the payload");
    if (size < 4) throw past;
    const auto metaLen = field<std::uint32_t>(fetch(0, 4), 0);
    if (metaLen > size - 4)
        throw corruptFile(name, "metadata of " + std::to_string(metaLen) + " bytes, but only " + std::to_string(size - 4) +
                                    " bytes remain");
    if (size - 4 - metaLen < 16) throw past;
    const std::uint64_t headEnd = 4 + std::uint64_t(metaLen) + 16;
    checkMemory(double(headEnd), name + ": reading the solids file's head");
    const std::string head = fetch(0, std::size_t(headEnd));
    x.count = field<std::uint64_t>(head, 4 + metaLen);
    const auto blocks = field<std::uint64_t>(head, 12 + metaLen);
    const std::uint64_t rest = size - headEnd;
    if (blocks > rest / kBlockEntry)
        throw corruptFile(name, std::to_string(blocks) + " blocks, but only " + std::to_string(rest) + " bytes remain");
    const std::uint64_t indexAt = size - blocks * kBlockEntry;
    checkMemory(double(blocks) * (kBlockEntry + sizeof(Block)), name + ": reading the solids file's index");
    const std::string index = fetch(indexAt, std::size_t(blocks * kBlockEntry));
    if (fnv(index.data(), index.size(), fnv(head.data(), head.size())) != sum)
        throw corruptFile(name, "checksum mismatch");
    x.metadata = head.substr(4, metaLen);
    x.bytes = headEnd + index.size();
    const std::uint64_t records = indexAt - headEnd;
    if (x.count > records / kSolidBytes)
        throw corruptFile(name, std::to_string(x.count) + " solids, but only " + std::to_string(records) + " bytes remain");
    if ((x.count == 0) != (blocks == 0))
        throw corruptFile(name, std::to_string(x.count) + " solids in " + std::to_string(blocks) + " blocks");
    x.blocks.resize(std::size_t(blocks));
    std::uint64_t first = 0;
    for (std::size_t k = 0; k < x.blocks.size(); ++k) {
        Block& b = x.blocks[k];
        const std::size_t e = k * kBlockEntry;
        b.offset = field<std::uint64_t>(index, e);
        b.count = field<std::uint32_t>(index, e + 8);
        b.t0 = field<double>(index, e + 12);
        b.t1 = field<double>(index, e + 20);
        b.sum = field<std::uint64_t>(index, e + 28);
        b.first = first;
        const std::string which = "block " + std::to_string(k) + " of " + std::to_string(blocks);
        // each block ends where the next starts (the last where the index does), so the blocks
        // tile the records once the first starts after the head and none ends before it starts
        if (k == 0 && b.offset != headEnd)
            throw corruptFile(name, which + " starts at byte " + std::to_string(b.offset) + ", expected " +
                                        std::to_string(headEnd));
        if (b.count == 0 || b.count > x.count - first)
            throw corruptFile(name, which + " holds " + std::to_string(b.count) + " solids, expected 1 to " +
                                        std::to_string(x.count - first) + " (the head's " +
                                        std::to_string(x.count) + " less the blocks' before it)");
        if (!std::isfinite(b.t0) || !std::isfinite(b.t1) || b.t1 < b.t0)
            throw corruptFile(name, which + ": interval [" + number(b.t0) + ", " + number(b.t1) +
                                        "] is not a finite interval");
        first += b.count;
        b.end = k + 1 < x.blocks.size() ? field<std::uint64_t>(index, e + kBlockEntry) : indexAt;
        if (b.end < b.offset || (b.end - b.offset) / kSolidBytes < b.count)
            throw corruptFile(name, which + ": " + std::to_string(b.count) + " solids in " +
                                        (b.end < b.offset ? std::string("no") : std::to_string(b.end - b.offset)) +
                                        " bytes");
    }
    if (first != x.count)
        throw corruptFile(name, "the blocks hold " + std::to_string(first) + " solids, the head says " +
                                    std::to_string(x.count));
    return x;
}

/// Block k's records, bytes [begin, begin + its size) of `data` (the whole file, or the block
/// read alone): checked against its checksum, then decoded, each solid handed to `each(index
/// in the file, offset in the payload, solid)`; every solid's interval within the block's,
/// which is theirs exactly, and the records filling the block.
template <typename Each>
void readBlock3(const std::string& data, std::size_t begin, const Index3& x, std::size_t k, const std::string& name,
                Each&& each)
{
    const Block& b = x.blocks[k];
    const std::size_t end = begin + std::size_t(b.end - b.offset);
    const std::string which = "block " + std::to_string(k) + " of " + std::to_string(x.blocks.size());
    if (fnv(data.data() + begin, end - begin) != b.sum) throw corruptFile(name, "checksum mismatch in " + which);
    Reader r(data, begin, end, name);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::uint32_t j = 0; j < b.count; ++j) {
        const std::uint64_t at = r.offset() - begin;
        Solid s = parseSolid(r, 3, b.first + j);
        lo = std::min(lo, s.t0);
        hi = std::max(hi, s.t1);
        each(b.first + j, b.offset + at, std::move(s));
    }
    if (!r.atEnd()) throw r.corrupt(which + " longer than its " + std::to_string(b.count) + " solids");
    if (lo != b.t0 || hi != b.t1)
        throw r.corrupt(which + ": its interval is [" + number(b.t0) + ", " + number(b.t1) + "], its solids' [" +
                        number(lo) + ", " + number(hi) + "]");
}

} // namespace

SolidsFile parseSolids(const std::string& all, const std::string& fileName)
{
    const std::string name = printable(fileName);
    const Head head = parseHead(all.data(), std::min(all.size(), kHeader), all.size(), name);
    SolidsFile f;
    f.version = head.version;
    if (head.version >= 3) {
        const Fetch fetch = [&](std::uint64_t at, std::size_t n) { return all.substr(std::size_t(kHeader + at), n); };
        const Index3 x = readIndex3(fetch, head.size, head.sum, name);
        f.metadata = x.metadata;
        f.solids.reserve(std::size_t(x.count));
        for (std::size_t k = 0; k < x.blocks.size(); ++k) // read in place: the file's bytes are checked whole
            readBlock3(all, std::size_t(kHeader + x.blocks[k].offset), x, k, name,
                       [&](std::uint64_t, std::uint64_t, Solid&& s) { f.solids.push_back(std::move(s)); });
        return f;
    }
    if (checksumFrom(all, kHeader) != head.sum) throw IoError(name + ": corrupt solids file (checksum mismatch)");
    Reader r(all, kHeader, all.size(), name);
    f.metadata = r.bytes(r.get<std::uint32_t>(), "metadata");
    const auto count = r.get<std::uint64_t>();
    r.fits(count, kSolidBytes, "solids");
    f.solids.reserve(std::size_t(count));
    for (std::uint64_t k = 0; k < count; ++k) f.solids.push_back(parseSolid(r, head.version, k));
    if (!r.atEnd()) throw r.corrupt("payload longer than its solids");
    return f;
}

namespace {

/// Reads `n` bytes of an open file from offset `at` into `out`, fewer only where the file ends
/// first; returns how many. Throws IoError "NAME: cannot read WHAT (the system's reason)".
std::size_t readAt(int fd, char* out, std::size_t n, std::uint64_t at, const std::string& name, const std::string& what)
{
    std::size_t got = 0;
    while (got < n) {
        const ssize_t k = ::pread(fd, out + got, n - got, off_t(at + got));
        if (k < 0 && errno == EINTR) continue;
        if (k < 0) throw IoError(name + ": cannot read " + what + " (" + std::strerror(errno) + ")");
        if (k == 0) break;
        got += std::size_t(k);
    }
    return got;
}

/// Exactly `n` bytes of an open file from offset `at`; throws IoError "NAME: cannot read WHAT
/// (the system's reason)", or "NAME: SHORT" where the file ends first.
std::string readExactly(int fd, std::uint64_t at, std::size_t n, const std::string& name, const std::string& what,
                        const std::string& shortWhy)
{
    std::string b(n, '\0');
    if (readAt(fd, b.data(), n, at, name, what) < n) throw IoError(name + ": " + shortWhy);
    return b;
}

/// Reads the payload [begin, end) of an open file front to back through a buffer, as Reader
/// reads bytes in memory, hashing every byte it reads (fnv1a64 of the payload once at the end).
class StreamReader {
public:
    StreamReader(int fd, std::uint64_t begin, std::uint64_t end, std::string name)
        : mFd(fd), mFile(begin), mEnd(end), mName(std::move(name)), mBuf(std::size_t(1) << 20)
    {
    }
    template <typename T>
    T get()
    {
        if (sizeof(T) > remaining()) throw corrupt("a record runs past the payload");
        T v;
        take(reinterpret_cast<char*>(&v), sizeof(T));
        return v;
    }
    std::string bytes(std::uint64_t n, const std::string& what)
    {
        if (n > remaining())
            throw corrupt(what + " of " + std::to_string(n) + " bytes, but only " + std::to_string(remaining()) +
                          " bytes remain");
        std::string s(std::size_t(n), '\0');
        take(s.data(), s.size());
        return s;
    }
    void fits(std::uint64_t count, std::size_t each, const std::string& what) const
    {
        if (count > remaining() / each)
            throw corrupt(std::to_string(count) + " " + what + ", but only " + std::to_string(remaining()) +
                          " bytes remain");
    }
    /// Bytes of the payload not yet taken.
    std::uint64_t remaining() const { return mEnd - offset(); }
    /// The file offset of the next byte taken.
    std::uint64_t offset() const { return mFile - (mLen - mPos); }
    IoError corrupt(const std::string& what) const { return IoError(mName + ": corrupt solids file (" + what + ")"); }
    /// fnv1a64 of the payload's bytes read so far (all of them once drained).
    std::uint64_t hash() const { return mHash; }
    /// Reads (and hashes) the rest of the payload.
    void drain()
    {
        mPos = mLen;
        while (mFile < mEnd) {
            fill();
            mPos = mLen;
        }
    }

private:
    int mFd;
    std::uint64_t mFile, mEnd; ///< the file offset after the buffer's bytes; the payload's end
    std::string mName;
    std::vector<char> mBuf;
    std::size_t mPos = 0, mLen = 0;
    std::uint64_t mHash = 1469598103934665603ull;
    void take(char* out, std::size_t n)
    {
        while (n > 0) {
            if (mPos == mLen) fill();
            const std::size_t k = std::min(n, mLen - mPos);
            std::memcpy(out, mBuf.data() + mPos, k);
            mPos += k;
            out += k;
            n -= k;
        }
    }
    void fill()
    {
        const std::size_t want = std::size_t(std::min<std::uint64_t>(mBuf.size(), mEnd - mFile));
        const std::size_t got = readAt(mFd, mBuf.data(), want, mFile, mName, "the solids file");
        if (got < want) throw IoError(mName + ": truncated solids file (it shrank while being read)");
        for (std::size_t i = 0; i < got; ++i) {
            mHash ^= static_cast<unsigned char>(mBuf[i]);
            mHash *= 1099511628211ull;
        }
        mFile += got;
        mPos = 0;
        mLen = got;
    }
};

float below(double v)
{
    float f = float(v);
    if (double(f) > v) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
    return f;
}

float above(double v)
{
    float f = float(v);
    if (double(f) < v) f = std::nextafter(f, std::numeric_limits<float>::infinity());
    return f;
}

/// Reads the payload after the header through `r` (Reader over bytes held, StreamReader over
/// the file): the metadata, then every solid, keeping each one's record offset and interval
/// widened outward to floats. Throws what parseSolids throws for the same bytes.
template <typename R, typename Entry>
void indexPayload(R& r, std::uint32_t version, const std::string& name, std::string& metadata, std::vector<Entry>& index)
{
    metadata = r.bytes(r.template get<std::uint32_t>(), "metadata");
    const auto count = r.template get<std::uint64_t>();
    r.fits(count, kSolidBytes, "solids");
    if (count > std::numeric_limits<std::uint32_t>::max())
        throw IoError(name + ": " + std::to_string(count) + " solids (at most 4294967295 are read a few at a time)");
    checkMemory(double(count) * sizeof(Entry), name + ": indexing the solids file");
    index.reserve(std::size_t(count));
    for (std::uint64_t k = 0; k < count; ++k) {
        const std::uint64_t at = r.offset();
        const Solid s = parseSolid(r, version, k);
        index.push_back({at, below(s.t0), above(s.t1)});
    }
    if (r.remaining() != 0) throw r.corrupt("payload longer than its solids");
}

} // namespace

struct SolidsReader::Impl {
    std::string path, name, metadata;
    int fd = -1;
    std::uint32_t version = 0;
    std::uint64_t count = 0;
    struct Entry {
        std::uint64_t offset; ///< of its record in the file; its end is the next entry's offset (or its part's end)
        float t0, t1;
    };
    /// The entries of block k (index3.blocks[k]) while it is held.
    struct Part {
        bool loaded = false;
        std::vector<Entry> entries;
    };
    /// The head and the blocks: a version 3 file's index, or for versions 1 and 2 (indexed
    /// whole when opened) one block of every solid over all time.
    Index3 index3;
    bool held = false; ///< the whole file is in `bytes` (at most holdBytes): read() decodes from it
    bool lazy = false; ///< version 3, not held: a block is read when a solid of it is asked for
    std::string bytes;
    mutable std::mutex mutex; ///< guards what follows
    mutable std::vector<Part> parts;
    mutable std::uint64_t bytesRead = 0;
    ~Impl()
    {
        if (fd >= 0) ::close(fd);
    }
    /// The part that holds solid i (i < count).
    std::size_t partOf(std::uint64_t i) const
    {
        const auto& blocks = index3.blocks;
        const auto it = std::upper_bound(blocks.begin(), blocks.end(), i,
                                         [](std::uint64_t v, const Block& b) { return v < b.first; });
        return std::size_t(it - blocks.begin()) - 1;
    }
    /// Reads (lazy) or decodes (held) block k and keeps its entries. Throws IoError naming the
    /// file for a block that fails its checks (readSolids' messages) or cannot be read.
    void load(std::size_t k) const
    {
        Part& p = parts[k];
        if (p.loaded) return;
        const Block& b = index3.blocks[k];
        const std::size_t n = std::size_t(b.end - b.offset);
        std::string block; // held: decoded from `bytes` in place
        if (!held) {
            checkMemory(double(n), name + ": reading block " + std::to_string(k) + " of the solids file");
            block = readExactly(fd, kHeader + b.offset, n, name, "the solids file",
                                "cannot read block " + std::to_string(k) + " (the file shrank since it was opened)");
            bytesRead += n;
        }
        p.entries.reserve(b.count);
        readBlock3(held ? bytes : block, held ? std::size_t(kHeader + b.offset) : 0, index3, k, name,
                   [&](std::uint64_t, std::uint64_t at, Solid&& s) { p.entries.push_back({kHeader + at, below(s.t0), above(s.t1)}); });
        p.loaded = true;
    }
    void drop(std::size_t k) const
    {
        parts[k].loaded = false;
        std::vector<Entry>().swap(parts[k].entries);
    }
    /// Solid i's entry (its interval widened to floats), its block read if need be; throws
    /// std::out_of_range past the last.
    Entry interval(std::size_t i) const
    {
        if (i >= count) throw std::out_of_range(name + ": solid " + std::to_string(i) + " of " + std::to_string(count));
        const std::lock_guard<std::mutex> lock(mutex);
        std::uint64_t end = 0;
        return entry(i, end);
    }
    const Entry& entry(std::uint64_t i, std::uint64_t& end) const
    {
        const std::size_t k = partOf(i);
        load(k);
        const Part& p = parts[k];
        const std::size_t j = std::size_t(i - index3.blocks[k].first);
        end = j + 1 < p.entries.size() ? p.entries[j + 1].offset : kHeader + index3.blocks[k].end;
        return p.entries[j];
    }
};

SolidsReader::SolidsReader(const std::string& path, std::uint64_t holdBytes) : mImpl(std::make_unique<Impl>())
{
    Impl& m = *mImpl;
    m.path = path;
    m.name = printable(path);
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0 && errno == ENOENT) throw IoError(m.name + ": no such file (expected a solids file)");
    requireRegularFile(path, "solids");
    m.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (m.fd < 0) throw IoError(m.name + ": cannot open the solids file (" + std::strerror(errno) + ")");
    if (::fstat(m.fd, &st) != 0 || !S_ISREG(st.st_mode)) // replaced between the check and the open
        throw IoError(m.name + ": not a regular file (expected a solids file)");
    const std::uint64_t fileSize = std::uint64_t(st.st_size);
    char head[kHeader];
    const std::size_t have = readAt(m.fd, head, kHeader, 0, m.name, "the solids file");
    const Head h = parseHead(head, have, fileSize, m.name);
    m.version = h.version;
    const std::uint64_t endOffset = kHeader + h.size;
    const IoError badSum(m.name + ": corrupt solids file (checksum mismatch)");
    const auto tooMany = [&](std::uint64_t count) {
        if (count > std::numeric_limits<std::uint32_t>::max())
            throw IoError(m.name + ": " + std::to_string(count) + " solids (at most 4294967295 are read a few at a time)");
    };
    // version 3: its head and block index, through `fetch`; its blocks' parts, none loaded
    const auto openIndex3 = [&](const Fetch& fetch, const Head& hd) {
        m.index3 = readIndex3(fetch, hd.size, hd.sum, m.name);
        tooMany(m.index3.count);
        m.metadata = m.index3.metadata;
        m.count = m.index3.count;
        m.parts.resize(m.index3.blocks.size());
    };
    // versions 1 and 2: one block of every solid over all time, indexed now (the file ends
    // at `end`)
    const auto oneBlock = [&](std::vector<Impl::Entry>&& entries, std::uint64_t end) {
        m.count = entries.size();
        if (m.count == 0) return;
        Block all;
        all.end = end - kHeader;
        all.count = std::uint32_t(m.count); // at most 2^32 - 1: indexPayload checks
        all.t0 = -std::numeric_limits<double>::infinity();
        all.t1 = std::numeric_limits<double>::infinity();
        m.index3.blocks = {all};
        m.parts.resize(1);
        m.parts[0].loaded = true;
        m.parts[0].entries = std::move(entries);
    };
    if (fileSize <= holdBytes) {
        // small: read once and kept, checked in readSolids' order (parseSolids: the header of
        // the bytes read, then the checksum, then the records), so every message is its own
        checkMemory(double(fileSize), m.name + ": reading the solids file");
        m.bytes.resize(std::size_t(fileSize));
        // shrunk since fstat: the header below names what is missing
        m.bytes.resize(readAt(m.fd, m.bytes.data(), m.bytes.size(), 0, m.name, "the solids file"));
        m.bytesRead = m.bytes.size();
        const Head hb = parseHead(m.bytes.data(), std::min(m.bytes.size(), kHeader), m.bytes.size(), m.name);
        m.version = hb.version;
        m.held = true;
        ::close(m.fd);
        m.fd = -1;
        if (hb.version >= 3) {
            openIndex3([&](std::uint64_t at, std::size_t n) { return m.bytes.substr(std::size_t(kHeader + at), n); }, hb);
            checkMemory(double(m.count) * sizeof(Impl::Entry), m.name + ": indexing the solids file");
            for (std::size_t k = 0; k < m.parts.size(); ++k) m.load(k);
            return;
        }
        if (checksumFrom(m.bytes, kHeader) != hb.sum) throw badSum;
        Reader r(m.bytes, kHeader, m.bytes.size(), m.name);
        std::vector<Impl::Entry> entries;
        indexPayload(r, hb.version, m.name, m.metadata, entries);
        oneBlock(std::move(entries), m.bytes.size());
        return;
    }
    if (h.version >= 3) {
        // large: the head and the index now, each block when a solid of it is asked for
        m.lazy = true;
        m.bytesRead = kHeader;
        openIndex3(
            [&](std::uint64_t at, std::size_t n) {
                return readExactly(m.fd, kHeader + at, n, m.name, "the solids file", "truncated solids file (it shrank while being read)");
            },
            h);
        m.bytesRead += m.index3.bytes;
        return;
    }
    StreamReader r(m.fd, kHeader, endOffset, m.name);
    std::vector<Impl::Entry> entries;
    try {
        indexPayload(r, h.version, m.name, m.metadata, entries);
    } catch (const IoError&) {
        // what readSolids says, which checks the checksum first: a flipped byte is a checksum
        // mismatch, whatever it made of the record it fell in
        r.drain();
        if (r.hash() != h.sum) throw badSum;
        throw;
    }
    if (r.hash() != h.sum) throw badSum;
    m.bytesRead = endOffset;
    oneBlock(std::move(entries), endOffset);
}

SolidsReader::~SolidsReader() = default;

const std::string& SolidsReader::path() const { return mImpl->path; }
const std::string& SolidsReader::metadata() const { return mImpl->metadata; }
std::uint32_t SolidsReader::version() const { return mImpl->version; }
std::size_t SolidsReader::size() const { return std::size_t(mImpl->count); }

std::pair<double, double> SolidsReader::span() const
{
    const Impl& m = *mImpl;
    if (m.count == 0) return {0, -1};
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    if (m.version >= 3) { // (versions 1 and 2: one block over all time)
        for (const Block& b : m.index3.blocks) {
            lo = std::min(lo, b.t0);
            hi = std::max(hi, b.t1);
        }
        return {lo, hi};
    }
    const std::lock_guard<std::mutex> lock(m.mutex);
    for (const auto& e : m.parts[0].entries) { // versions 1 and 2: indexed whole when opened
        lo = std::min(lo, double(e.t0));
        hi = std::max(hi, double(e.t1));
    }
    return {lo, hi};
}

std::uint64_t SolidsReader::bytesRead() const
{
    const std::lock_guard<std::mutex> lock(mImpl->mutex);
    return mImpl->bytesRead;
}

float SolidsReader::t0(std::size_t i) const { return mImpl->interval(i).t0; }
float SolidsReader::t1(std::size_t i) const { return mImpl->interval(i).t1; }

std::vector<std::uint32_t> SolidsReader::meeting(double a, double b) const
{
    std::vector<std::uint32_t> out;
    if (!(a <= b)) return out; // NaN too
    const Impl& m = *mImpl;
    const std::lock_guard<std::mutex> lock(m.mutex);
    for (std::size_t k = 0; k < m.parts.size(); ++k) {
        const Impl::Part& p = m.parts[k];
        const Block& blk = m.index3.blocks[k];
        if (!(blk.t0 <= b && blk.t1 >= a)) {
            if (m.lazy && p.loaded) m.drop(k); // passed (a render moves on in time): read again if asked
            continue;
        }
        m.load(k);
        for (std::size_t j = 0; j < p.entries.size(); ++j)
            if (double(p.entries[j].t0) <= b && double(p.entries[j].t1) >= a) out.push_back(std::uint32_t(blk.first + j));
    }
    return out;
}

Solid SolidsReader::read(std::size_t i) const
{
    const Impl& m = *mImpl;
    if (i >= m.count)
        throw ValueError(m.name + ": solid " + std::to_string(i) + " of " + std::to_string(m.count) + " asked for");
    std::uint64_t begin = 0, end = 0;
    {
        const std::lock_guard<std::mutex> lock(m.mutex);
        begin = m.entry(i, end).offset;
    }
    if (m.held) {
        Reader r(m.bytes, std::size_t(begin), std::size_t(end), m.name);
        return parseSolid(r, m.version, i); // checked whole when opened
    }
    const std::string what = "solid " + std::to_string(i);
    const std::string rec = readExactly(m.fd, begin, std::size_t(end - begin), m.name, what,
                                        "cannot read " + what + " (the file shrank since it was opened)");
    {
        const std::lock_guard<std::mutex> lock(m.mutex);
        m.bytesRead += rec.size();
    }
    Reader r(rec, 0, rec.size(), m.name);
    Solid s = parseSolid(r, m.version, i);
    if (!r.atEnd()) throw r.corrupt("solid " + std::to_string(i) + " changed since the file was opened");
    return s;
}

SolidsFile readSolids(const std::string& path)
{
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0 && errno == ENOENT)
        throw IoError(printable(path) + ": no such file (expected a solids file)");
    requireRegularFile(path, "solids");
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) throw IoError(printable(path) + ": cannot read the solids file (" + ec.message() + ")");
    // the bytes, and the solids decoded from them: a solid or track takes at most about twice
    // its bytes in memory (the counts are checked against the bytes, so no more than that)
    checkMemory(3.5 * double(size), printable(path) + ": reading the solids file");
    return parseSolids(readInputFile(path, std::size_t(size), "solids"), path);
}

} // namespace cubist::solids
