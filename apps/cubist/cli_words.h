#pragma once
// Library errors name an option as the library knows it ("GrowOptions::separation",
// "LoadOptions::frames"); the user of the command line knows the flag ("--separation",
// "--frames"). One table of both, applied to every error line main() prints (issue 11).
// No CLI11 here, so that the tests can walk the table.
#include <string>
#include <utility>
#include <vector>

namespace cubist::app {

/// Every translation, library words first: an option name ("RawLayout::type"), a function's
/// parameter ("analysis::parseFieldList(list)"), or a short phrase where the flag reads
/// differently ("VdbWriteOptions::half = false" is "no --half").
const std::vector<std::pair<std::string, std::string>>& cliWordTable();

/// `message` with each library name of the table replaced by its CLI words. A name is
/// replaced only as a whole word (not inside a longer identifier such as
/// "VdbWriteOptions::half" for "WriteOptions::..."), the longest name first where several
/// start at one place, and text already replaced is not read again.
std::string inCliWords(const std::string& message);

} // namespace cubist::app
