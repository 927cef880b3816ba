#pragma once
// The subcommands of `cubist`: each adds itself to the app, with a callback that runs when it
// is chosen. Callbacks throw cubist::Error; main() turns that into a message and exit code 1.
#include "cli_words.h"

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace cubist::volume {
struct CubeInfo;
struct SliceGeometry;
} // namespace cubist::volume

namespace cubist::app {

void addIngest(CLI::App& app);
void addInfo(CLI::App& app);
void addSlice(CLI::App& app);
void addAnalyze(CLI::App& app);
/// main's argv: the command line to run this program again with (analyze's huge-page heap).
char** programArgv();
void addGrow(CLI::App& app);
void addRender(CLI::App& app);
void addBrushes(CLI::App& app);
/// `cache list|clear`; run false: the options parse and nothing runs (main.cpp's probe).
void addCache(CLI::App& app, bool run = true);
void addView(CLI::App& app);

/// An --fps given on the command line must be a frame rate in (0, 10^6]: NaN, 0 or a negative
/// value is an error, never a silent default.
void checkFps(const CLI::Option& option, double fps);

/// Every file reading `input` touches (each frame of a sequence, a header's data file), for
/// the check that no output replaces an input.
std::vector<std::string> inputFilesOf(const std::string& input);

/// The plane options `cubist slice` and `cubist render` share: --time, --xt, --yt, --center
/// (with --normal, --up, --extent), --points, --keys, and --size for the output.
struct PlaneArgs {
    std::string time, points, keys, center, normal, up, extent, size;
    double xt = -1, yt = -1;
    CLI::Option* xtOpt = nullptr;
    CLI::Option* ytOpt = nullptr;
    CLI::Option_group* group = nullptr;
    bool given() const
    {
        return !time.empty() || !points.empty() || !keys.empty() || !center.empty() ||
               (xtOpt && xtOpt->count() > 0) || (ytOpt && ytOpt->count() > 0);
    }
};
/// Adds the options to `c`, in a group of which at most one is given (`required`: exactly one).
void addPlaneOptions(CLI::App* c, PlaneArgs& a, bool required);
/// The lattice of every output frame the options ask for, in order (a --time range or keys
/// give one a frame). Errors name the option and `input` where the plane leaves the cube.
std::vector<volume::SliceGeometry> resolvePlanes(const PlaneArgs& a, const volume::CubeInfo& dims,
                                                 const std::string& input);

} // namespace cubist::app
