#include "commands.h"

#include <cubist/core/error.h>
#include <cubist/volume/io.h>

#include <cmath>

namespace cubist::app {

std::vector<std::string> inputFilesOf(const std::string& input) { return volume::inputFiles(input); }

void checkFps(const CLI::Option& option, double fps)
{
    if (option.count() == 0) return;
    if (!(fps > 0 && fps <= 1e6))
        throw ValueError("--fps " + (option.results().empty() ? std::to_string(fps) : option.results().front()) +
                         ": expected a frame rate in (0, 1000000] frames per second");
}

} // namespace cubist::app
