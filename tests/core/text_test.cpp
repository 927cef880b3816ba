#include <cubist/core/error.h>
#include <cubist/core/text.h>

#include <gtest/gtest.h>

using namespace cubist;

TEST(FrameRange, ParsesAllForms)
{
    auto r = parseFrameRange("3:7");
    EXPECT_EQ(r.first, 3);
    EXPECT_EQ(r.last, 7);
    r = parseFrameRange("5:");
    EXPECT_EQ(r.first, 5);
    EXPECT_EQ(r.last, -1);
    r = parseFrameRange(":4");
    EXPECT_EQ(r.first, 0);
    EXPECT_EQ(r.last, 4);
    r = parseFrameRange("9");
    EXPECT_EQ(r.first, 9);
    EXPECT_EQ(r.last, 9);
    EXPECT_TRUE(parseFrameRange(":").all());
}

TEST(FrameRange, RejectsBadRangesNamingThem)
{
    EXPECT_THROW(parseFrameRange("7:3"), ValueError);
    EXPECT_THROW(parseFrameRange("-2:3"), ValueError);
    EXPECT_THROW(parseFrameRange("a:3"), ValueError);
    EXPECT_THROW(parseFrameRange("1.5"), ValueError);
    try {
        parseFrameRange("x:y", "--frames");
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("--frames x:y"), std::string::npos) << e.what();
    }
}

TEST(Patterns, ExpandHashesAndPrintf)
{
    EXPECT_TRUE(isSequencePattern("out/f.####.exr"));
    EXPECT_TRUE(isSequencePattern("f_%04d.png"));
    EXPECT_TRUE(isSequencePattern("f_%d.png"));
    EXPECT_FALSE(isSequencePattern("single.exr"));
    EXPECT_EQ(expandPattern("out/f.####.exr", 1001), "out/f.1001.exr");
    EXPECT_EQ(expandPattern("f.##.exr", 7), "f.07.exr");
    EXPECT_EQ(expandPattern("f_%04d.png", 42), "f_0042.png");
    EXPECT_EQ(expandPattern("f_%d.png", 42), "f_42.png");
    EXPECT_EQ(expandPattern("f.####.exr", 123456), "f.123456.exr"); // never truncates
    EXPECT_THROW(expandPattern("a##_b##.exr", 1), ValueError);
    EXPECT_THROW(expandPattern("a##_%04d.exr", 1), ValueError);
}

TEST(Parse, SizesAndVectors)
{
    EXPECT_EQ(parseSize("640x480"), std::make_pair(640, 480));
    EXPECT_EQ(parseSize("0x480"), std::make_pair(0, 480));
    EXPECT_THROW(parseSize("0x0"), ValueError);
    EXPECT_THROW(parseSize("640"), ValueError);
    EXPECT_THROW(parseSize("-1x5"), ValueError);
    const Vec3 v = parseVec3("1,-2.5,3e2", "--center");
    EXPECT_DOUBLE_EQ(v.x, 1);
    EXPECT_DOUBLE_EQ(v.y, -2.5);
    EXPECT_DOUBLE_EQ(v.z, 300);
    EXPECT_THROW(parseVec3("1,2", "--center"), ValueError);
    EXPECT_THROW(parseVec3("1,2,nan", "--center"), ValueError);
}
