#include <cubist/core/error.h>
#include <cubist/core/input_file.h>
#include <cubist/core/json.h>
#include <cubist/core/text.h>

namespace cubist {

int jsonNestingDepth(const std::string& text, int limit)
{
    int depth = 0, deepest = 0;
    bool inString = false, escaped = false;
    for (char c : text) {
        if (inString) {
            if (escaped) escaped = false;
            else if (c == '\\') escaped = true;
            else if (c == '"') inString = false;
            continue;
        }
        if (c == '"') inString = true;
        else if (c == '[' || c == '{') {
            if (++depth > deepest) deepest = depth;
            if (deepest > limit) return deepest;
        } else if (c == ']' || c == '}') {
            --depth;
        }
    }
    return deepest;
}

std::string jsonMessage(const std::exception& e)
{
    std::string m = e.what();
    if (m.rfind("[json.exception.", 0) == 0) {
        const auto end = m.find("] ");
        if (end != std::string::npos) m = m.substr(end + 2);
    }
    return printable(m);
}

nlohmann::json parseJson(const std::string& text, const std::string& name)
{
    const int depth = jsonNestingDepth(text, kMaxJsonDepth);
    if (depth > kMaxJsonDepth)
        throw IoError(printable(name) + ": not valid JSON (nested deeper than " + std::to_string(kMaxJsonDepth) +
                      " levels)");
    try {
        return nlohmann::json::parse(text);
    } catch (const std::exception& e) {
        throw IoError(printable(name) + ": not valid JSON (" + jsonMessage(e) + ")");
    }
}

nlohmann::json readJsonFile(const std::string& path, const std::string& what, std::size_t maxBytes)
{
    return parseJson(readInputFile(path, maxBytes, what), path);
}

} // namespace cubist
