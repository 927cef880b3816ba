#include <cubist/core/atomic_file.h>
#include <cubist/core/error.h>
#include <cubist/core/hash.h>
#include <cubist/solids/solids_file.h>

#include <cstring>
#include <filesystem>
#include <fstream>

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

class Reader {
public:
    Reader(const std::string& data, std::string path) : mData(data), mPath(std::move(path)) {}
    template <typename T>
    T get()
    {
        need(sizeof(T));
        T v;
        std::memcpy(&v, mData.data() + mPos, sizeof(T));
        mPos += sizeof(T);
        return v;
    }
    std::string bytes(std::size_t n)
    {
        need(n);
        std::string s = mData.substr(mPos, n);
        mPos += n;
        return s;
    }
    bool atEnd() const { return mPos == mData.size(); }

private:
    const std::string& mData;
    std::string mPath;
    std::size_t mPos = 0;
    void need(std::size_t n) const
    {
        if (mPos + n > mData.size()) throw IoError(mPath + ": corrupt solids file (a record runs past the payload)");
    }
};

} // namespace

void writeSolids(const SolidsFile& f, const std::string& path)
{
    std::string payload;
    put<std::uint32_t>(payload, std::uint32_t(f.metadata.size()));
    payload += f.metadata;
    put<std::uint64_t>(payload, f.solids.size());
    for (const Solid& s : f.solids) {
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
        }
    }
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

SolidsFile readSolids(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": no such file");
    std::string all((std::istreambuf_iterator<char>(in)), {});
    constexpr std::size_t kHeader = 8 + 4 + 4 + 8 + 8;
    if (all.size() < 8 || std::memcmp(all.data(), kMagic, 8) != 0)
        throw IoError(path + ": not a cubist solids file (expected the magic CBSOLIDS)");
    if (all.size() < kHeader) throw IoError(path + ": truncated solids file (header incomplete)");
    Reader h(all, path);
    h.bytes(8);
    const auto version = h.get<std::uint32_t>();
    if (version > kSolidsFormatVersion)
        throw IoError(path + ": solids file of format version " + std::to_string(version) +
                      " was written by a newer cubist; this build reads version " +
                      std::to_string(kSolidsFormatVersion));
    h.get<std::uint32_t>();
    const auto size = h.get<std::uint64_t>();
    const auto sum = h.get<std::uint64_t>();
    if (all.size() - kHeader < size)
        throw IoError(path + ": truncated solids file (" + std::to_string(all.size() - kHeader) + " of " +
                      std::to_string(size) + " payload bytes)");
    if (all.size() - kHeader > size) throw IoError(path + ": corrupt solids file (bytes after the payload)");
    const std::string payload = all.substr(kHeader);
    if (fnv1a64(payload) != sum) throw IoError(path + ": corrupt solids file (checksum mismatch)");
    Reader r(payload, path);
    SolidsFile f;
    f.metadata = r.bytes(r.get<std::uint32_t>());
    const auto count = r.get<std::uint64_t>();
    try {
    for (std::uint64_t k = 0; k < count; ++k) {
        Solid s;
        const auto kind = r.get<std::uint8_t>();
        if (kind > 2) throw IoError(path + ": corrupt solids file (solid kind " + std::to_string(kind) + ")");
        s.kind = SolidKind(kind);
        s.id = r.get<std::uint64_t>();
        s.t0 = r.get<double>();
        s.t1 = r.get<double>();
        const auto tracks = r.get<std::uint32_t>();
        for (std::uint32_t j = 0; j < tracks; ++j) {
            std::string name = r.bytes(r.get<std::uint16_t>());
            const double a = r.get<double>(), b = r.get<double>();
            const auto n = r.get<std::uint32_t>();
            Track tr{BSplineLayout(a, b, int(n)), {}};
            tr.control.resize(n);
            for (auto& c : tr.control) c = r.get<double>();
            s.tracks.emplace_back(std::move(name), std::move(tr));
        }
        f.solids.push_back(std::move(s));
    }
    } catch (const ValueError& e) {
        throw IoError(path + ": corrupt solids file (" + e.what() + ")");
    }
    if (!r.atEnd()) throw IoError(path + ": corrupt solids file (payload longer than its solids)");
    return f;
}

} // namespace cubist::solids
