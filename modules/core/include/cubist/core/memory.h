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

} // namespace cubist
