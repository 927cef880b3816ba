#include "commands.h"

#include <cubist/volume/io.h>

namespace cubist::app {

std::vector<std::string> inputFilesOf(const std::string& input) { return volume::inputFiles(input); }

} // namespace cubist::app
