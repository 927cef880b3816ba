#pragma once
// JSON inputs (style, lines and keys files, .cbs metadata) parsed defensively: nesting bounded
// before nlohmann sees the text (its parser and dump() recurse), numbers that overflow refused,
// and nlohmann's "[json.exception...]" prefixes never reaching a user. Include only in .cpp files.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>

namespace cubist {

/// Deepest nesting of arrays and objects accepted in any JSON input.
constexpr int kMaxJsonDepth = 64;

/// Parses `text`; throws IoError "NAME: not valid JSON (...)" naming `name` (the file) for a
/// syntax error, a number out of double's range, or nesting deeper than kMaxJsonDepth.
nlohmann::json parseJson(const std::string& text, const std::string& name);

/// readInputFile (regular files only, at most `maxBytes`) followed by parseJson.
nlohmann::json readJsonFile(const std::string& path, const std::string& what,
                            std::size_t maxBytes = std::size_t(16) << 20);

/// nlohmann's message without its "[json.exception.type_error.302] " prefix.
std::string jsonMessage(const std::exception& e);

/// Deepest nesting of brackets outside strings in `text` (0 for a scalar), stopping early
/// once `limit` is exceeded. Linear, no recursion.
int jsonNestingDepth(const std::string& text, int limit = kMaxJsonDepth);

} // namespace cubist
