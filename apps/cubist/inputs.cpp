#include "commands.h"

namespace cubist::app {

std::vector<std::string> inputFilesOf(const std::string& input) { return {input}; }

} // namespace cubist::app
