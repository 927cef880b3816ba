// Style files and tiles as an attacker writes them (issue 9, cases 1, 4, 9 and 12): bounded
// nesting, short quotes of bad values, escaped control characters, no nlohmann text, a size
// cap, and tiles at depth 0 drawing defined colour.
#include "style_fixtures.h"

#include <cubist/core/error.h>
#include <cubist/style/params.h>
#include <cubist/style/styles.h>

#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

using namespace cubist;
using namespace cubist::style;
using namespace cubist::draw;

namespace {

/// The message of the cubist::Error that parseStyleParams throws (a failure if none, or if
/// anything else is thrown).
std::string styleError(const std::string& text, const std::string& name = "s.json")
{
    try {
        parseStyleParams(text, name);
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no error for " << text.substr(0, 200);
    return {};
}

void expectNoControlCharacters(const std::string& m)
{
    for (unsigned char c : m) EXPECT_FALSE(c < 0x20 || c == 0x7f) << "control character in: " << m;
}

std::string nested(int depth, const std::string& inner = "1")
{
    return std::string(std::size_t(depth), '[') + inner + std::string(std::size_t(depth), ']');
}

} // namespace

TEST(HostileStyleParams, DeeplyNestedValuesAreAnErrorNotACrash)
{
    for (int depth : {100000, 50000, 65}) {
        const std::string m = styleError(R"({"paint": {"length": )" + nested(depth) + "}}");
        EXPECT_NE(m.find("s.json"), std::string::npos) << m;
        EXPECT_NE(m.find("nested deeper than 64"), std::string::npos) << m;
    }
    // Within the bound, a wrong value is still reported and the report stays short.
    const std::string m = styleError(R"({"paint": {"length": )" + nested(60) + "}}");
    EXPECT_NE(m.find("paint.length"), std::string::npos) << m;
    EXPECT_LT(m.size(), 300u) << m;
}

TEST(HostileStyleParams, BadValuesAreQuotedShortly)
{
    const std::string big(100000, 'x');
    std::string m = styleError(R"({"paint": {"texture": 7, "length": ")" + big + "\"}}");
    EXPECT_NE(m.find("paint.length"), std::string::npos) << m;
    EXPECT_NE(m.find("xxxxxxxxxx"), std::string::npos) << m;
    EXPECT_LT(m.size(), 300u) << m.substr(0, 400);
    std::string arr = "[";
    for (int i = 0; i < 20000; ++i) arr += (i ? "," : "") + std::to_string(i);
    arr += "]";
    m = styleError(R"({"tiles": {"depth": )" + arr + "}}");
    EXPECT_NE(m.find("tiles.depth = [0,1,2"), std::string::npos) << m.substr(0, 400);
    EXPECT_NE(m.find("expected a number in [0, 16]"), std::string::npos) << m.substr(0, 400);
    EXPECT_LT(m.size(), 300u) << m.substr(0, 400);
}

TEST(HostileStyleParams, ControlCharactersInKeysAreEscaped)
{
    // newline: the message stays on one line
    std::string m = styleError(R"({"paint": {"bad\nkey": 1}})");
    expectNoControlCharacters(m);
    EXPECT_NE(m.find("paint.bad\\nkey"), std::string::npos) << m;
    // ESC: not echoed raw
    m = styleError(R"({"\u001b[31mred": 1})");
    expectNoControlCharacters(m);
    EXPECT_NE(m.find("\\x1b[31mred"), std::string::npos) << m;
    // NUL: the message is not cut short at it
    m = styleError(R"({"voronoi": {"a\u0000tail": 1}})");
    expectNoControlCharacters(m);
    EXPECT_NE(m.find("voronoi.a\\x00tail"), std::string::npos) << m;
    EXPECT_NE(m.find("expected one of"), std::string::npos) << m;
    // ... and in the file name
    m = styleError(R"({"x": 1})", "we\nird\x1b.json");
    expectNoControlCharacters(m);
    EXPECT_NE(m.find("we\\nird\\x1b.json"), std::string::npos) << m;
}

TEST(HostileStyleParams, NoLibraryTextInMessages)
{
    for (const std::string& text : std::vector<std::string>{R"({"paint": {"length": 1e999}})", R"({"paint": {"length": -1e999}})", "{\"a\": tru}",
                                   "[1, 2", "\xff\xfe"}) {
        const std::string m = styleError(text);
        EXPECT_EQ(m.find("json.exception"), std::string::npos) << m;
        EXPECT_NE(m.find("s.json"), std::string::npos) << m;
        expectNoControlCharacters(m);
    }
    EXPECT_NE(styleError(R"({"paint": {"length": 1e999}})").find("1e999"), std::string::npos);
    // values of every type in places that expect another: cubist's words, never a type_error
    for (const std::string& text : std::vector<std::string>{R"({"mosaic": {"cols": 18446744073709551615}})", R"({"mosaic": {"cols": -9223372036854775808}})",
                                   R"({"transform": {"seed": -1}})", R"({"transform": {"seed": 1.5}})",
                                   R"({"paint": {"atlas": [1]}})", R"({"paint": {"atlas": "a.png"}})",
                                   R"({"time": {"keys": [[0, "a"]]}})", R"({"time": {"keys": {"a": 1}}})",
                                   R"({"paint": []})", R"({"paint": null})", R"({"style": ["paint"]})",
                                   R"({"slice": {"normal": [1e308, 1e308, "x"]}})", "null", "7", "\"paint\""}) {
        const std::string m = styleError(text);
        EXPECT_EQ(m.find("json.exception"), std::string::npos) << m;
        EXPECT_EQ(m.find("type must be"), std::string::npos) << m;
    }
}

TEST(HostileStyleParams, StyleFilesAreSmallRegularFiles)
{
    test::TempDir d;
    { std::ofstream(d / "big.json") << R"({"paint": {"length": 20}})" << std::string(std::size_t(2) << 20, ' '); }
    try {
        readStyleParams(d / "big.json");
        ADD_FAILURE() << "a 2 MiB style file was read";
    } catch (const IoError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("big.json"), std::string::npos) << m;
        EXPECT_NE(m.find("1048576"), std::string::npos) << m; // the cap, 1 MiB
    }
    try {
        readStyleParams(d.path());
        ADD_FAILURE() << "a folder was read as a style file";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("a folder"), std::string::npos) << e.what();
    }
    { std::ofstream(d / "ok.json") << R"({"paint": {"length": 20}})" << std::string(1000, '\n'); }
    EXPECT_EQ(readStyleParams(d / "ok.json").paint.length, 20);
}

namespace {

/// Kd-tree cells of depth `depth` over W x H x D: the root cut at `rootCut` (track x1 of
/// node 2), cuts halfway across their cells, cell n of colour (0.1 n, 0.05 n, 0.2).
std::vector<solids::Solid> kdCells(int depth, int W, int H, int D, double rootCut)
{
    std::vector<solids::Solid> out;
    auto flat = [&](double v) { return solids::fitFrames(0, std::vector<double>(std::size_t(D), v)); };
    std::vector<std::array<double, 4>> rect(std::size_t(1) << (depth + 1));
    rect[1] = {0, 0, double(W), double(H)};
    for (std::size_t n = 1; n < rect.size() / 2; ++n) {
        const int axis = int(std::log2(double(n))) % 2;
        const double c = n == 1 ? rootCut : (rect[n][axis] + rect[n][axis + 2]) / 2;
        rect[2 * n] = rect[n];
        rect[2 * n][axis + 2] = c;
        rect[2 * n + 1] = rect[n];
        rect[2 * n + 1][axis] = c;
    }
    for (std::size_t n = 2; n < rect.size(); ++n) {
        solids::Solid s;
        s.kind = solids::SolidKind::KdCell;
        s.id = n;
        s.t0 = 0;
        s.t1 = D - 1;
        const auto& r = rect[n];
        s.tracks.emplace_back("x0", flat(r[0]));
        s.tracks.emplace_back("y0", flat(r[1]));
        s.tracks.emplace_back("x1", flat(r[2]));
        s.tracks.emplace_back("y1", flat(r[3]));
        if (n < rect.size() / 2) {
            const int axis = int(std::log2(double(n))) % 2;
            s.tracks.emplace_back("cut", flat((r[axis] + r[axis + 2]) / 2));
        }
        s.tracks.emplace_back("r", flat(0.1 * double(n)));
        s.tracks.emplace_back("g", flat(0.05 * double(n)));
        s.tracks.emplace_back("b", flat(0.2));
        out.push_back(std::move(s));
    }
    return out;
}

/// Every polygon of every layer has finite colour; returns the colours of the first layer.
std::vector<Rgb> firstLayerColours(const DrawList& d)
{
    std::vector<Rgb> out;
    bool first = true;
    for (const auto& l : d.layers)
        if (const auto* pl = std::get_if<PolygonLayer>(&l)) {
            for (const auto& p : pl->polygons) {
                for (float c : p.colour) EXPECT_TRUE(std::isfinite(c));
                for (const auto& v : p.vertices) EXPECT_TRUE(std::isfinite(v[0]) && std::isfinite(v[1]));
                if (first) out.push_back(p.colour);
            }
            first = false;
        }
    return out;
}

} // namespace

TEST(HostileTiles, DepthZeroIsOneTileOfTheFramesMeanColour)
{
    const int W = 80, H = 60, D = 12;
    const double cut = 20; // node 2 is [0, 20) x [0, 60), node 3 [20, 80) x [0, 60)
    const auto cells = kdCells(3, W, H, D, cut);
    const Scene sc = test::sceneOf(cells, W, H, D);
    const double wa = cut * H, wb = (W - cut) * H;
    const Rgb mean{float((wa * 0.2 + wb * 0.3) / (wa + wb)), float((wa * 0.1 + wb * 0.15) / (wa + wb)), 0.2f};
    auto expectMean = [&](const DrawList& d, const std::string& what) {
        const auto cols = firstLayerColours(d);
        ASSERT_EQ(cols.size(), 1u) << what;
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(cols[0][k], mean[k], 1e-5) << what << " channel " << k;
    };
    StyleParams p;
    p.style = style::StyleKind::Tiles;
    p.tiles.depth = 0;
    for (double lw : {0.0, 1.0}) { // with and without dividing lines
        p.tiles.lineWidth = lw;
        auto st = makeStyle(p, sc);
        for (double T : {0.0, 5.0, 11.0}) expectMean(st->frame(T), "depth 0 at T " + std::to_string(T));
    }
    // depth keys that reach 0, rise from it, and hold it
    p.tiles.depth = 3;
    p.tiles.depthKeys = {{0, 0}, {4, 2}, {8, 0}};
    auto st = makeStyle(p, sc);
    expectMean(st->frame(0), "keys at T 0");
    expectMean(st->frame(8), "keys at T 8");
    expectMean(st->frame(11), "keys after the last");
    for (double T : {1.0, 2.0, 3.0, 4.0, 6.5}) firstLayerColours(st->frame(T));
    // a fraction below 1 blends the two halves over the whole frame
    p.tiles.depthKeys.clear();
    p.tiles.depth = 0.5;
    const auto d = makeStyle(p, sc)->frame(3);
    expectMean(d, "depth 0.5");
    // the params file accepts 0 (the documented range is [0, 16])
    EXPECT_EQ(parseStyleParams(R"({"tiles": {"depth": 0, "depth_keys": [[0, 0], [9, 16]]}})", "t.json").tiles.depth, 0);
}
