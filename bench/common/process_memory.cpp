#include "process_memory.h"

#include "bench_env.h"

#include <cstdio>
#include <fstream>
#include <sys/resource.h>
#include <unistd.h>

#ifndef CUBIST_PEAK_RSS_TOOL
#error "CUBIST_PEAK_RSS_TOOL must name the peak_rss program (bench/CMakeLists.txt sets it)"
#endif

namespace cubist::bench {

std::int64_t peakRssBytes()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return std::int64_t(u.ru_maxrss) * 1024; // kilobytes on Linux
}

std::int64_t currentRssBytes()
{
    std::ifstream statm("/proc/self/statm");
    std::int64_t pages = 0, resident = 0;
    statm >> pages >> resident;
    return resident * std::int64_t(sysconf(_SC_PAGESIZE));
}

namespace {

/// Quotes for /bin/sh (popen): single quotes, with embedded ones closed and escaped.
std::string shellQuote(const std::string& s)
{
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

} // namespace

ChildRun runChild(const std::vector<std::string>& argv)
{
    std::string cmd = shellQuote(CUBIST_PEAK_RSS_TOOL);
    std::string shown;
    for (const auto& a : argv) {
        cmd += " " + shellQuote(a);
        shown += (shown.empty() ? "" : " ") + a;
    }
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) fail("cannot start " + shown);
    long long bytes = 0;
    double seconds = 0;
    int code = -1;
    const int got = std::fscanf(pipe, "%lld %lf %d", &bytes, &seconds, &code);
    const int status = pclose(pipe);
    if (got != 3 || status != 0) fail("peak_rss could not run: " + shown);
    if (code != 0) fail("exit status " + std::to_string(code) + ": " + shown);
    return {std::int64_t(bytes), seconds};
}

} // namespace cubist::bench
