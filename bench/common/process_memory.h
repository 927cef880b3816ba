#pragma once
// Memory of this process and of child processes, for the memory benchmarks.
#include <cstdint>
#include <string>
#include <vector>

namespace cubist::bench {

/// This process's peak resident set so far, bytes (getrusage; never goes down).
std::int64_t peakRssBytes();

/// This process's resident set now, bytes (/proc/self/statm).
std::int64_t currentRssBytes();

struct ChildRun {
    std::int64_t peakRssBytes = 0; ///< the child's own peak resident set
    double seconds = 0;            ///< wall time from spawn to exit
};

/// Runs argv[0] (a path) with its arguments through the peak_rss tool, its stdout discarded.
/// Calls fail() when it cannot start or exits non-zero: a benchmark of a failing command
/// measures nothing.
ChildRun runChild(const std::vector<std::string>& argv);

} // namespace cubist::bench
