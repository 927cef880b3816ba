#include <cubist/core/error.h>
#include <cubist/style/params.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace cubist;
using namespace cubist::style;
using namespace cubist::draw;

TEST(StyleParams, DefaultsRoundTripThroughJson)
{
    StyleParams p;
    p.style = style::StyleKind::Tiles;
    p.time.keys = {{0, 0}, {10, 20}, {20, 20}, {30, 5}};
    p.tiles.depthKeys = {{0, 2}, {30, 6.5}};
    p.paint.atlas = {"a.png", "b.png"};
    p.transform.rotate = 12.5;
    p.mosaic.seed = 99;
    const StyleParams q = parseStyleParams(toJson(p), "mem.json");
    EXPECT_EQ(toJson(q), toJson(p));
    EXPECT_EQ(q.style, StyleKind::Tiles);
    ASSERT_EQ(q.time.keys.size(), 4u);
    EXPECT_EQ(q.paint.atlas[1], "b.png");
    EXPECT_EQ(q.mosaic.seed, 99u);
}

TEST(StyleParams, KeysLeftOutKeepDefaults)
{
    const StyleParams q = parseStyleParams(R"({"paint": {"length": 20}})", "x.json");
    EXPECT_EQ(q.paint.length, 20);
    EXPECT_EQ(q.paint.width, PaintParams{}.width);
    EXPECT_EQ(q.style, StyleKind::Paint);
}

TEST(StyleParams, UnknownKeysAreNamed)
{
    try {
        parseStyleParams(R"({"paint": {"lenght": 20}})", "s.json");
        FAIL();
    } catch (const ValueError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("s.json"), std::string::npos) << m;
        EXPECT_NE(m.find("paint.lenght"), std::string::npos) << m;
        EXPECT_NE(m.find("length"), std::string::npos) << m; // the allowed keys are listed
    }
    EXPECT_THROW(parseStyleParams(R"({"colour": 1})", "s.json"), ValueError);
}

TEST(StyleParams, OutOfRangeValuesNameKeyAndRange)
{
    try {
        parseStyleParams(R"({"voronoi": {"radius": -2}})", "s.json");
        FAIL();
    } catch (const ValueError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("voronoi.radius = -2"), std::string::npos) << m;
        EXPECT_NE(m.find("[0, 1e+06]"), std::string::npos) << m;
    }
    EXPECT_THROW(parseStyleParams(R"({"paint": {"fraction": 0}})", "s.json"), ValueError);
    EXPECT_THROW(parseStyleParams(R"({"paint": {"fraction": 1.5}})", "s.json"), ValueError);
    EXPECT_THROW(parseStyleParams(R"({"paint": {"brush_select": "big"}})", "s.json"), ValueError);
    EXPECT_THROW(parseStyleParams(R"({"style": "oil"})", "s.json"), ValueError);
    EXPECT_THROW(parseStyleParams(R"({"mosaic": {"cols": 2.5}})", "s.json"), ValueError);
    EXPECT_THROW(parseStyleParams(R"({"time": {"keys": [[0, 0], [0, 1]]}})", "s.json"), ValueError); // T not increasing
    EXPECT_THROW(parseStyleParams(R"({"paint": {"background": [1, 1]}})", "s.json"), ValueError);
    EXPECT_THROW(parseStyleParams(R"({"slice": {"normal": [0, 0, 0]}})", "s.json"), ValueError);
    EXPECT_THROW(parseStyleParams("{not json", "s.json"), ValueError);
    EXPECT_THROW(parseStyleParams("[]", "s.json"), ValueError);
    EXPECT_THROW(readStyleParams("/nonexistent/style.json"), IoError);
}

TEST(TimeCurve, SpeedHoldsAndReversals)
{
    TimeParams t;
    EXPECT_EQ(t.at(7.5), 7.5); // identity without keys
    t.keys = {{0, 0}, {10, 20}, {20, 20}, {30, 10}};
    EXPECT_DOUBLE_EQ(t.at(5), 10);  // double speed
    EXPECT_DOUBLE_EQ(t.at(15), 20); // hold
    EXPECT_DOUBLE_EQ(t.at(25), 15); // reversal
    EXPECT_DOUBLE_EQ(t.at(-2), -2); // before the first key: speed 1
    EXPECT_DOUBLE_EQ(t.at(32), 12); // after the last key: speed 1
    // extremes: huge T and keys with tiny spacing stay finite and monotone where they should
    t.keys = {{0, 0}, {1e-12, 1}};
    EXPECT_TRUE(std::isfinite(t.at(5e-13)));
    EXPECT_NEAR(t.at(5e-13), 0.5, 1e-9);
    EXPECT_TRUE(std::isfinite(t.at(1e300)));
}

TEST(TileDepth, KeysInterpolate)
{
    TileParams p;
    p.depth = 3;
    EXPECT_EQ(p.depthAt(100), 3);
    p.depthKeys = {{0, 2}, {10, 6}};
    EXPECT_DOUBLE_EQ(p.depthAt(5), 4);
    EXPECT_DOUBLE_EQ(p.depthAt(-1), 2);
    EXPECT_DOUBLE_EQ(p.depthAt(11), 6);
}
