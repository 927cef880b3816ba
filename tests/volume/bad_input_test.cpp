// Every bad input named by the foundation issue: one clear error naming the file and the
// problem, never a crash. (The CLI tests check exit codes and that no output is left.)
#include <cubist/core/error.h>
#include <cubist/output/writers.h>
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include "cube_fixtures.h"
#include "test_support.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <limits>
#include <opencv2/imgcodecs.hpp>

using namespace cubist;
using namespace cubist::volume;
namespace fs = std::filesystem;

namespace {

/// Expects loadCube(path) to throw an Error whose one-line message contains every `parts`.
void expectLoadError(const std::string& path, const std::vector<std::string>& parts, const LoadOptions& o = {})
{
    try {
        loadCube(path, o);
        ADD_FAILURE() << "no error for " << path;
    } catch (const Error& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
    }
}

void copyPrefix(const std::string& from, const std::string& to, double fraction)
{
    std::ifstream in(from, std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(to, std::ios::binary).write(all.data(), std::streamsize(all.size() * fraction));
}

} // namespace

TEST(BadInput, MissingFiles)
{
    expectLoadError("/nonexistent/clip.mp4", {"/nonexistent/clip.mp4", "no such file"});
    expectLoadError("/nonexistent/cube.vdb", {"/nonexistent/cube.vdb", "no such file"});
    expectLoadError("/nonexistent/vol.vti", {"/nonexistent/vol.vti", "no such file"});
    expectLoadError("/nonexistent/f.####.exr", {"/nonexistent/f.####.exr"});
    expectLoadError("/nonexistent/one.png", {"/nonexistent/one.png", "no such file"});
}

TEST(BadInput, CorruptAndTruncatedVideo)
{
    test::TempDir d;
    { std::ofstream(d / "junk.mp4") << std::string(5000, 'x'); }
    expectLoadError(d / "junk.mp4", {"junk.mp4", "cannot open as video"});
    copyPrefix(test::sourcePath("data-samples/box_320x240_150f.mp4"), d / "cut.mp4", 0.5);
    expectLoadError(d / "cut.mp4", {"cut.mp4", "truncated"});
}

TEST(BadInput, CorruptAndTruncatedVdb)
{
    test::TempDir d;
    const Cube cube = test::analyticCube(32, 32, 32, [](double x, double y, double z) { return 1 + x * y + z; });
    saveVdb(cube, d / "a.vdb");
    copyPrefix(d / "a.vdb", d / "cut.vdb", 0.6);
    expectLoadError(d / "cut.vdb", {"cut.vdb", "cannot read .vdb"});
    { std::ofstream(d / "junk.vdb") << std::string(3000, '\x07'); }
    expectLoadError(d / "junk.vdb", {"junk.vdb"});
    EXPECT_THROW(readVdbHeader(d / "junk.vdb"), IoError);
}

TEST(BadInput, ZeroFrames)
{
    test::TempDir d;
    fs::create_directories(d / "empty");
    expectLoadError(d / "empty", {"empty", "no image files"});
    expectLoadError(d / "nothing_%04d.png", {"nothing_%04d.png", "no files match"});
}

TEST(BadInput, FrameSizeChangesInsideASequence)
{
    test::TempDir d;
    test::writePngSequence(d / "seq", 16, 12, 3);
    cv::imwrite(d / "seq/frame_0003.png", cv::Mat(13, 16, CV_8UC3, cv::Scalar(1, 2, 3)));
    expectLoadError(d / "seq/frame_%04d.png", {"frame_0003.png", "16x13", "expected 16x12"});
}

TEST(BadInput, GapInANumberedSequence)
{
    test::TempDir d;
    test::writePngSequence(d / "seq", 8, 8, 4);
    fs::remove(d / "seq/frame_0002.png");
    expectLoadError(d / "seq/frame_%04d.png", {"frame number 2 is missing"});
}

TEST(BadInput, UnsupportedPixelTypes)
{
    test::TempDir d;
    fs::create_directories(d / "tif");
    cv::imwrite(d / "tif/a.tif", cv::Mat(4, 4, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5)));
    expectLoadError(d / "tif", {"a.tif", "unsupported pixel type"});
    // An EXR whose channels are 32-bit unsigned integers.
    fs::create_directories(d / "exr");
    {
        Imf::Header h(4, 4);
        std::vector<unsigned> px(16, 7);
        Imf::FrameBuffer fb;
        for (const char* c : {"R", "G", "B"}) {
            h.channels().insert(c, Imf::Channel(Imf::UINT));
            fb.insert(c, Imf::Slice(Imf::UINT, reinterpret_cast<char*>(px.data()), 4, 16));
        }
        Imf::OutputFile out((d / "exr/u.0001.exr").c_str(), h);
        out.setFrameBuffer(fb);
        out.writePixels(4);
    }
    expectLoadError(d / "exr/u.####.exr", {"u.0001.exr", "UINT", "expected HALF or FLOAT"});
    { std::ofstream(d / "exr/bad.0001.exr") << "not an exr"; }
    expectLoadError(d / "exr/bad.####.exr", {"bad.0001.exr", "cannot read EXR"});
}

TEST(BadInput, NanOrInfInAVolume)
{
    test::TempDir d;
    fs::create_directories(d / "exr");
    Image img(4, 3, {"R", "G", "B"});
    img.at(2, 1, 1) = std::numeric_limits<float>::quiet_NaN();
    output::writeExr(img, d / "exr/n.0001.exr", false);
    expectLoadError(d / "exr/n.####.exr", {"NaN", "(2, 1, 0)"});

    std::vector<float> raw(2 * 2 * 2, 1.0f);
    raw[5] = std::numeric_limits<float>::infinity();
    std::ofstream(d / "v.raw", std::ios::binary).write(reinterpret_cast<char*>(raw.data()), 32);
    LoadOptions o;
    o.raw = RawLayout{{2, 2, 2}, "float32", "value", 0};
    expectLoadError(d / "v.raw", {"v.raw", "Inf", "(1, 0, 1)"}, o);

    // A .vdb written by someone else with a NaN voxel.
    initOpenVdb();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    g->tree().setValue(openvdb::Coord(3, 4, 5), std::numeric_limits<float>::quiet_NaN());
    g->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
    openvdb::io::File(d / "nan.vdb").write({g});
    expectLoadError(d / "nan.vdb", {"nan.vdb", "NaN", "density", "(3, 4, 5)"});
}

TEST(BadInput, PlaneThatMissesTheVolume)
{
    const Cube cube = test::analyticCube(8, 8, 8, [](double, double, double) { return 1; });
    const auto g = resolvePlane(PlaneSpec::time(20), cube.info);
    try {
        sliceWindow({g}, cube.info, Interp::Linear);
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("misses the volume"), std::string::npos);
    }
    const auto oblique = resolvePlane(PlaneSpec::pointNormal({100, 100, 100}, {1, 1, 1}), cube.info);
    EXPECT_THROW(sliceWindow({oblique}, cube.info, Interp::Linear), ValueError);
}

TEST(BadInput, FramesOutOfRange)
{
    LoadOptions o;
    o.frames = parseFrameRange("10:200");
    expectLoadError(test::sourcePath("data-samples/moving_square"), {"moving_square", "out of range", "0:15"}, o);
    o.frames = parseFrameRange("140:160");
    expectLoadError(test::sourcePath("data-samples/box_320x240_150f.mp4"), {"out of range", "0:149"}, o);
}

TEST(BadInput, BadScale)
{
    LoadOptions o;
    o.scale = 0;
    expectLoadError(test::sourcePath("data-samples/moving_square"), {"LoadOptions::scale"}, o); // the CLI says --scale
}

TEST(BadInput, VdbWithoutUsableGridsOrNamedGridMissing)
{
    test::TempDir d;
    initOpenVdb();
    auto g = openvdb::Int32Grid::create(0);
    g->setName("labels");
    g->tree().setValue(openvdb::Coord(1, 1, 1), 3);
    openvdb::io::File(d / "int.vdb").write({g});
    expectLoadError(d / "int.vdb", {"int.vdb", "no float or vec3 grid"});
    LoadOptions o;
    o.fields = {"labels"};
    expectLoadError(d / "int.vdb", {"labels", "int32"}, o);
    o.fields = {"nope"};
    expectLoadError(d / "int.vdb", {"no grid named 'nope'", "labels"}, o);
}
