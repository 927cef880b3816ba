// Solids files (.cbs): solids::parseSolids. Most inputs are taken as a payload and given a
// valid header and checksum first, so that the fuzzer explores the records rather than the
// checksum; an input starting with 'C' is parsed as a whole file, header included.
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
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size)
{
    const std::string in(reinterpret_cast<const char*>(data), size);
    std::string file;
    if (!in.empty() && in[0] == 'C') {
        file = in;
    } else {
        file = "CBSOLIDS";
        put<std::uint32_t>(file, cubist::solids::kSolidsFormatVersion);
        put<std::uint32_t>(file, 0);
        put<std::uint64_t>(file, in.size());
        put<std::uint64_t>(file, cubist::fnv1a64(in));
        file += in;
    }
    cubist::fuzz::expectOnlyCubistErrors([&] { cubist::solids::parseSolids(file, "fuzz.cbs"); });
    return 0;
}
