// Round trips and real samples through the loaders and the .vdb writer.
#include <cubist/core/srgb.h>
#include <cubist/output/writers.h>
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include "cube_fixtures.h"
#include "test_support.h"

#include <cmath>
#include <half.h>
#include <filesystem>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

using namespace cubist;
using namespace cubist::volume;

namespace {

/// The time slice at frame t as sRGB codes of `bits` depth, in OpenCV's BGR layout.
cv::Mat frameCodes(const Cube& cube, int t, int bits)
{
    const Image img = sliceCube(cube, resolvePlane(PlaneSpec::time(t), cube.info), {Interp::Nearest});
    cv::Mat m(img.height, img.width, bits == 16 ? CV_16UC3 : CV_8UC3);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
            for (int c = 0; c < 3; ++c) {
                const auto code = encodeSrgb(img.at(x, y, c), bits);
                if (bits == 16) m.at<cv::Vec3w>(y, x)[2 - c] = code;
                else m.at<cv::Vec3b>(y, x)[2 - c] = std::uint8_t(code);
            }
    return m;
}

void expectSameImage(const cv::Mat& a, const cv::Mat& b, const std::string& what)
{
    ASSERT_EQ(a.size(), b.size()) << what;
    ASSERT_EQ(a.type(), b.type()) << what;
    cv::Mat diff;
    cv::absdiff(a, b, diff);
    EXPECT_EQ(cv::countNonZero(diff.reshape(1)), 0) << what;
}

} // namespace

TEST(RoundTrip, PngSequenceThroughVdbIsExact)
{
    for (int bits : {8, 16}) {
        test::TempDir d;
        const std::string pattern = test::writePngSequence(d / "png", 24, 16, 5, bits);
        Cube cube = loadCube(pattern);
        EXPECT_EQ(cube.info.width, 24);
        EXPECT_EQ(cube.info.height, 16);
        EXPECT_EQ(cube.info.depth, 5);
        EXPECT_EQ(cube.info.colorSpace, "linear-srgb");
        saveVdb(cube, d / "cube.vdb");
        const Cube back = loadCube(d / "cube.vdb");
        EXPECT_EQ(back.info.depth, 5);
        for (int t = 0; t < 5; ++t) {
            char name[64];
            std::snprintf(name, sizeof name, "/png/frame_%04d.png", t);
            const cv::Mat orig = cv::imread(d.path() + name, cv::IMREAD_UNCHANGED);
            expectSameImage(frameCodes(back, t, bits), orig, std::to_string(bits) + "-bit frame " + std::to_string(t));
        }
    }
}

TEST(RoundTrip, ExrSequenceThroughVdbIsExact)
{
    for (bool half : {false, true}) {
        test::TempDir d;
        std::vector<Image> frames;
        for (int k = 0; k < 3; ++k) {
            Image img(9, 7, {"R", "G", "B", "A"});
            for (int y = 0; y < 7; ++y)
                for (int x = 0; x < 9; ++x) {
                    img.at(x, y, 0) = 1e-3f * x + 0.37f * k;  // values above 1 and tiny ones
                    img.at(x, y, 1) = 17.25f * y;
                    img.at(x, y, 2) = (x + y + k) % 2 ? 0.0f : 0.5f;
                    img.at(x, y, 3) = 0.25f * ((x + k) % 5);
                }
            output::writeExr(img, d / ("f." + std::to_string(1001 + k) + ".exr"), half);
            frames.push_back(img);
        }
        const Cube cube = loadCube(d / "f.####.exr");
        ASSERT_TRUE(cube.hasField(kAlphaField));
        saveVdb(cube, d / "c.vdb");
        const Cube back = loadCube(d / "c.vdb");
        SliceOptions so{Interp::Nearest};
        so.alpha = true;
        for (int k = 0; k < 3; ++k) {
            const Image s = sliceCube(back, resolvePlane(PlaneSpec::time(k), back.info), so);
            for (int y = 0; y < 7; ++y)
                for (int x = 0; x < 9; ++x)
                    for (int c = 0; c < 4; ++c) {
                        const float want = half ? float(Imath::half(frames[k].at(x, y, c))) : frames[k].at(x, y, c);
                        ASSERT_EQ(s.at(x, y, c), want) << "half=" << half << " frame " << k << " (" << x << "," << y << ") c" << c;
                    }
        }
    }
}

// Lossy video: the stated tolerance is a PSNR of at least 30 dB on 8-bit codes (mp4v at
// OpenCV's default quality; measured 36 dB on the generated clip, whose flat grey and hard
// square edges are typical of what codecs must carry).
TEST(RoundTrip, LossyVideoWithinStatedTolerance)
{
    test::TempDir d;
    LoadOptions first12;
    first12.frames = parseFrameRange("0:11");
    const Cube cube = loadCube(test::sourcePath("data-samples/moving_square"), first12);
    {
        output::WriteOptions w;
        w.fps = 12;
        output::FrameWriter fw(d / "clip.avi", 12, w);
        for (int t = 0; t < 12; ++t) fw.write(t, sliceCube(cube, resolvePlane(PlaneSpec::time(t), cube.info)));
        fw.commit();
    }
    const Cube video = loadCube(d / "clip.avi");
    EXPECT_EQ(video.info.depth, 12);
    EXPECT_NEAR(video.info.fps, 12.0, 1e-6);
    double se = 0;
    long n = 0;
    for (int t = 0; t < 12; ++t) {
        cv::Mat a = frameCodes(video, t, 8), b = frameCodes(cube, t, 8), diff;
        a.convertTo(a, CV_64F);
        b.convertTo(b, CV_64F);
        diff = a - b;
        se += diff.dot(diff);
        n += long(diff.total() * diff.channels());
    }
    const double psnr = 10 * std::log10(255.0 * 255.0 / (se / n));
    EXPECT_GT(psnr, 30.0);
}

TEST(Samples, RealClipIngestsWithRightFramesSizeAndFps)
{
    const Cube cube = loadCube(test::sourcePath("data-samples/box_320x240_150f.mp4"));
    EXPECT_EQ(cube.info.kind, "video");
    EXPECT_EQ(cube.info.width, 320);
    EXPECT_EQ(cube.info.height, 240);
    EXPECT_EQ(cube.info.depth, 150);
    EXPECT_NEAR(cube.info.fps, 30000.0 / 1001.0, 1e-3);
    const auto fields = cube.fields();
    ASSERT_EQ(fields.size(), 1u);
    EXPECT_GE(fields[0].min, 0.0);
    EXPECT_LE(fields[0].max, 1.0);
    EXPECT_GT(fields[0].max, 0.5); // a real, lit scene
}

TEST(Samples, RealClipFramesAndScaleLoadOnlyWhatIsAsked)
{
    LoadOptions o;
    o.frames = parseFrameRange("100:119");
    o.scale = 0.5;
    const Cube cube = loadCube(test::sourcePath("data-samples/box_320x240_150f.mp4"), o);
    EXPECT_EQ(cube.info.depth, 20);
    EXPECT_EQ(cube.info.firstFrame, 100);
    EXPECT_EQ(cube.info.width, 160);
    EXPECT_EQ(cube.info.height, 120);
    // Frame 100 of the whole clip, shrunk in linear light, equals frame 0 of the subset.
    const Cube all = loadCube(test::sourcePath("data-samples/box_320x240_150f.mp4"));
    double sumAll = 0, sumSub = 0;
    const Image a = sliceCube(all, resolvePlane(PlaneSpec::time(100), all.info), {Interp::Nearest});
    const Image b = sliceCube(cube, resolvePlane(PlaneSpec::time(0), cube.info), {Interp::Nearest});
    for (float v : a.data) sumAll += v;
    for (float v : b.data) sumSub += v;
    EXPECT_NEAR(sumSub / b.data.size(), sumAll / a.data.size(), 1e-4);
}

// The generated clip: an 8x8 white square with its top-left corner at (6 + 2k, 7 + k) in
// frame k, on grey (data-samples/README.md).
TEST(Samples, GeneratedClipHasItsKnownMotion)
{
    const Cube cube = loadCube(test::sourcePath("data-samples/moving_square"));
    ASSERT_EQ(cube.info.depth, 16);
    ASSERT_EQ(cube.info.width, 64);
    ASSERT_EQ(cube.info.height, 48);
    for (int k = 0; k < 16; ++k) {
        const Image f = sliceCube(cube, resolvePlane(PlaneSpec::time(k), cube.info), {Interp::Nearest});
        double sx = 0, sy = 0, n = 0;
        for (int y = 0; y < f.height; ++y)
            for (int x = 0; x < f.width; ++x)
                if (f.at(x, y, 0) > 0.9f) {
                    sx += x;
                    sy += y;
                    n += 1;
                }
        EXPECT_EQ(n, 64) << "frame " << k;
        EXPECT_DOUBLE_EQ(sx / n, 6 + 2 * k + 3.5) << "frame " << k;
        EXPECT_DOUBLE_EQ(sy / n, 7 + k + 3.5) << "frame " << k;
    }
}

TEST(Vdb, HeaderHasInfoAndRangesWithoutVoxels)
{
    test::TempDir d;
    Cube cube = test::analyticCube(20, 10, 30, [](double x, double y, double z) { return x + 2 * y - z; });
    cube.info.kind = "volume";
    cube.info.spacing = {0.5, 0.5, 2};
    cube.info.origin = {1, 2, 3};
    for (auto& g : cube.grids()->grids) g->setTransform(cubeTransform(cube.info));
    saveVdb(cube, d / "a.vdb");
    const Cube h = readVdbHeader(d / "a.vdb");
    EXPECT_EQ(h.info.width, 20);
    EXPECT_EQ(h.info.height, 10);
    EXPECT_EQ(h.info.depth, 30);
    EXPECT_DOUBLE_EQ(h.info.spacing.z, 2);
    EXPECT_DOUBLE_EQ(h.info.origin.y, 2);
    const auto f = h.fields();
    ASSERT_EQ(f.size(), 1u);
    EXPECT_DOUBLE_EQ(f[0].min, -29);
    EXPECT_DOUBLE_EQ(f[0].max, 19 + 18);
    EXPECT_EQ(floatGrid(h, "value")->tree().leafCount(), 0u); // no voxels were read
}

TEST(Vdb, WindowReadsOnlyTheWindow)
{
    test::TempDir d;
    const Cube cube = test::analyticCube(16, 16, 64, [](double x, double, double z) { return 1 + x + 100 * z; });
    saveVdb(cube, d / "a.vdb");
    LoadOptions o;
    o.window = VoxelBox{{0, 0, 40}, {15, 15, 41}};
    const Cube w = loadCube(d / "a.vdb", o);
    const auto g = floatGrid(w, "value");
    const auto box = g->evalActiveVoxelBoundingBox();
    EXPECT_EQ(box.min().z(), 40);
    EXPECT_EQ(box.max().z(), 41);
    EXPECT_EQ(g->activeVoxelCount(), 16u * 16u * 2u);
    EXPECT_LE(g->tree().leafCount(), 4u); // one leaf deep in t, 2x2 leaves across
    // Values inside the window are intact and slices there are exact.
    EXPECT_FLOAT_EQ(sampleAt(w, "value", {3, 4, 41}, Interp::Nearest)[0], 1 + 3 + 4100);
}

TEST(Vdb, FramesCropShiftsTime)
{
    test::TempDir d;
    const Cube cube = test::analyticCube(8, 8, 40, [](double, double, double z) { return 1 + z; });
    saveVdb(cube, d / "a.vdb");
    LoadOptions o;
    o.frames = parseFrameRange("13:20");
    const Cube c = loadCube(d / "a.vdb", o);
    EXPECT_EQ(c.info.depth, 8);
    EXPECT_EQ(c.info.firstFrame, 13);
    EXPECT_FLOAT_EQ(sampleAt(c, "value", {2, 2, 0}, Interp::Nearest)[0], 14);
    EXPECT_FLOAT_EQ(sampleAt(c, "value", {2, 2, 7}, Interp::Nearest)[0], 21);
    saveVdb(c, d / "b.vdb");
    EXPECT_EQ(readVdbHeader(d / "b.vdb").info.firstFrame, 13);
}

TEST(Vdb, SparseBackgroundIsNotStored)
{
    const Cube cube = test::analyticCube(64, 64, 64, [](double x, double y, double z) {
        return (x < 8 && y < 8 && z < 8) ? 1.0 : 0.0;
    });
    const auto g = floatGrid(cube, "value");
    EXPECT_EQ(g->activeVoxelCount(), 512u);
    EXPECT_EQ(g->tree().leafCount(), 0u); // the one full leaf became a tile
    // What remains is the tree's fixed upper nodes (one 32^3 internal node is ~300 KB),
    // well under the 1 MiB of a dense float volume.
    EXPECT_LT(g->memUsage(), 64u * 64u * 64u * 4u / 3u);
}

TEST(Io, TheRefusalOfAnUnknownInputNamesEveryVideoExtensionDetectSourceTakes)
{
    // the refusal's list of videos once lacked .m2ts .mjpeg .mjpg .nut .dv, which were read
    test::TempDir d;
    test::spit(d / "notes.txt", "hello");
    std::string m;
    try {
        loadCube(d / "notes.txt");
        ADD_FAILURE() << "notes.txt was loaded";
    } catch (const Error& e) {
        m = e.what();
    }
    EXPECT_NE(m.find(supportedFormats()), std::string::npos) << m;
    // named as a word of the list: ".ts" inside ".mts" or ".m2ts" is not ".ts" named
    const auto named = [&m](const std::string& ext) {
        for (auto at = m.find(ext); at != std::string::npos; at = m.find(ext, at + 1)) {
            const char before = at > 0 ? m[at - 1] : '\0', after = at + ext.size() < m.size() ? m[at + ext.size()] : '\0';
            if ((before == ' ' || before == '(') && (after == ' ' || after == ')' || after == ',')) return true;
        }
        return false;
    };
    ASSERT_GE(videoExtensions().size(), 22u);
    for (const std::string& ext : videoExtensions()) {
        EXPECT_EQ(detectSource(d / ("clip" + ext)), SourceKind::Video) << ext;
        EXPECT_TRUE(named(ext)) << ext << " is read as a video but not named in: " << m;
    }
    EXPECT_FALSE(named(".txt")); // (the check can fail: the message names .txt only in quotes)
}
