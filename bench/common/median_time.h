#pragma once
// The median wall time of a few runs, for the programs that print their own tables instead of
// going through Google Benchmark (bench_isodensity, bench_streamlines).
#include <algorithm>
#include <chrono>
#include <vector>

namespace cubist::bench {

/// Runs f `reps` times (at least once) and returns the median of the wall times, in ms.
template <class F>
double medianMs(int reps, F&& f)
{
    std::vector<double> t;
    for (int i = 0; i < std::max(reps, 1); ++i) {
        const auto a = std::chrono::steady_clock::now();
        f();
        t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    }
    std::sort(t.begin(), t.end());
    return t[t.size() / 2];
}

} // namespace cubist::bench
