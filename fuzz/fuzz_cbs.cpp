// Solids files (.cbs): solids::parseSolids. Most inputs are taken as a payload and given a
// valid header and checksums first, so that the fuzzer explores the records and the block
// index rather than the checksums: the input's first byte picks the version (1, 2 or 3; for
// version 3 each block's checksum, where the index places it within the payload, is made
// right too, then the header's over the head and the index). An input starting with 'C' is
// parsed as a whole file, header included.
#include "fuzz_common.h"

#include <cubist/core/hash.h>
#include <cubist/solids/solids_file.h>

#include <cstring>

namespace {
template <typename T>
void put(std::string& out, T v)
{
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out.append(b, sizeof(T));
}

template <typename T>
bool get(const std::string& s, std::uint64_t at, T& v)
{
    if (at > s.size() || s.size() - at < sizeof(T)) return false;
    std::memcpy(&v, s.data() + at, sizeof(T));
    return true;
}

/// The header's checksum of version 3 payload `p`, after making its blocks' checksums right
/// where its head and index can be found (else the whole payload's: it is refused anyway).
std::uint64_t fixVersion3(std::string& p)
{
    std::uint32_t metaLen = 0;
    std::uint64_t blocks = 0;
    if (!get(p, 0, metaLen)) return cubist::fnv1a64(p);
    const std::uint64_t headEnd = 4 + std::uint64_t(metaLen) + 16;
    if (headEnd > p.size() || !get(p, headEnd - 8, blocks) || blocks > (p.size() - headEnd) / 36)
        return cubist::fnv1a64(p);
    const std::uint64_t indexAt = p.size() - 36 * blocks;
    for (std::uint64_t k = 0; k < blocks; ++k) {
        std::uint64_t a = 0, b = indexAt;
        get(p, indexAt + 36 * k, a);
        if (k + 1 < blocks) get(p, indexAt + 36 * (k + 1), b);
        if (a <= b && b <= indexAt) {
            const std::uint64_t sum = cubist::fnv1a64(p.substr(std::size_t(a), std::size_t(b - a)));
            std::memcpy(&p[std::size_t(indexAt + 36 * k + 28)], &sum, 8);
        }
    }
    return cubist::fnv1a64(p.substr(0, std::size_t(headEnd)) + p.substr(std::size_t(indexAt)));
}
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size)
{
    const std::string in(reinterpret_cast<const char*>(data), size);
    std::string file;
    if (!in.empty() && in[0] == 'C') {
        file = in;
    } else if (!in.empty()) {
        const std::uint32_t version = std::uint32_t(static_cast<unsigned char>(in[0]) % 3) + 1;
        std::string payload = in.substr(1);
        const std::uint64_t sum = version >= 3 ? fixVersion3(payload) : cubist::fnv1a64(payload);
        file = "CBSOLIDS";
        put<std::uint32_t>(file, version);
        put<std::uint32_t>(file, 0);
        put<std::uint64_t>(file, payload.size());
        put<std::uint64_t>(file, sum);
        file += payload;
    }
    cubist::fuzz::expectOnlyCubistErrors([&] { cubist::solids::parseSolids(file, "fuzz.cbs"); });
    return 0;
}
