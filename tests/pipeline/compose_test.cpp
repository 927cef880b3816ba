// Several cubes at once (issue 14, item 5): two frames side by side, one above the other, or
// blended, exactly; the value layers are never blended; mismatches and bad options are refused.
#include <cubist/core/error.h>
#include <cubist/pipeline/compose.h>

#include "test_support.h"

#include <cmath>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::pipeline;
using cubist::test::errorOf;

namespace {

/// A w x h image of `channels` whose value at (x, y, c) is seed + x + 10 y + 100 c.
Image ramp(int w, int h, std::vector<std::string> channels, float seed)
{
    Image i(w, h, std::move(channels));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < i.numChannels(); ++c) i.at(x, y, c) = seed + float(x + 10 * y + 100 * c);
    return i;
}

} // namespace

TEST(Compose, BesideAndAboveKeepEveryPixelOfEach)
{
    const Image a = ramp(3, 2, {"R", "G", "B", "A", "id"}, 0), b = ramp(4, 2, {"R", "G", "B", "A", "id"}, 0.5f);
    const Image s = compose(a, b, parseCompose("beside", "--compose"), "t");
    ASSERT_EQ(s.width, 7);
    ASSERT_EQ(s.height, 2);
    EXPECT_EQ(s.channels, a.channels);
    for (int y = 0; y < 2; ++y)
        for (int c = 0; c < 5; ++c) {
            for (int x = 0; x < 3; ++x) EXPECT_EQ(s.at(x, y, c), a.at(x, y, c));
            for (int x = 0; x < 4; ++x) EXPECT_EQ(s.at(3 + x, y, c), b.at(x, y, c));
        }
    const Image b3 = ramp(3, 5, {"R", "G", "B", "A", "id"}, 0.25f);
    const Image v = compose(a, b3, parseCompose("above", "--compose"), "t");
    ASSERT_EQ(v.width, 3);
    ASSERT_EQ(v.height, 7);
    for (int c = 0; c < 5; ++c)
        for (int x = 0; x < 3; ++x) {
            for (int y = 0; y < 2; ++y) EXPECT_EQ(v.at(x, y, c), a.at(x, y, c));
            for (int y = 0; y < 5; ++y) EXPECT_EQ(v.at(x, 2 + y, c), b3.at(x, y, c));
        }
}

TEST(Compose, BlendMixesColourAndAlphaAndKeepsBothValueLayers)
{
    const Image a = ramp(4, 3, {"R", "G", "B", "A", "data.T"}, 0), b = ramp(4, 3, {"R", "G", "B", "A", "data.T"}, 7);
    for (double w : {0.0, 0.25, 0.5, 1.0}) {
        const std::string text = "blend:" + std::to_string(w);
        const Image m = compose(a, b, parseCompose(text, "--compose"), "t");
        ASSERT_EQ(m.channels, (std::vector<std::string>{"R", "G", "B", "A", "data.T", "b.data.T"})) << text;
        for (int y = 0; y < 3; ++y)
            for (int x = 0; x < 4; ++x) {
                for (int c = 0; c < 4; ++c) {
                    const float want = float(1 - w) * a.at(x, y, c) + float(w) * b.at(x, y, c);
                    EXPECT_FLOAT_EQ(m.at(x, y, c), want) << text << " at " << x << "," << y << " channel " << c;
                }
                EXPECT_EQ(m.at(x, y, 4), a.at(x, y, 4)); // A's data value, not a mix of two
                EXPECT_EQ(m.at(x, y, 5), b.at(x, y, 4)); // and B's beside it
            }
        if (w == 0 || w == 1) // the ends are each input exactly
            for (int y = 0; y < 3; ++y)
                for (int x = 0; x < 4; ++x)
                    for (int c = 0; c < 4; ++c) EXPECT_EQ(m.at(x, y, c), (w == 0 ? a : b).at(x, y, c));
    }
    EXPECT_EQ(parseCompose("blend", "--compose").weight, 0.5);
}

// Two fields of one dataset side by side: each half keeps its own data layer, NaN in the
// other's (no value there); blended, both layers are kept, B's as b.NAME.
TEST(Compose, DifferentValueLayersAreKeptApartNeverMixed)
{
    const Image a = ramp(2, 2, {"R", "G", "B", "A", "data.T"}, 0), b = ramp(3, 2, {"R", "G", "B", "A", "data.P"}, 1);
    const Image s = compose(a, b, parseCompose("beside", "-c"), "t");
    ASSERT_EQ(s.channels, (std::vector<std::string>{"R", "G", "B", "A", "data.T", "data.P"}));
    for (int y = 0; y < 2; ++y) {
        for (int x = 0; x < 2; ++x) {
            EXPECT_EQ(s.at(x, y, 4), a.at(x, y, 4));
            EXPECT_TRUE(std::isnan(s.at(x, y, 5)));
        }
        for (int x = 0; x < 3; ++x) {
            EXPECT_TRUE(std::isnan(s.at(2 + x, y, 4)));
            EXPECT_EQ(s.at(2 + x, y, 5), b.at(x, y, 4));
            EXPECT_EQ(s.at(2 + x, y, 0), b.at(x, y, 0));
        }
    }
    const Image b2 = ramp(2, 2, {"R", "G", "B", "A", "data.P"}, 1);
    const Image m = compose(a, b2, parseCompose("blend:0.5", "-c"), "t");
    ASSERT_EQ(m.channels, (std::vector<std::string>{"R", "G", "B", "A", "data.T", "b.data.P"}));
    EXPECT_EQ(m.at(1, 1, 4), a.at(1, 1, 4));
    EXPECT_EQ(m.at(1, 1, 5), b2.at(1, 1, 4));
    EXPECT_FLOAT_EQ(m.at(1, 1, 2), 0.5f * (a.at(1, 1, 2) + b2.at(1, 1, 2)));
}

TEST(Compose, MismatchesAndBadOptionsAreRefusedByName)
{
    const Image a = ramp(4, 3, {"R", "G", "B", "A"}, 0);
    EXPECT_NE(errorOf([&] { compose(a, ramp(4, 2, {"R", "G", "B", "A"}, 0), parseCompose("beside", "-c"), "two.vdb"); })
                  .find("two.vdb: frames 4x3 and 4x2 side by side (expected the same height"),
              std::string::npos);
    EXPECT_NE(errorOf([&] { compose(a, ramp(5, 3, {"R", "G", "B", "A"}, 0), parseCompose("above", "-c"), "x"); })
                  .find("frames 4x3 and 5x3 one above the other (expected the same width"),
              std::string::npos);
    EXPECT_NE(errorOf([&] { compose(a, ramp(5, 3, {"R", "G", "B", "A"}, 0), parseCompose("blend", "-c"), "x"); })
                  .find("blended (expected the same size)"),
              std::string::npos);
    EXPECT_NE(errorOf([&] { compose(a, ramp(4, 3, {"R", "G", "B"}, 0), parseCompose("beside", "-c"), "x"); })
                  .find("channels R,G,B,A and R,G,B (expected the same colour and alpha channels"),
              std::string::npos);
    for (const char* bad : {"blend:2", "blend:-0.1", "blend:", "blend:nan", "blend:0.5x", "beside:1", "sideways", ""})
        EXPECT_NE(errorOf([&] { parseCompose(bad, "--compose"); }).find("--compose " + std::string(bad) + ":"), std::string::npos)
            << bad;
}
