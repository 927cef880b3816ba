// Raw-sample layouts (--raw-shape, --raw-type, --raw-header against the file's size):
// volume::checkRawLayout. Bytes 0-11: three sizes, 12-19: header bytes, 20-27: file size,
// the rest: the type name.
#include "fuzz_common.h"

#include <cubist/volume/precheck.h>

#include <cstring>

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size)
{
    if (size < 28) return 0;
    cubist::volume::RawLayout L;
    std::int32_t shape[3];
    std::memcpy(shape, data, 12);
    for (int i = 0; i < 3; ++i) L.shape[i] = shape[i];
    std::memcpy(&L.headerBytes, data + 12, 8);
    std::uint64_t fileSize = 0;
    std::memcpy(&fileSize, data + 20, 8);
    L.type.assign(reinterpret_cast<const char*>(data + 28), size - 28);
    cubist::fuzz::expectOnlyCubistErrors([&] { cubist::volume::checkRawLayout(L, fileSize, "fuzz.raw"); });
    return 0;
}
