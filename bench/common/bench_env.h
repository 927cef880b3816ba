#pragma once
// Sizes and folders the benchmark programs share, read from the environment, and the one way
// a benchmark's setup reports a failed check (the numbers would not mean what they say).
#include <string>

namespace cubist::bench {

/// The frame size for the full-size cubes.
inline constexpr int kFrameWidth = 640;
inline constexpr int kFrameHeight = 480;

/// Frames of the full-size cubes: CUBIST_BENCH_FRAMES (default 300, at least 8). The long
/// cube of the memory benchmark has ten times as many.
int benchFrames();

/// Folder for generated inputs, kept between programs of one run: CUBIST_BENCH_DIR (default
/// /tmp/cubist-bench-$USER). Created when missing.
std::string benchDir();

/// Prints "bench: FAILED: <what>" to stderr and exits with status 2.
[[noreturn]] void fail(const std::string& what);

} // namespace cubist::bench
