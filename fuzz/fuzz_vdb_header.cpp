// .vdb structure before OpenVDB sees it: volume::checkVdbHeader over the whole input as the
// file, and over its first 1024 bytes as a prefix of a larger file (what the loader reads).
#include "fuzz_common.h"

#include <cubist/volume/precheck.h>

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size)
{
    cubist::fuzz::expectOnlyCubistErrors([&] { cubist::volume::checkVdbHeader(data, size, size, "fuzz.vdb"); });
    if (size > 1024)
        cubist::fuzz::expectOnlyCubistErrors([&] { cubist::volume::checkVdbHeader(data, 1024, size, "fuzz.vdb"); });
    return 0;
}
