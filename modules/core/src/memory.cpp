#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <string>
#include <unistd.h>

namespace cubist {
namespace {
std::atomic<std::uint64_t> gLimit{0};
}

void reexecWithHugePageHeap(char** argv)
{
    if (std::getenv("CUBIST_HUGE_PAGES_EXEC")) {
        ::unsetenv("CUBIST_HUGE_PAGES_EXEC"); // done: the children of this process start clean
        return;
    }
    if (const char* e = std::getenv("CUBIST_HUGE_PAGES"); !e || std::strcmp(e, "1") != 0) return; // opt-in
    const char* old = std::getenv("GLIBC_TUNABLES");
    if (old && std::strstr(old, "glibc.malloc.hugetlb")) return;
    std::string mode;
    std::getline(std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled"), mode);
    if (mode.empty() || mode.find("[never]") != std::string::npos) return;
    const std::string tunables = std::string(old && *old ? std::string(old) + ":" : "") + "glibc.malloc.hugetlb=1";
    if (::setenv("GLIBC_TUNABLES", tunables.c_str(), 1) != 0 || ::setenv("CUBIST_HUGE_PAGES_EXEC", "1", 1) != 0) return;
    ::execv("/proc/self/exe", argv);
    // The exec failed: go on as before.
    if (old) ::setenv("GLIBC_TUNABLES", old, 1);
    else ::unsetenv("GLIBC_TUNABLES");
    ::unsetenv("CUBIST_HUGE_PAGES_EXEC");
}

std::uint64_t physicalMemory()
{
    const long pages = ::sysconf(_SC_PHYS_PAGES), size = ::sysconf(_SC_PAGE_SIZE);
    return pages > 0 && size > 0 ? std::uint64_t(pages) * std::uint64_t(size) : (std::uint64_t(8) << 30);
}

std::uint64_t memoryLimit()
{
    if (const std::uint64_t l = gLimit.load()) return l;
    if (const char* env = std::getenv("CUBIST_MAX_MEMORY"); env && *env)
        return parseMemorySize(env, "CUBIST_MAX_MEMORY");
    return physicalMemory() / 2;
}

void setMemoryLimit(std::uint64_t bytes) { gLimit = bytes; }

std::string formatBytes(double b)
{
    char buf[64];
    if (!(b < 1e30)) return "more than 1e30 B";
    if (b >= double(1ull << 30)) std::snprintf(buf, sizeof buf, "%.1f GiB", b / double(1ull << 30));
    else if (b >= double(1ull << 20)) std::snprintf(buf, sizeof buf, "%.1f MiB", b / double(1ull << 20));
    else if (b >= 1024) std::snprintf(buf, sizeof buf, "%.1f KiB", b / 1024);
    else std::snprintf(buf, sizeof buf, "%.0f B", b);
    return buf;
}

void checkMemory(double bytes, const std::string& what)
{
    const double limit = double(memoryLimit());
    if (!(bytes <= limit))
        throw ValueError(what + " needs " + formatBytes(bytes) + ", more than the memory limit of " +
                         formatBytes(limit) + " (set setMemoryLimit or CUBIST_MAX_MEMORY to allow it)");
}

std::uint64_t parseMemorySize(const std::string& text, const std::string& what)
{
    const std::string expected = " (expected a size such as 4G, 512M, 1.5GiB or 50%)";
    std::size_t used = 0;
    double v = 0;
    try {
        v = std::stod(text, &used);
    } catch (const std::exception&) {
        throw ValueError(what + " " + printable(text) + ": not a size" + expected);
    }
    std::string unit = text.substr(used);
    double scale = 1;
    if (unit == "%") scale = double(physicalMemory()) / 100.0;
    else if (unit.empty() || unit == "B") scale = 1;
    else if (unit == "K" || unit == "KiB" || unit == "k") scale = 1024.0;
    else if (unit == "M" || unit == "MiB") scale = double(1ull << 20);
    else if (unit == "G" || unit == "GiB") scale = double(1ull << 30);
    else if (unit == "T" || unit == "TiB") scale = double(1ull << 40);
    else throw ValueError(what + " " + printable(text) + ": unknown unit '" + printable(unit) + "'" + expected);
    const double bytes = v * scale;
    if (!(bytes >= 1 << 20) || !(bytes <= double(1ull << 50)))
        throw ValueError(what + " " + printable(text) + ": outside 1 MiB .. 1 PiB" + expected);
    return std::uint64_t(bytes);
}

void releaseFreeMemory()
{
#if defined(__GLIBC__)
    (void)::malloc_trim(0);
#endif
}

} // namespace cubist
