// Writers at the extremes of their formats: the home of every extreme-value test of the
// output module. Half-float EXR holds finite values up to 65504; beyond that a value would
// be stored as Inf, so it is refused, naming the value, the channel and --float.
#include <cubist/core/error.h>
#include <cubist/output/writers.h>

#include "test_support.h"

#include <ImfFrameBuffer.h>
#include <ImfInputFile.h>
#include <cmath>
#include <filesystem>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::output;
namespace fs = std::filesystem;

namespace {
Image grey(float v)
{
    Image img(4, 3, {"R", "G", "B"});
    for (auto& x : img.data) x = 0.5f;
    img.at(2, 1, 1) = v;
    return img;
}

float readG(const std::string& path, int x, int y)
{
    Imf::InputFile in(path.c_str());
    std::vector<float> g(12);
    Imf::FrameBuffer fb;
    fb.insert("G", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(g.data()), sizeof(float), 4 * sizeof(float)));
    in.setFrameBuffer(fb);
    in.readPixels(0, 2);
    return g[std::size_t(y) * 4 + x];
}
} // namespace

TEST(ExtremesExr, HalfKeepsItsLargestFiniteValue)
{
    test::TempDir d;
    writeExr(grey(65504.0f), d / "max.exr", true);
    EXPECT_EQ(readG(d / "max.exr", 2, 1), 65504.0f);
    writeExr(grey(-65504.0f), d / "min.exr", true);
    EXPECT_EQ(readG(d / "min.exr", 2, 1), -65504.0f);
    // Up to 65520 (exclusive) half rounds to 65504, not to Inf: a composite of 65504-bright
    // strokes that rounds a few ulps above it is still written (issue 10).
    for (float v : {65504.004f, 65519.99f, -65519.99f}) {
        writeExr(grey(v), d / "round.exr", true);
        EXPECT_EQ(readG(d / "round.exr", 2, 1), v > 0 ? 65504.0f : -65504.0f) << v;
    }
}

TEST(ExtremesExr, BeyondHalfIsRefusedBeforeAnyFileExists)
{
    test::TempDir d;
    for (float v : {65520.0f, -65520.0f, 70330.0f, -1e5f, 1e30f, 3.4e38f}) { // all would be Inf
        try {
            writeExr(grey(v), d / "x.exr", true, "frames/x.0001.exr");
            ADD_FAILURE() << v << " was written as half";
        } catch (const ValueError& e) {
            const std::string m = e.what();
            EXPECT_NE(m.find("frames/x.0001.exr"), std::string::npos) << m;
            EXPECT_NE(m.find("channel G at pixel 2,1"), std::string::npos) << m;
            EXPECT_NE(m.find("WriteOptions::exrHalf = false"), std::string::npos) << m; // the CLI says --float
        }
        EXPECT_FALSE(fs::exists(d / "x.exr"));
    }
}

TEST(ExtremesExr, FloatKeepsWhatHalfCannot)
{
    test::TempDir d;
    writeExr(grey(1e30f), d / "f.exr", false);
    EXPECT_EQ(readG(d / "f.exr", 2, 1), 1e30f);
    // An id channel is always float, so a large id never trips the half check.
    Image ids(2, 1, {"R", "G", "B", "id"});
    ids.at(1, 0, 3) = 16777216.0f;
    EXPECT_NO_THROW(writeExr(ids, d / "id.exr", true));
}

TEST(ExtremesExr, ASequenceWithOneFrameBeyondHalfCommitsNothing)
{
    test::TempDir d;
    {
        FrameWriter w(d / "s/f.####.exr", 3, WriteOptions{});
        w.write(0, grey(1.0f));
        w.write(1, grey(2.0f));
        EXPECT_THROW(w.write(2, grey(1e6f)), ValueError);
    } // destroyed uncommitted
    EXPECT_TRUE(test::listFiles(d.path()).empty());
}
