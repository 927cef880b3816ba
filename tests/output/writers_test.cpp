#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/output/writers.h>

#include "test_support.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <half.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

using namespace cubist;
using namespace cubist::output;
namespace fs = std::filesystem;

namespace {
Image testImage(int w, int h, std::vector<std::string> names)
{
    Image img(w, h, std::move(names));
    for (std::size_t i = 0; i < img.data.size(); ++i) img.data[i] = float(i % 97) / 50.0f - 0.3f;
    return img;
}
} // namespace

TEST(Exr, AllChannelsHalfAndFloat)
{
    test::TempDir d;
    Image img = testImage(11, 5, {"R", "G", "B", "A", "importance", "id"});
    for (int i = 0; i < 55; ++i) img.data[i * 6 + 5] = float(100000 + 7 * i); // ids past half's 2048
    for (bool half : {true, false}) {
        const std::string f = d / (half ? "h.exr" : "f.exr");
        writeExr(img, f, half);
        Imf::InputFile in(f.c_str());
        int n = 0;
        for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it, ++n)
            EXPECT_EQ(it.channel().type, half && std::string(it.name()) != "id" ? Imf::HALF : Imf::FLOAT) << it.name();
        EXPECT_EQ(n, 6);
        std::vector<float> back(11 * 5), ids(11 * 5);
        Imf::FrameBuffer fb;
        fb.insert("importance", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(back.data()), 4, 44));
        fb.insert("id", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(ids.data()), 4, 44));
        in.setFrameBuffer(fb);
        in.readPixels(0, 4);
        for (int y = 0; y < 5; ++y)
            for (int x = 0; x < 11; ++x) {
                const float want = img.at(x, y, 4);
                EXPECT_EQ(back[y * 11 + x], half ? float(Imath::half(want)) : want);
                EXPECT_EQ(ids[y * 11 + x], img.at(x, y, 5)); // exact: ids are never half
            }
    }
}

TEST(Png, LinearLightIsSrgbEncodedExactly)
{
    Image img(256, 1, {"R", "G", "B"});
    const auto& lut = srgbDecodeTable(8);
    for (int x = 0; x < 256; ++x)
        for (int c = 0; c < 3; ++c) img.at(x, 0, c) = lut[x];
    const auto bytes = encodePng(img, {});
    const cv::Mat m = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(m.type(), CV_8UC3);
    for (int x = 0; x < 256; ++x) EXPECT_EQ(m.at<cv::Vec3b>(0, x)[1], x);
    // A data preview maps the range to grey without the sRGB curve.
    Image data(3, 1, {"density"});
    data.data = {2.0f, 3.0f, 4.0f};
    WriteOptions o;
    o.previewRange = {2.0, 4.0};
    const cv::Mat g = cv::imdecode(encodePng(data, o), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(g.type(), CV_8UC1);
    EXPECT_EQ(g.at<std::uint8_t>(0, 0), 0);
    EXPECT_EQ(g.at<std::uint8_t>(0, 1), 128);
    EXPECT_EQ(g.at<std::uint8_t>(0, 2), 255);
}

TEST(FrameWriter, NumbersFromTheStartFrameAndCommitsAllAtOnce)
{
    test::TempDir d;
    WriteOptions o;
    o.startFrame = 1001;
    {
        FrameWriter w(d / "seq/f.####.exr", 3, o);
        for (int i = 0; i < 3; ++i) w.write(i, testImage(4, 4, {"R", "G", "B"}));
        EXPECT_TRUE(test::listFiles(d / "seq").empty() ||
                    fs::path(test::listFiles(d / "seq")[0]).filename().string()[0] == '.');
        const auto paths = w.commit();
        ASSERT_EQ(paths.size(), 3u);
        EXPECT_EQ(paths[0], d / "seq/f.1001.exr");
        EXPECT_EQ(paths[2], d / "seq/f.1003.exr");
    }
    EXPECT_EQ(test::listFiles(d / "seq").size(), 3u);
}

TEST(FrameWriter, AbandonedSequenceLeavesNoPartialOutput)
{
    test::TempDir d;
    {
        FrameWriter w(d / "out/f.%04d.png", 5, {});
        w.write(0, testImage(4, 4, {"R", "G", "B"}));
        w.write(1, testImage(4, 4, {"R", "G", "B"}));
        EXPECT_THROW(w.commit(), ValueError); // only 2 of 5
    }
    EXPECT_FALSE(fs::exists(d / "out"));
}

TEST(FrameWriter, RefusesBadTargets)
{
    test::TempDir d;
    EXPECT_THROW(FrameWriter(d / "single.exr", 2, {}), ValueError); // no counter for 2 frames
    EXPECT_THROW(FrameWriter(d / "x.tga", 1, {}), ValueError);
    EXPECT_THROW(FrameWriter(d / "v.####.mp4", 1, {}), ValueError);
    { std::ofstream(d / "in.png") << "x"; }
    EXPECT_THROW(FrameWriter(d / "in.png", 1, {}, {d / "in.png"}), ValueError);
    { std::ofstream(d / "file") << "x"; }
    EXPECT_THROW(FrameWriter(d / "file/a.exr", 1, {}), IoError);
    // A video's rate is checked before anything is written (a volume has none: 0).
    for (const double fps : {0.0, -24.0, 2e6, std::nan("")}) {
        WriteOptions o;
        o.fps = fps;
        const std::string err = test::errorOf([&] { FrameWriter(d / "rate.mp4", 1, o); });
        EXPECT_NE(err.find("rate.mp4: frame rate"), std::string::npos) << err;
        EXPECT_NE(err.find("expected a frame rate in (0, 1000000]"), std::string::npos) << err;
        EXPECT_FALSE(fs::exists(d / "rate.mp4"));
    }
}

TEST(FrameWriter, Mp4ReadsBackWithItsFramesAndRate)
{
    test::TempDir d;
    WriteOptions o;
    o.fps = 25;
    FrameWriter w(d / "clip.mp4", 10, o);
    for (int i = 0; i < 10; ++i) w.write(i, testImage(32, 16, {"R", "G", "B"}));
    w.commit();
    cv::VideoCapture cap(d / "clip.mp4");
    ASSERT_TRUE(cap.isOpened());
    EXPECT_EQ(int(cap.get(cv::CAP_PROP_FRAME_COUNT)), 10);
    EXPECT_NEAR(cap.get(cv::CAP_PROP_FPS), 25.0, 1e-6);
    EXPECT_EQ(int(cap.get(cv::CAP_PROP_FRAME_WIDTH)), 32);
    EXPECT_EQ(test::listFiles(d.path()).size(), 1u);
}

// Issue 9: MP4 previews of odd sizes were cropped silently (333x191 became 332x190). They are
// padded to even by repeating the last column and row.
TEST(FrameWriter, OddSizedVideoIsPaddedNotCropped)
{
    test::TempDir d;
    const int W = 333, H = 191;
    Image img(W, H, {"R", "G", "B"});
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            img.at(x, y, 0) = x >= W - 8 ? 1.0f : 0.0f; // red band at the right edge
            img.at(x, y, 2) = y >= H - 8 ? 1.0f : 0.0f; // blue band at the bottom
        }
    {
        FrameWriter w(d / "odd.mp4", 3, {});
        for (int i = 0; i < 3; ++i) w.write(i, img);
        w.commit();
    }
    cv::VideoCapture cap(d / "odd.mp4", cv::CAP_FFMPEG);
    ASSERT_TRUE(cap.isOpened());
    EXPECT_EQ(int(cap.get(cv::CAP_PROP_FRAME_WIDTH)), W + 1);
    EXPECT_EQ(int(cap.get(cv::CAP_PROP_FRAME_HEIGHT)), H + 1);
    EXPECT_EQ(int(cap.get(cv::CAP_PROP_FRAME_COUNT)), 3);
    cv::Mat f;
    ASSERT_TRUE(cap.read(f));
    ASSERT_EQ(f.cols, W + 1);
    ASSERT_EQ(f.rows, H + 1);
    // The padding repeats the edge: red in the added column, blue in the added row.
    EXPECT_GT(f.at<cv::Vec3b>(H / 2, W)[2], 200);
    EXPECT_LT(f.at<cv::Vec3b>(H / 2, W)[0], 60);
    EXPECT_GT(f.at<cv::Vec3b>(H, W / 2)[0], 200);
    EXPECT_LT(f.at<cv::Vec3b>(H, W / 2)[2], 60);
    EXPECT_EQ(test::listFiles(d.path()).size(), 1u);
}

// Issue 9: `slice --alpha` EXR was straight alpha while `render` EXR is premultiplied (the EXR
// convention). Images declared straight are premultiplied when written to EXR.
TEST(Exr, StraightAlphaIsPremultipliedOnWrite)
{
    test::TempDir d;
    Image img(4, 2, {"R", "G", "B", "A", "importance"});
    for (int i = 0; i < 8; ++i) {
        float* p = &img.data[std::size_t(i) * 5];
        p[0] = 0.8f, p[1] = 0.4f, p[2] = 1.0f, p[3] = float(i) / 8.0f, p[4] = 3.0f;
    }
    for (bool straight : {true, false}) {
        WriteOptions o;
        o.exrHalf = false;
        o.straightAlpha = straight;
        const std::string file = d / (straight ? "s.exr" : "p.exr");
        {
            FrameWriter w(file, 1, o);
            w.write(0, img);
            w.commit();
        }
        Imf::InputFile in(file.c_str());
        std::vector<float> r(8), a(8), imp(8);
        Imf::FrameBuffer fb;
        fb.insert("R", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(r.data()), 4, 16));
        fb.insert("A", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(a.data()), 4, 16));
        fb.insert("importance", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(imp.data()), 4, 16));
        in.setFrameBuffer(fb);
        in.readPixels(0, 1);
        for (int i = 0; i < 8; ++i) {
            const float alpha = float(i) / 8.0f;
            EXPECT_FLOAT_EQ(a[i], alpha);
            EXPECT_FLOAT_EQ(r[i], straight ? 0.8f * alpha : 0.8f) << i;
            EXPECT_FLOAT_EQ(imp[i], 3.0f); // data channels are not colour
        }
    }
    // PNG previews stay straight (the PNG convention): R is written as it is.
    WriteOptions o;
    o.straightAlpha = true;
    const cv::Mat m = cv::imdecode(encodePng(img, o), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(m.type(), CV_8UC4);
    EXPECT_EQ(m.at<cv::Vec4b>(0, 1)[2], encodeSrgb(0.8f, 8));
}
