// Volume and video inputs through the CLI as an attacker gives them (issue 9, cases 2, 9, 10
// and 12): one clean error line, fast, for lying headers, truncated or inflated .vdb files,
// raw layouts that wrap, FIFOs and devices, sizes past the memory budget; the file named is
// the file read; no third-party text before or inside the error line.
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "test_support.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <sys/stat.h>

using namespace cubist;
using cubist::test::slurp;
using cubist::test::spit;
using cubist::test::expectErrorLine;
using cubist::test::runCubist;
using cubist::test::runCubistFor;

namespace fs = std::filesystem;

namespace {

class HostileVolumeCli : public ::testing::Test {
protected:
    void SetUp() override
    {
        setenv("CUBIST_PROGRESS", "0", 1);
        sq = d / "sq.vdb";
        const auto r = runCubist({"ingest", test::sourcePath("data-samples/moving_square"), "-o", sq});
        ASSERT_EQ(r.status, 0) << r.err;
    }
    test::TempDir d;
    std::string sq;
};

} // namespace

// ---- case 2 ----

TEST_F(HostileVolumeCli, MetaImageWithNineDimensionsIsAnErrorNotAnAbort)
{
    spit(d / "d64.raw", std::string(64, '\x07'));
    spit(d / "n9.mhd", "NDims = 9\nDimSize = 2 2 2 2 2 2 2 2 2\nElementType = MET_UCHAR\nElementDataFile = d64.raw\n");
    expectErrorLine(runCubistFor(30, {"info", d / "n9.mhd"}), {"n9.mhd", "NDims", "9"});
    expectErrorLine(runCubistFor(30, {"ingest", d / "n9.mhd", "-o", d / "n9.vdb"}), {"n9.mhd", "NDims"});
    spit(d / "n9.mha", "NDims = 9\nDimSize = 2 2 2 2 2 2 2 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" +
                           std::string(64, '\x07'));
    expectErrorLine(runCubistFor(30, {"info", d / "n9.mha"}), {"n9.mha", "NDims"});
    EXPECT_FALSE(fs::exists(d / "n9.vdb"));
}

// ---- case 10 ----

TEST_F(HostileVolumeCli, LyingHeadersAreErrors)
{
    spit(d / "d64.raw", std::string(64, '\x07'));
    spit(d / "big.mhd", "NDims = 3\nDimSize = 1000 1000 1000\nElementType = MET_UCHAR\nElementDataFile = d64.raw\n");
    expectErrorLine(runCubistFor(30, {"ingest", d / "big.mhd", "-o", d / "big.vdb"}),
                    {"big.mhd", "1000x1000x1000", "d64.raw", "64 bytes"});
    spit(d / "n1000.mhd", "NDims = 1000\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = d64.raw\n");
    expectErrorLine(runCubistFor(30, {"info", d / "n1000.mhd"}), {"n1000.mhd", "NDims", "1000"});
    spit(d / "ten.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 10 10 10\n"
                        "SPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 1000\nSCALARS s float 1\nLOOKUP_TABLE default\n"
                        "1 2 3 4 5 6 7 8 9 10\n");
    expectErrorLine(runCubistFor(30, {"ingest", d / "ten.vtk", "-o", d / "ten.vdb"}), {"ten.vtk", "1000", "10"});
    EXPECT_FALSE(fs::exists(d / "big.vdb"));
    EXPECT_FALSE(fs::exists(d / "ten.vdb"));
}

// ---- case 9: .vdb files ----

TEST_F(HostileVolumeCli, TruncatedVdbFailsFastInCubistWords)
{
    const std::string all = slurp(sq);
    for (std::size_t n : {256, 466, 1024}) {
        SCOPED_TRACE(n);
        const std::string cut = d / ("t" + std::to_string(n) + ".vdb");
        spit(cut, all.substr(0, n));
        for (const auto& args : std::vector<std::vector<std::string>>{
                 {"info", cut}, {"slice", cut, "--time", "1", "-o", d / "s.png"}, {"ingest", cut, "-o", d / "x.vdb"}}) {
            const std::string line = expectErrorLine(runCubistFor(30, args), {cut, "truncated"});
            for (const char* raw : {"ValueError:", "LookupError", "bad_alloc", "IoError"})
                EXPECT_EQ(line.find(raw), std::string::npos) << line;
        }
    }
    EXPECT_FALSE(fs::exists(d / "s.png"));
}

TEST_F(HostileVolumeCli, InflatedVdbCountsFailFast)
{
    const std::string all = slurp(sq);
    auto patched = [&](std::size_t at, std::uint32_t v) {
        std::string b = all;
        for (int i = 0; i < 4; ++i) b[at + i] = char((v >> (8 * i)) & 0xff);
        return b;
    };
    spit(d / "count.vdb", patched(57, 0x7fffffffu)); // the file metadata count
    spit(d / "name.vdb", patched(61, 0xfffffff0u));  // the first metadata name's length
    for (const char* f : {"count.vdb", "name.vdb"}) {
        expectErrorLine(runCubistFor(30, {"info", d / f}), {d / f});
        expectErrorLine(runCubistFor(30, {"slice", d / f, "--time", "1", "-o", d / "s.png"}), {d / f});
    }
}

TEST_F(HostileVolumeCli, VdbMetadataThatLiesIsRefused)
{
    volume::Cube cube = volume::loadCube(sq);
    cube.info.width = 2147483647;
    volume::saveVdb(cube, d / "wide.vdb");
    for (const auto& args : std::vector<std::vector<std::string>>{
             {"info", d / "wide.vdb"},
             {"slice", d / "wide.vdb", "--time", "1", "-o", d / "s.png"},
             {"analyze", d / "wide.vdb", "--fields", "importance"},
             {"render", d / "wide.vdb", "--style", "slice", "-o", d / "out"}})
        expectErrorLine(runCubistFor(30, args), {"wide.vdb", "width", "2147483647"});
}

// ---- case 9: raw inputs ----

TEST_F(HostileVolumeCli, RawLayoutsAreParsedStrictlyAndChecked)
{
    spit(d / "e.raw", "");
    expectErrorLine(runCubistFor(30, {"ingest", d / "e.raw", "--raw-shape", "65536x32768x1073741824", "--raw-type",
                                      "float64", "-o", d / "r.vdb"}),
                    {"1073741824"});
    spit(d / "s.raw", std::string(64, '\x01'));
    expectErrorLine(runCubistFor(30, {"ingest", d / "s.raw", "--raw-shape", "2x2x99999999999", "--raw-type", "uint8",
                                      "-o", d / "r.vdb"}),
                    {"--raw-shape", "99999999999"});
    expectErrorLine(runCubistFor(30, {"ingest", d / "s.raw", "--raw-shape", "4x4x4", "--raw-type", "uint8",
                                      "--raw-header", "-5", "-o", d / "r.vdb"}),
                    {"--raw-header", "-5"});
    expectErrorLine(runCubistFor(30, {"ingest", d / "s.raw", "--raw-shape", "4x4x4x", "--raw-type", "uint8", "-o",
                                      d / "r.vdb"}),
                    {"--raw-shape", "4x4x4x"});
    expectErrorLine(runCubistFor(30, {"ingest", d / "s.raw", "--raw-shape", "4x4x8", "--raw-type", "uint8", "-o",
                                      d / "r.vdb"}),
                    {"s.raw", "holds 64 bytes", "128"});
    fs::create_directories(d / "dir.raw");
    expectErrorLine(runCubistFor(30, {"ingest", d / "dir.raw", "--raw-shape", "2x2x2", "--raw-type", "uint8", "-o",
                                      d / "r.vdb"}),
                    {"dir.raw", "folder"});
    expectErrorLine(runCubistFor(30, {"ingest", "/dev/zero", "--raw-shape", "2x2x2", "--raw-type", "uint8", "-o",
                                      d / "r.vdb"}),
                    {"/dev/zero", "not a regular file"});
    EXPECT_FALSE(fs::exists(d / "r.vdb"));
    const auto ok = runCubist({"ingest", d / "s.raw", "--raw-shape", "4x4x4", "--raw-type", "uint8", "-o", d / "r.vdb"});
    EXPECT_EQ(ok.status, 0) << ok.err;
}

// ---- case 9: FIFOs and devices as inputs ----

TEST_F(HostileVolumeCli, FifosAndDevicesAreRefusedAtOnce)
{
    std::vector<std::string> fifos;
    for (const char* name : {"f.mp4", "f.vdb", "f.mhd", "f.vti", "f.vtk", "f.nrrd", "f.exr", "f.png", "f.raw"}) {
        fifos.push_back(d / name);
        ASSERT_EQ(::mkfifo(fifos.back().c_str(), 0600), 0);
    }
    for (const auto& f : fifos) {
        SCOPED_TRACE(f);
        std::vector<std::string> extra;
        if (f.size() > 4 && f.substr(f.size() - 4) == ".raw") extra = {"--raw-shape", "2x2x2", "--raw-type", "uint8"};
        auto with = [&](std::vector<std::string> a) {
            a.insert(a.begin() + 2, extra.begin(), extra.end());
            return a;
        };
        expectErrorLine(runCubistFor(30, with({"ingest", f, "-o", d / "x.vdb"})), {f, "FIFO"});
        if (!extra.empty()) continue;
        expectErrorLine(runCubistFor(30, {"info", f}), {f, "FIFO"});
        expectErrorLine(runCubistFor(30, {"slice", f, "--time", "0", "-o", d / "s.png"}), {f, "FIFO"});
        expectErrorLine(runCubistFor(30, {"analyze", f, "--fields", "importance"}), {f, "FIFO"});
        expectErrorLine(runCubistFor(30, {"grow", f, "-o", d / "w.cbs"}), {f, "FIFO"});
        expectErrorLine(runCubistFor(30, {"render", f, "--style", "slice", "-o", d / "out"}), {f, "FIFO"});
    }
    // a device under a video or volume name, and a FIFO inside a sequence
    ASSERT_EQ(::symlink("/dev/zero", (d / "zero.mp4").c_str()), 0);
    ASSERT_EQ(::symlink("/dev/zero", (d / "zero.vdb").c_str()), 0);
    expectErrorLine(runCubistFor(30, {"ingest", d / "zero.mp4", "-o", d / "x.vdb"}), {"zero.mp4", "not a regular file"});
    expectErrorLine(runCubistFor(30, {"info", d / "zero.vdb"}), {"zero.vdb", "not a regular file"});
    expectErrorLine(runCubistFor(30, {"ingest", "/dev/zero", "-o", d / "x.vdb"}), {"/dev/zero", "not a regular file"});
    const std::string pattern = test::writePngSequence(d / "seq", 16, 16, 3);
    fs::remove(d / "seq/frame_0001.png");
    ASSERT_EQ(::mkfifo((d / "seq/frame_0001.png").c_str(), 0600), 0);
    expectErrorLine(runCubistFor(30, {"ingest", pattern, "-o", d / "x.vdb"}), {"frame_0001.png", "FIFO"});
    expectErrorLine(runCubistFor(30, {"ingest", d / "seq", "-o", d / "x.vdb"}), {"frame_0001.png", "FIFO"});
    EXPECT_FALSE(fs::exists(d / "x.vdb"));
    EXPECT_FALSE(fs::exists(d / "s.png"));
}

// ---- case 9: memory before work ----

TEST_F(HostileVolumeCli, SizesPastTheBudgetFailBeforeWork)
{
    expectErrorLine(runCubistFor(30, {"--max-memory", "1G", "slice", sq, "--time", "3", "--size", "30000x30000",
                                      "-o", d / "big.png"}),
                    {"30000x30000", "memory"});
    expectErrorLine(runCubistFor(30, {"--max-memory", "4G", "slice", sq, "--time", "3", "--size", "65536x65536",
                                      "-o", d / "big.png"}),
                    {"65536x65536", "memory"});
    expectErrorLine(runCubistFor(30, {"--max-memory", "1M", "ingest", test::sourcePath("data-samples/moving_square"),
                                      "--scale", "4", "-o", d / "m.vdb"}),
                    {"moving_square", "256x192x16", "memory"});
    expectErrorLine(runCubistFor(30, {"--max-memory", "1M", "ingest",
                                      test::sourcePath("data-samples/box_320x240_150f.mp4"), "-o", d / "m.vdb"}),
                    {"box_320x240_150f.mp4", "320x240x150", "memory"});
    EXPECT_FALSE(fs::exists(d / "big.png"));
    EXPECT_FALSE(fs::exists(d / "m.vdb"));
}

// ---- case 12 ----

TEST_F(HostileVolumeCli, TheFileNamedIsTheFileRead)
{
    const std::string line = expectErrorLine(
        runCubist({"slice", sq, "--time", "1", "--field", "nope", "-o", d / "s.png"}), {sq, "nope"});
    EXPECT_EQ(line.find("moving_square"), std::string::npos) << line;
    // info still shows what the cube was made from
    const auto r = runCubist({"info", sq});
    EXPECT_NE(r.out.find("moving_square"), std::string::npos) << r.out;
}

TEST_F(HostileVolumeCli, NothingBeforeTheErrorLine)
{
    spit(d / "junk.mp4", std::string(5000, 'x'));
    expectErrorLine(runCubistFor(30, {"ingest", d / "junk.mp4", "-o", d / "x.vdb"}), {"junk.mp4"});
    spit(d / "junk.vti", "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\"><ImageData WholeExtent=\"0 3 0 3 0 3\">");
    std::string line = expectErrorLine(runCubistFor(30, {"ingest", d / "junk.vti", "-o", d / "x.vdb"}), {"junk.vti"});
    EXPECT_EQ(line.find("vtk"), std::string::npos) << line;
    spit(d / "junk.nrrd", "NRRD0004\ntype: float\ndimension: 3\nsizes: 12 4 3\nencoding: raw\n\nxx");
    line = expectErrorLine(runCubistFor(30, {"ingest", d / "junk.nrrd", "-o", d / "x.vdb"}), {"junk.nrrd"});
    EXPECT_EQ(line.find("vtk"), std::string::npos) << line;
    spit(d / "nodata.mhd", "NDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = gone.raw\n");
    expectErrorLine(runCubistFor(30, {"ingest", d / "nodata.mhd", "-o", d / "x.vdb"}), {"gone.raw"});
    // a PNG frame with a damaged chunk after its header: no libpng text first
    const std::string pattern = test::writePngSequence(d / "seq", 16, 16, 2);
    std::string png = slurp(d / "seq/frame_0001.png");
    png.resize(png.size() / 2);
    spit(d / "seq/frame_0001.png", png);
    expectErrorLine(runCubistFor(30, {"ingest", pattern, "-o", d / "x.vdb"}), {"frame_0001.png"});
    // frames scaled to nothing
    line = expectErrorLine(runCubistFor(30, {"ingest", pattern, "--scale", "0", "-o", d / "x.vdb"}), {"--scale"});
    EXPECT_FALSE(fs::exists(d / "x.vdb"));
}
