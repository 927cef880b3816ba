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
    EXPECT_NO_THROW(parseFrameRange("0:1000000"));
    try {
        parseFrameRange("0:1000001", "--frames"); // the cap is named, not "expected A:B"
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("at most 1000000"), std::string::npos) << e.what();
    }
    EXPECT_THROW(parseFrameRange("0:99999999999"), ValueError);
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

TEST(Patterns, CountersWiderThanTwelveDigitsAreRefused)
{
    // A 32-byte buffer once truncated wide counters, so that frames shared one name.
    EXPECT_EQ(expandPattern("f.%012d.exr", 7), "f.000000000007.exr");
    EXPECT_EQ(expandPattern("f.############.exr", 7), "f.000000000007.exr");
    EXPECT_THROW(expandPattern("f.%013d.exr", 7), ValueError);
    EXPECT_THROW(expandPattern("f.%040d.exr", 7), ValueError);
    EXPECT_THROW(expandPattern("f.%099999999999d.exr", 7), ValueError); // once "stoi"
    EXPECT_THROW(expandPattern("f." + std::string(13, '#') + ".exr", 7), ValueError);
    try {
        expandPattern("f.%040d.exr", 1);
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("wider than 12 digits"), std::string::npos) << e.what();
    }
}

TEST(Parse, StrictIntegers)
{
    EXPECT_EQ(parseInteger("42", "--n", 0, 100), 42);
    EXPECT_EQ(parseInteger("-9223372036854775808", "--n", INT64_MIN, 0), INT64_MIN);
    EXPECT_EQ(parseInteger("9223372036854775807", "--n", 0, INT64_MAX), INT64_MAX);
    for (const char* bad : {"", "-", "4 2", "42x", "0x10", "1e3", " 1", "99999999999999999999"})
        EXPECT_THROW(parseInteger(bad, "--n", INT64_MIN, INT64_MAX), ValueError) << bad;
    EXPECT_THROW(parseInteger("99999999999", "--raw-shape", 1, 2147483647), ValueError); // atoi gave 1215752191
    EXPECT_THROW(parseInteger("-1", "--raw-header", 0, 100), ValueError);
}

TEST(Printable, ControlCharactersAreEscaped)
{
    EXPECT_EQ(printable("a\nb"), "a\\nb");
    EXPECT_EQ(printable(std::string("k\0y", 3)), "k\\x00y");
    EXPECT_EQ(printable("\x1b[31mred"), "\\x1b[31mred");
    EXPECT_EQ(printable("caf\xc3\xa9"), "caf\xc3\xa9"); // UTF-8 passes through
    EXPECT_EQ(printable(printable("a\tb")), "a\\tb");   // idempotent
}
