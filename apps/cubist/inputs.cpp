#include "commands.h"

#include <cubist/core/error.h>
#include <cubist/volume/io.h>

#include <cmath>
#include <cstring>
#include <utility>

namespace cubist::app {

std::vector<std::string> inputFilesOf(const std::string& input) { return volume::inputFiles(input); }

void checkFps(const CLI::Option& option, double fps)
{
    if (option.count() == 0) return;
    if (!(fps > 0 && fps <= 1e6))
        throw ValueError("--fps " + (option.results().empty() ? std::to_string(fps) : option.results().front()) +
                         ": expected a frame rate in (0, 1000000] frames per second");
}

std::string inCliWords(std::string message)
{
    static const std::pair<const char*, const char*> kFlags[] = {
        {"GrowOptions::separation", "--separation"},
        {"GrowOptions::minSeparation", "--min-separation"},
        {"GrowOptions::step", "--step"},
        {"GrowOptions::field", "--field"},
        {"GrowOptions::integrator", "--integrator"},
        {"makeWorms spacing", "--spacing"},
        {"KdTreeOptions::depth", "--depth"},
        {"KdTreeOptions::slabHalfWidth", "--slab"},
        {"KdTreeOptions::spacing", "--spacing"},
        {"shardSolids spacing", "--spacing"},
    };
    for (const auto& [option, flag] : kFlags)
        for (auto at = message.find(option); at != std::string::npos; at = message.find(option, at))
            message.replace(at, std::strlen(option), flag);
    return message;
}

} // namespace cubist::app
