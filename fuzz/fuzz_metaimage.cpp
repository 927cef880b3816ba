// MetaImage headers (.mhd, .mha) before VTK sees them: volume::checkMetaImageHeader, with the
// data size taken from the input's last 8 bytes.
#include "fuzz_common.h"

#include <cubist/volume/precheck.h>

#include <cstring>

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size)
{
    std::uint64_t available = 125000;
    std::string text(reinterpret_cast<const char*>(data), size);
    if (size >= 8) {
        std::memcpy(&available, data + size - 8, 8);
        text.resize(size - 8);
    }
    cubist::fuzz::expectOnlyCubistErrors([&] { cubist::volume::checkMetaImageHeader(text, "fuzz.mhd", available); });
    return 0;
}
