#pragma once
// What both halves of `cubist` share (see main.cpp): the app with the global options and the
// one line every failure prints, with its exit code. Light: no VTK, OpenCV or OpenGL header.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace cubist::app {

/// --max-memory, --cache-dir and --cache-max, which may come before or after the subcommand.
struct GlobalArgs {
    std::string maxMemory, cacheDir, cacheMax;
};
/// Adds the global options to `app` (and that exactly one subcommand is required).
void addGlobalOptions(CLI::App& app, GlobalArgs& g);
/// Applies them (memory limit, cache root and cap); throws cubist::Error for a bad value.
void applyGlobalOptions(const GlobalArgs& g);

/// The interrupt cleanup and the allocator's thresholds: first thing in either half's main.
void startProcess();

/// Builds cubist's app with the global options and the subcommands `addCommands` adds, parses
/// argv, runs the chosen subcommand and returns the exit code: 0, 1 after the one error line
/// "cubist: error: ..." on stderr, 2 for a command line that does not parse.
int runCli(int argc, char** argv, const std::function<void(CLI::App&)>& addCommands);

/// Prints "cubist: error: WHAT" (control characters escaped) on stderr; returns 1.
int fail(const std::string& what);

} // namespace cubist::app
