#pragma once
// The memory budget of one command: sizes are checked against it before memory is taken, so a
// header that lies or a size of 65536x65536 fails at once with a message instead of running
// for a minute and ending in bad_alloc.
#include <cstdint>
#include <string>

namespace cubist {

/// The budget in bytes: setMemoryLimit's value, else CUBIST_MAX_MEMORY, else half of the
/// machine's physical memory.
std::uint64_t memoryLimit();
void setMemoryLimit(std::uint64_t bytes);

/// Throws ValueError "WHAT needs 12.0 GiB, more than the memory limit of 11.7 GiB (set
/// setMemoryLimit or CUBIST_MAX_MEMORY to allow it)" when `bytes` exceeds the budget. `bytes` is a double so that
/// products of hostile sizes cannot wrap.
void checkMemory(double bytes, const std::string& what);

/// "4G", "512M", "1.5GiB", "2048" (bytes), "50%" (of physical memory). Throws ValueError
/// naming `what` (the caller's name for the text, e.g. a command-line flag).
std::uint64_t parseMemorySize(const std::string& text, const std::string& what = "memory size");

/// Human-readable size: "1.5 GiB", "12.0 MiB", "800 B".
std::string formatBytes(double bytes);

/// Physical memory of the machine in bytes.
std::uint64_t physicalMemory();

/// Runs this program again (execv of /proc/self/exe: the same arguments, environment and
/// process id) with glibc.malloc.hugetlb=1 added to GLIBC_TUNABLES, so that glibc's malloc
/// advises its heap to the kernel as transparent huge pages: the grids' leaf buffers (OpenVDB
/// allocates each with `new`) then fault in 2 MiB at a time instead of 4 KiB, and on virtual
/// machines each fault costs microseconds. Glibc reads the tunable only at start-up, hence
/// the exec (it costs one more start of the program). Returns, changing nothing, when
/// GLIBC_TUNABLES already names glibc.malloc.hugetlb (the user's choice, or this process
/// after the exec), unless CUBIST_HUGE_PAGES is 1 (opt-in: measured, it cut the page faults 39x but not the time), when the kernel has transparent huge pages
/// off ("never") or does not say, after an exec made by this function (CUBIST_HUGE_PAGES_EXEC
/// marks it, so that it cannot loop even if the loader drops the tunable), or when the exec
/// fails. Call before the work starts (nothing written, nothing held that the run again would miss).
void reexecWithHugePageHeap(char** argv);

/// Gives the memory that malloc holds free back to the kernel (glibc's malloc_trim: the top of
/// every arena and the free pages inside them; a no-op elsewhere). Called between the windows
/// of a streamed pass: each thread allocates from its own arena, and the pages one window
/// freed in one thread's arena are not reused by another's, so without it the peak crept up
/// window after window (streamed analyze of 320x240x1500: 435 to 453 MB; flat with it).
void releaseFreeMemory();

} // namespace cubist
