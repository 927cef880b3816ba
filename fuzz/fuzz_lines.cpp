// Cutting-line files (JSON): solids::parseCuttingLines on a 64x48 frame.
#include "fuzz_common.h"

#include <cubist/solids/shards.h>

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size)
{
    const std::string text(reinterpret_cast<const char*>(data), size);
    cubist::fuzz::expectOnlyCubistErrors([&] { cubist::solids::parseCuttingLines(text, "fuzz.json", 64, 48); });
    return 0;
}
