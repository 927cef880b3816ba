#pragma once
// `cubist info`'s options and printing, shared by the two halves of the command (main.cpp):
// the light executable prints a .cbs and a .vdb header itself; the heavy library every input.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace cubist::volume {
struct Cube;
} // namespace cubist::volume

namespace cubist::app {

struct InfoArgs {
    std::string input, resample, q;
};

/// Adds the `info` subcommand and its options to `app`; the caller sets its callback.
CLI::App* addInfoOptions(CLI::App& app, InfoArgs& args);

/// Whether `input` is named as a solids file (.cbs).
bool isSolidsFile(const std::string& input);

/// Whether the light executable prints this itself: a .cbs, or a .vdb header (without --resample
/// or --q) whose cache folder holds none of the derived fields' files (their cache keys are the
/// analysis module's cache.cpp, which links OpenCV through the computations beside them).
/// False on any error: the heavy half then says what is wrong.
bool infoIsLight(const InfoArgs& args);

/// What info prints of a solids file.
void printSolidsInfo(const std::string& path);

/// What info prints of a cube; `derived`, when given, prints the cached derived fields (the
/// heavy half's; empty where infoIsLight). `decoded`: false for a video's header
/// (volume::readVideoHeader): its frame count is the container's word, its fields not read.
void printCube(const std::string& path, const volume::Cube& cube, bool decoded,
               const std::function<void()>& derived);

} // namespace cubist::app
