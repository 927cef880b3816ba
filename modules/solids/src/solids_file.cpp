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
#include <optional>
#include <sstream>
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

/// fnv1a64 of s[begin..] without copying it.
std::uint64_t checksumFrom(const std::string& s, std::size_t begin)
{
    std::uint64_t h = 1469598103934665603ull;
    for (std::size_t i = begin; i < s.size(); ++i) {
        h ^= static_cast<unsigned char>(s[i]);
        h *= 1099511628211ull;
    }
    return h;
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

/// The payload's head: the metadata and the solid count.
void appendHead(std::string& payload, const std::string& metadata, std::uint64_t count)
{
    put<std::uint32_t>(payload, std::uint32_t(metadata.size()));
    payload += metadata;
    put<std::uint64_t>(payload, count);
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
    m.index.push_back({s.id, m.spilled});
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
    Fd in(m.spill->tempPath(), m.path, O_RDONLY);
    Fd o(m.out.tempPath(), m.path, O_WRONLY | O_CREAT | O_TRUNC);
    std::string head(kMagic, 8);
    put<std::uint32_t>(head, kSolidsFormatVersion);
    put<std::uint32_t>(head, 0);
    put<std::uint64_t>(head, 0); // payload size and checksum, once known
    put<std::uint64_t>(head, 0);
    o.write(head.data(), head.size());
    std::string payload;
    appendHead(payload, m.metadata, m.index.size());
    std::uint64_t h = 1469598103934665603ull, size = 0;
    auto hash = [&](const std::string& b) {
        for (const char c : b) {
            h ^= static_cast<unsigned char>(c);
            h *= 1099511628211ull;
        }
        size += b.size();
    };
    // records copied in id order, a few MB at a time
    constexpr std::size_t kFlush = std::size_t(4) << 20;
    std::string rec;
    for (const std::size_t i : order) {
        rec.resize(std::size_t(length[i]));
        in.pread(rec.data(), rec.size(), off_t(m.index[i].offset));
        payload += rec;
        if (payload.size() >= kFlush) {
            hash(payload);
            o.write(payload.data(), payload.size());
            payload.clear();
        }
    }
    hash(payload);
    o.write(payload.data(), payload.size());
    std::string sizes;
    put<std::uint64_t>(sizes, size);
    put<std::uint64_t>(sizes, h);
    o.pwrite(sizes.data(), sizes.size(), 16);
    o.close();
    m.out.commit();
    m.finished = true;
    m.spill.reset();
}

void writeSolids(const SolidsFile& f, const std::string& path)
{
    std::string payload;
    appendHead(payload, f.metadata, f.solids.size());
    for (const Solid& s : f.solids) appendSolid(payload, s, path);
    std::string file(kMagic, 8);
    put<std::uint32_t>(file, kSolidsFormatVersion);
    put<std::uint32_t>(file, 0);
    put<std::uint64_t>(file, payload.size());
    put<std::uint64_t>(file, fnv1a64(payload));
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

} // namespace

SolidsFile parseSolids(const std::string& all, const std::string& fileName)
{
    const std::string name = printable(fileName);
    const Head head = parseHead(all.data(), std::min(all.size(), kHeader), all.size(), name);
    if (checksumFrom(all, kHeader) != head.sum) throw IoError(name + ": corrupt solids file (checksum mismatch)");
    Reader r(all, kHeader, all.size(), name);
    SolidsFile f;
    f.version = head.version;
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
    struct Entry {
        std::uint64_t offset; ///< of its record; its end is the next entry's offset (or endOffset)
        float t0, t1;
    };
    std::vector<Entry> index;
    std::uint64_t endOffset = 0;
    bool held = false; ///< the whole file is in `bytes` (at most holdBytes): read() decodes from it
    std::string bytes;
    ~Impl()
    {
        if (fd >= 0) ::close(fd);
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
    m.endOffset = kHeader + h.size;
    const IoError badSum(m.name + ": corrupt solids file (checksum mismatch)");
    if (fileSize <= holdBytes) {
        // small: read once and kept, checked in readSolids' order (parseSolids: the header of
        // the bytes read, then the checksum, then the records), so every message is its own
        checkMemory(double(fileSize), m.name + ": reading the solids file");
        m.bytes.resize(std::size_t(fileSize));
        // shrunk since fstat: the header below names what is missing
        m.bytes.resize(readAt(m.fd, m.bytes.data(), m.bytes.size(), 0, m.name, "the solids file"));
        const Head hb = parseHead(m.bytes.data(), std::min(m.bytes.size(), kHeader), m.bytes.size(), m.name);
        if (checksumFrom(m.bytes, kHeader) != hb.sum) throw badSum;
        m.version = hb.version;
        m.endOffset = m.bytes.size();
        Reader r(m.bytes, kHeader, m.bytes.size(), m.name);
        indexPayload(r, hb.version, m.name, m.metadata, m.index);
        m.held = true;
        ::close(m.fd);
        m.fd = -1;
        return;
    }
    StreamReader r(m.fd, kHeader, m.endOffset, m.name);
    try {
        indexPayload(r, h.version, m.name, m.metadata, m.index);
    } catch (const IoError&) {
        // what readSolids says, which checks the checksum first: a flipped byte is a checksum
        // mismatch, whatever it made of the record it fell in
        r.drain();
        if (r.hash() != h.sum) throw badSum;
        throw;
    }
    if (r.hash() != h.sum) throw badSum;
}

SolidsReader::~SolidsReader() = default;

const std::string& SolidsReader::path() const { return mImpl->path; }
const std::string& SolidsReader::metadata() const { return mImpl->metadata; }
std::uint32_t SolidsReader::version() const { return mImpl->version; }
std::size_t SolidsReader::size() const { return mImpl->index.size(); }
float SolidsReader::t0(std::size_t i) const { return mImpl->index.at(i).t0; }
float SolidsReader::t1(std::size_t i) const { return mImpl->index.at(i).t1; }

std::vector<std::uint32_t> SolidsReader::meeting(double a, double b) const
{
    std::vector<std::uint32_t> out;
    if (!(a <= b)) return out; // NaN too
    const auto& ix = mImpl->index;
    for (std::size_t i = 0; i < ix.size(); ++i)
        if (double(ix[i].t0) <= b && double(ix[i].t1) >= a) out.push_back(std::uint32_t(i));
    return out;
}

Solid SolidsReader::read(std::size_t i) const
{
    const Impl& m = *mImpl;
    if (i >= m.index.size())
        throw ValueError(m.name + ": solid " + std::to_string(i) + " of " + std::to_string(m.index.size()) + " asked for");
    const std::uint64_t begin = m.index[i].offset, end = i + 1 < m.index.size() ? m.index[i + 1].offset : m.endOffset;
    if (m.held) {
        Reader r(m.bytes, std::size_t(begin), std::size_t(end), m.name);
        return parseSolid(r, m.version, i); // checked whole when opened
    }
    std::string rec(std::size_t(end - begin), '\0');
    const std::string what = "solid " + std::to_string(i);
    if (readAt(m.fd, rec.data(), rec.size(), begin, m.name, what) < rec.size())
        throw IoError(m.name + ": cannot read " + what + " (the file shrank since it was opened)");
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
