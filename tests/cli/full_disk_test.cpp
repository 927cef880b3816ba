// Outputs that are never truncated (issue 9, case 7): every writer run into a full disk (a 2 MB
// tmpfs, mounted here: the suite runs as root) fails with one line naming the file, commits
// nothing, leaves the valid file that was there untouched and no temporaries behind. Also
// analysis that never crashes (case 3) and `analyze`'s honest reports (cache failures, results
// that would be discarded).
#include "test_support.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <iterator>
#include <map>
#include <ImfFrameBuffer.h>
#include <ImfInputFile.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sys/mount.h>
#include <sys/statvfs.h>

using namespace cubist;
namespace fs = std::filesystem;

namespace {
const std::string kClip = test::sourcePath("data-samples/box_320x240_150f.mp4");
const std::string kSquare = test::sourcePath("data-samples/moving_square");

std::string bytesOf(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

class FullDisk : public ::testing::Test {
protected:
    void SetUp() override
    {
        mDisk = mTmp / "small";
        fs::create_directory(mDisk);
        if (::mount("tmpfs", mDisk.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=2m") != 0)
            GTEST_SKIP() << "cannot mount a tmpfs at " << mDisk << " (" << std::strerror(errno)
                         << "): the full-disk tests need root";
        mMounted = true;
        // The small cube every test reads, outside the small disk.
        const auto r = test::runCubist({"ingest", kSquare, "-o", mTmp / "sq.vdb"});
        ASSERT_EQ(r.status, 0) << r.err;
    }
    void TearDown() override
    {
        if (mMounted) ::umount2(mDisk.c_str(), MNT_DETACH);
    }
    std::string disk(const std::string& name) const { return mDisk + "/" + name; }
    /// Fills the small disk until `leave` bytes are free.
    void fill(std::size_t leave)
    {
        struct statvfs s {};
        ASSERT_EQ(::statvfs(mDisk.c_str(), &s), 0);
        const std::size_t freeBytes = std::size_t(s.f_bavail) * s.f_frsize;
        ASSERT_GT(freeBytes, leave);
        std::ofstream out(disk("filler"), std::ios::binary);
        const std::string block(freeBytes - leave, 'x');
        out.write(block.data(), std::streamsize(block.size()));
        out.close();
        ASSERT_TRUE(out.good()) << "could not fill the small disk";
    }
    /// What a failed write must leave: the files that were there, byte for byte, and no other.
    void expectUntouched(const std::map<std::string, std::string>& before)
    {
        std::vector<std::string> want;
        for (const auto& [path, bytes] : before) {
            want.push_back(path);
            EXPECT_TRUE(bytesOf(path) == bytes) << path << " was changed";
        }
        std::sort(want.begin(), want.end());
        EXPECT_EQ(test::listFiles(mDisk), want) << "temporaries or partial files were left";
        for (const auto& e : fs::directory_iterator(mDisk))
            EXPECT_TRUE(e.is_regular_file()) << e.path() << " left behind";
    }
    std::map<std::string, std::string> snapshot()
    {
        std::map<std::string, std::string> s;
        for (const auto& f : test::listFiles(mDisk)) s[f] = bytesOf(f);
        return s;
    }
    std::string sq() const { return mTmp / "sq.vdb"; }

    test::TempDir mTmp;
    std::string mDisk;
    bool mMounted = false;
};
} // namespace

TEST_F(FullDisk, IngestToVdbFailsAndKeepsTheValidCube)
{
    // A valid small cube at the target first; then 20 frames of 320x240 do not fit.
    ASSERT_EQ(test::runCubist({"ingest", kSquare, "-o", disk("c.vdb")}).status, 0);
    const auto before = snapshot();
    const auto r = test::runCubist({"ingest", kClip, "--frames", "0:19", "-o", disk("c.vdb")});
    test::expectErrorLine(r, {disk("c.vdb"), "No space left on device"});
    EXPECT_EQ(r.out.find("wrote"), std::string::npos) << r.out;
    expectUntouched(before);
    EXPECT_EQ(test::runCubist({"info", disk("c.vdb")}).status, 0);
}

TEST_F(FullDisk, IngestToVtiFailsAndKeepsTheValidFile)
{
    ASSERT_EQ(test::runCubist({"ingest", kSquare, "-o", disk("c.vti")}).status, 0);
    const auto before = snapshot();
    const auto r = test::runCubist({"ingest", kClip, "--frames", "0:19", "-o", disk("c.vti")});
    test::expectErrorLine(r, {disk("c.vti"), "No space left on device"});
    EXPECT_EQ(r.out.find("wrote"), std::string::npos) << r.out;
    expectUntouched(before);
}

TEST_F(FullDisk, AnalyzeOutputFails)
{
    ASSERT_EQ(test::runCubist({"analyze", sq(), "--fields", "importance", "--no-cache", "-o", disk("d.vdb")}).status, 0);
    fill(8 * 1024);
    const auto before = snapshot();
    const auto r = test::runCubist({"analyze", sq(), "--fields", "importance,orientation", "--no-cache", "-o", disk("d.vdb")});
    test::expectErrorLine(r, {disk("d.vdb"), "No space left on device"});
    EXPECT_EQ(r.out.find("wrote"), std::string::npos) << r.out;
    expectUntouched(before);
}

TEST_F(FullDisk, Mp4WithLittleRoomFailsInsteadOfLosingItsIndex)
{
    ASSERT_EQ(test::runCubist({"slice", sq(), "--time", "0:3", "-o", disk("a.mp4")}).status, 0);
    fill(8 * 1024);
    const auto before = snapshot();
    const auto r = test::runCubist({"slice", kClip, "--frames", "0:29", "--time", "0:29", "-o", disk("a.mp4")});
    test::expectErrorLine(r, {disk("a.mp4"), "No space left on device"});
    expectUntouched(before);
    cv::VideoCapture cap(disk("a.mp4"));
    ASSERT_TRUE(cap.isOpened());
    EXPECT_EQ(int(cap.get(cv::CAP_PROP_FRAME_COUNT)), 4); // the old video, whole
}

TEST_F(FullDisk, ExrAndPngSequencesFail)
{
    for (const std::string pattern : {"f.####.exr", "p.####.png"}) {
        SCOPED_TRACE(pattern);
        ASSERT_EQ(test::runCubist({"slice", sq(), "--time", "0", "-o", disk(pattern)}).status, 0);
    }
    fill(8 * 1024);
    const auto before = snapshot();
    for (const std::string pattern : {"f.####.exr", "p.####.png"}) {
        SCOPED_TRACE(pattern);
        const auto r = test::runCubist({"slice", kClip, "--frames", "0:29", "--time", "0:29", "-o", disk(pattern)});
        const std::string line = test::expectErrorLine(r, {mDisk, "No space left on device"});
        EXPECT_EQ(line.find("cubist-tmp"), std::string::npos) << "names a temporary: " << line;
        expectUntouched(before);
    }
}

TEST_F(FullDisk, SolidsAndVtpFail)
{
    ASSERT_EQ(test::runCubist({"grow", sq(), "-o", disk("s.cbs"), "--vtp", disk("s.vtp")}).status, 0);
    fill(4 * 1024);
    const auto before = snapshot();
    auto r = test::runCubist({"grow", sq(), "--separation", "2", "-o", disk("s.cbs")});
    test::expectErrorLine(r, {disk("s.cbs")});
    expectUntouched(before);
    r = test::runCubist({"grow", sq(), "--separation", "2", "-o", mTmp / "s.cbs", "--vtp", disk("s.vtp")});
    test::expectErrorLine(r, {disk("s.vtp"), "No space left on device"});
    expectUntouched(before);
}

// Issue 9, "a failed cache write still prints computed, cached in ...".
TEST_F(FullDisk, AFailedCacheWriteIsReportedNotClaimed)
{
    ASSERT_EQ(test::runCubist({"ingest", kSquare, "-o", disk("sq.vdb")}).status, 0);
    fill(4 * 1024);
    const auto before = snapshot();
    const auto r = test::runCubist({"analyze", disk("sq.vdb"), "--fields", "importance,orientation"});
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.out.find("cached in"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("importance: computed"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("cubist: note: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("not cached"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
    expectUntouched(before); // no cache folder, no temporaries
}

// Issue 9: `analyze --frames` or `--no-cache` without -o computed a result and threw it away.
TEST(AnalyzeKeepsItsResult, RefusesWorkWhoseResultWouldBeDiscarded)
{
    test::TempDir d;
    ASSERT_EQ(test::runCubist({"ingest", kSquare, "-o", d / "sq.vdb"}).status, 0);
    for (const auto& extra : std::vector<std::vector<std::string>>{{"--no-cache"}, {"--frames", "0:3"}}) {
        std::vector<std::string> args{"analyze", d / "sq.vdb", "--fields", "importance"};
        args.insert(args.end(), extra.begin(), extra.end());
        const auto r = test::runCubist(args);
        test::expectErrorLine(r, {extra.front(), "-o"});
        EXPECT_TRUE(r.out.empty()) << r.out;
        EXPECT_FALSE(fs::exists(d / "sq.vdb.cubist-cache"));
        // Refused up front: before the input is even read.
        args[1] = d / "missing.vdb";
        test::expectErrorLine(test::runCubist(args), {"-o"});
    }
}

// Issue 9, case 3, through the CLI: wide, short frames crashed DIS (SIGSEGV, nothing printed).
TEST(FlowCli, WideShortAndTinyFramesGiveAFlow)
{
    test::TempDir d;
    for (const auto& [w, h] : std::vector<std::pair<int, int>>{{80, 24}, {2000, 16}, {2, 2}}) {
        const std::string name = std::to_string(w) + "x" + std::to_string(h);
        SCOPED_TRACE(name);
        const std::string seq = test::writePngSequence(d / name, w, h, 3);
        ASSERT_EQ(test::runCubist({"ingest", seq, "-o", d / (name + ".vdb")}).status, 0);
        for (const char* preset : {"0", "1"}) {
            const auto r = test::runCubistFor(30, {"analyze", d / (name + ".vdb"), "--fields", "flow", "--dis-preset", preset});
            EXPECT_EQ(r.status, 0) << r.err;
            EXPECT_TRUE(r.err.empty()) << r.err;
            EXPECT_NE(r.out.find("flow: computed"), std::string::npos) << r.out;
            fs::remove_all(d / (name + ".vdb.cubist-cache"));
        }
    }
}

// Issue 9: `slice --alpha` EXR was straight alpha while `render` EXR is premultiplied (the EXR
// convention). Disabled until apps/cubist/cmd_slice.cpp declares its images straight
// (`w.straightAlpha = a->alpha;`): output::FrameWriter then premultiplies R, G, B for EXR.
TEST(SliceAlpha, ExrIsPremultipliedLikeRender)
{
    test::TempDir d;
    fs::create_directories(d / "rgba");
    for (int k = 0; k < 2; ++k) {
        cv::Mat m(8, 8, CV_8UC4, cv::Scalar(40, 80, 255, 128)); // BGRA: red, half covered
        cv::imwrite(d / ("rgba/f_" + std::to_string(k) + ".png"), m);
    }
    ASSERT_EQ(test::runCubist({"ingest", d / "rgba/f_%d.png", "-o", d / "a.vdb"}).status, 0);
    const auto r = test::runCubist({"slice", d / "a.vdb", "--time", "0", "--alpha", "--float", "-o", d / "s.exr"});
    ASSERT_EQ(r.status, 0) << r.err;
    Imf::InputFile in((d / "s.exr").c_str());
    std::vector<float> red(64), a(64);
    Imf::FrameBuffer fb;
    fb.insert("R", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(red.data()), 4, 32));
    fb.insert("A", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(a.data()), 4, 32));
    in.setFrameBuffer(fb);
    in.readPixels(0, 7);
    EXPECT_NEAR(a[27], 128.0 / 255.0, 1e-6);
    EXPECT_NEAR(red[27], 1.0 * a[27], 1e-6) << "R is straight (1.0), not premultiplied";
}

TEST_F(FullDisk, AStreamedAnalysisThatCannotBeCachedFailsInOneLine)
{
    // A chunked cube outside the small disk, its cache on it: nothing can be kept, so the
    // command fails (a streamed cube's fields are not held) and leaves nothing behind.
    ASSERT_EQ(test::runCubist({"ingest", kSquare, "-o", mTmp / "long.vdb", "--chunk-frames", "8"}).status, 0);
    fill(4 * 1024);
    const auto before = snapshot();
    const auto r = test::runCubist({"analyze", mTmp / "long.vdb", "--fields", "all", "--cache-dir", disk("cache")});
    test::expectErrorLine(r, {"long.vdb", "could not be cached", "No space left on device", "nothing was kept"});
    EXPECT_EQ(r.out, "");
    expectUntouched(before);
}
