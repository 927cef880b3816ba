// Style files (JSON): style::parseStyleParams, then writing the result back and reading it
// again must give the same file (the reader and writer agree on every key).
#include "fuzz_common.h"

#include <cubist/style/params.h>

extern "C" int LLVMFuzzerTestOneInput(const unsigned char* data, std::size_t size)
{
    const std::string text(reinterpret_cast<const char*>(data), size);
    cubist::fuzz::expectOnlyCubistErrors([&] {
        const auto p = cubist::style::parseStyleParams(text, "fuzz.json");
        const std::string once = cubist::style::toJson(p);
        const std::string twice = cubist::style::toJson(cubist::style::parseStyleParams(once, "again.json"));
        if (once != twice) {
            std::fprintf(stderr, "fuzz: style file does not round-trip\n");
            std::abort();
        }
    });
    return 0;
}
