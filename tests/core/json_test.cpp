// JSON inputs at the extremes: nesting bounded before the recursive parser sees it, numbers
// beyond double refused, and no "[json.exception...]" text in messages.
#include <cubist/core/error.h>
#include <cubist/core/json.h>

#include <gtest/gtest.h>

using namespace cubist;

namespace {
std::string messageOf(const std::string& text)
{
    try {
        parseJson(text, "style.json");
    } catch (const IoError& e) {
        return e.what();
    }
    return "";
}
} // namespace

TEST(Json, NestingDepthIgnoresBracketsInStrings)
{
    EXPECT_EQ(jsonNestingDepth("1"), 0);
    EXPECT_EQ(jsonNestingDepth("{\"a\": [1, {\"b\": []}]}"), 4);
    EXPECT_EQ(jsonNestingDepth("{\"a\": \"[[[[\\\"[[[\"}"), 1);
}

TEST(Json, DeepNestingIsRefusedWithoutRecursion)
{
    // 100,000 levels crash nlohmann's recursive dump(); the scan refuses them first.
    const std::string deep = "{\"paint\": {\"length\": " + std::string(100000, '[') + std::string(100000, ']') + "}}";
    const std::string m = messageOf(deep);
    EXPECT_NE(m.find("style.json: not valid JSON (nested deeper than 64 levels)"), std::string::npos) << m;
    // Exactly the limit parses.
    const std::string ok = std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
    EXPECT_NO_THROW(parseJson(ok, "x"));
    EXPECT_THROW(parseJson("[" + ok + "]", "x"), IoError);
}

TEST(Json, LibraryPrefixesNeverReachTheMessage)
{
    for (const char* bad : {"{\"a\": 1e999}", "{\"a\": }", "", "[1, 2", "\"\\u0000\" x"}) {
        const std::string m = messageOf(bad);
        EXPECT_EQ(m.find("[json.exception"), std::string::npos) << m;
        EXPECT_EQ(m.rfind("style.json: not valid JSON (", 0), 0u) << m;
    }
    EXPECT_NE(messageOf("{\"a\": 1e999}").find("1e999"), std::string::npos);
}
