#include "bench_env.h"

#include <cstdlib>
#include <filesystem>
#include <iostream>

namespace cubist::bench {

int benchFrames()
{
    const char* s = std::getenv("CUBIST_BENCH_FRAMES");
    if (!s || !*s) return 300;
    char* end = nullptr;
    const long n = std::strtol(s, &end, 10);
    if (*end != '\0' || n < 8 || n > 100000)
        fail(std::string("CUBIST_BENCH_FRAMES=") + s + ": expected a whole number of frames >= 8");
    return int(n);
}

std::string benchDir()
{
    std::string dir;
    if (const char* s = std::getenv("CUBIST_BENCH_DIR"); s && *s) {
        dir = s;
    } else {
        const char* user = std::getenv("USER");
        dir = std::string("/tmp/cubist-bench-") + (user && *user ? user : "user");
    }
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) fail(dir + ": cannot create the benchmark folder (" + ec.message() + ")");
    return dir;
}

void fail(const std::string& what)
{
    std::cerr << "bench: FAILED: " << what << std::endl;
    std::exit(2);
}

} // namespace cubist::bench
