// Issue 14, item 6, through the command line: `cubist info` and `cubist ingest` read SLC,
// rectilinear and structured grids (.vtr, legacy .vtk) and PLOT3D (the blunt-fin sample),
// say on stderr that a grid was resampled, carry spacing and origin into the .vdb, take
// --resample and --q; bad files fail with one error line naming the file and the value, no
// VTK text and no output file; other formats are refused with the list of those read.
#include "test_support.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

using namespace cubist;
using cubist::test::expectErrorLine;
using cubist::test::runCubist;
using cubist::test::runCubistFor;
using cubist::test::spit;

namespace fs = std::filesystem;

namespace {

std::string slc(int X, int Y, int Z, std::size_t voxels)
{
    std::string s = "11111\n" + std::to_string(X) + " " + std::to_string(Y) + " " + std::to_string(Z) +
                    " 8\n0.5 2 3\n0 0 0\n0\n1 1 X" + std::string(3, '\x10');
    for (std::size_t i = 0; i < voxels; ++i) s.push_back(char(1 + i % 200));
    return s;
}

const std::string kRectVtk = "# vtk DataFile Version 3.0\ncubist test\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 2 2\n"
                             "X_COORDINATES 3 float\n0 1 3\nY_COORDINATES 2 float\n-1 1\nZ_COORDINATES 2 float\n5 6\n"
                             "POINT_DATA 12\nSCALARS f float 1\nLOOKUP_TABLE default\n1 2 3 4 5 6 7 8 9 10 11 12\n";

std::string vtr(const std::string& xs)
{
    return "<?xml version=\"1.0\"?>\n<VTKFile type=\"RectilinearGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
           "<RectilinearGrid WholeExtent=\"0 2 0 1 0 1\">\n<Piece Extent=\"0 2 0 1 0 1\">\n"
           "<PointData><DataArray type=\"Float32\" Name=\"f\" format=\"ascii\">1 2 3 4 5 6 7 8 9 10 11 12</DataArray></PointData>\n"
           "<Coordinates>\n<DataArray type=\"Float32\" format=\"ascii\">" +
           xs +
           "</DataArray>\n<DataArray type=\"Float32\" format=\"ascii\">-1 1</DataArray>\n"
           "<DataArray type=\"Float32\" format=\"ascii\">5 6</DataArray>\n</Coordinates>\n</Piece>\n</RectilinearGrid>\n</VTKFile>\n";
}

/// A sheared 2 x 2 x 2 structured grid, ASCII legacy.
std::string structuredVtk(const std::string& scalars)
{
    return "# vtk DataFile Version 3.0\ncubist test\nASCII\nDATASET STRUCTURED_GRID\nDIMENSIONS 2 2 2\nPOINTS 8 float\n"
           "0 0 0 1 0 0 0.5 1 0 1.5 1 0 0 0 1 1 0 1 0.5 1 1 1.5 1 1\n"
           "POINT_DATA 8\nSCALARS rho float 1\nLOOKUP_TABLE default\n" +
           scalars + "\n";
}

/// The value after a label in `cubist info`'s output ("spacing     1 2 3" -> "1 2 3").
std::string infoLine(const std::string& out, const std::string& label)
{
    const auto at = out.find("\n" + label + " ");
    if (at == std::string::npos) return "";
    const auto end = out.find('\n', at + 1);
    return out.substr(at + 1, end - at - 1);
}

class VolumeReadersCli : public ::testing::Test {
protected:
    void SetUp() override { setenv("CUBIST_PROGRESS", "0", 1); }
    test::TempDir d;
};

} // namespace

TEST_F(VolumeReadersCli, InfoAndIngestReadEachFormat)
{
    spit(d / "v.slc", slc(5, 4, 3, 60));
    spit(d / "r.vtk", kRectVtk);
    spit(d / "r.vtr", vtr("0 1 3"));
    spit(d / "s.vtk", structuredVtk("1 2 3 4 5 6 7 8"));
    const std::string fin = test::sourcePath("data-samples/bluntfin/bluntfinxyz.bin");
    struct Case {
        std::string input, size, note;
    };
    const std::vector<Case> cases = {
        {d / "v.slc", "5 x 4 x 3", ""},
        {d / "r.vtk", "3 x 2 x 2", "resampled a rectilinear 3x2x2 grid onto 3x2x2 image points"},
        {d / "r.vtr", "3 x 2 x 2", "resampled a rectilinear 3x2x2 grid onto 3x2x2 image points"},
        {d / "s.vtk", "2 x 2 x 2", "resampled a curvilinear 2x2x2 grid onto 2x2x2 image points"},
        {fin, "40 x 32 x 32", "resampled a curvilinear 40x32x32 grid onto 40x32x32 image points"},
    };
    int k = 0;
    for (const auto& c : cases) {
        SCOPED_TRACE(c.input);
        const auto info = runCubist({"info", c.input});
        ASSERT_EQ(info.status, 0) << info.err;
        EXPECT_NE(info.out.find("size        " + c.size + " voxels"), std::string::npos) << info.out;
        if (c.note.empty()) {
            EXPECT_EQ(info.err, "");
        } else {
            // exactly one line on stderr: the note
            EXPECT_EQ(info.err.compare(0, 14, "cubist: note: "), 0) << info.err;
            EXPECT_EQ(info.err.find('\n'), info.err.size() - 1) << info.err;
            EXPECT_NE(info.err.find(c.note), std::string::npos) << info.err;
            EXPECT_NE(info.err.find("vtkResampleToImage, linear"), std::string::npos) << info.err;
            EXPECT_NE(info.out.find("vtkValidPointMask"), std::string::npos) << info.out;
        }
        // ingest: the .vdb holds the same size, spacing and origin
        const std::string out = d / ("c" + std::to_string(k++) + ".vdb");
        const auto ing = runCubist({"ingest", c.input, "-o", out});
        ASSERT_EQ(ing.status, 0) << ing.err;
        EXPECT_EQ(ing.err.empty(), c.note.empty()) << ing.err;
        const auto back = runCubist({"info", out});
        ASSERT_EQ(back.status, 0) << back.err;
        EXPECT_NE(back.out.find("size        " + c.size + " voxels"), std::string::npos) << back.out;
        EXPECT_EQ(infoLine(back.out, "spacing"), infoLine(info.out, "spacing"));
        EXPECT_EQ(infoLine(back.out, "origin"), infoLine(info.out, "origin"));
        EXPECT_NE(infoLine(back.out, "spacing"), "");
    }
    // the SLC's spacing as its header says
    EXPECT_EQ(infoLine(runCubist({"info", d / "v.slc"}).out, "spacing"), "spacing     0.5 2 3");
    // the blunt fin's derived fields
    const auto f = runCubist({"info", fin});
    for (const char* field : {"Density", "Momentum", "StagnationEnergy", "Temperature", "Pressure", "Velocity"})
        EXPECT_NE(f.out.find("  " + std::string(field) + " "), std::string::npos) << field << "\n" << f.out;
}

TEST_F(VolumeReadersCli, ResampleAndQFlags)
{
    spit(d / "r.vtr", vtr("0 1 3"));
    auto r = runCubist({"ingest", d / "r.vtr", "--resample", "9x8x7", "-o", d / "r.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("onto 9x8x7 image points"), std::string::npos) << r.err;
    EXPECT_NE(r.out.find("volume 9x8x7"), std::string::npos) << r.out;
    r = runCubist({"info", d / "r.vtr", "--resample", "4x3x2"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("size        4 x 3 x 2 voxels"), std::string::npos) << r.out;
    // a q file of another name, with --q; without it the grid finds none
    fs::copy_file(test::sourcePath("data-samples/bluntfin/bluntfinxyz.bin"), d / "fin.xyz");
    fs::copy_file(test::sourcePath("data-samples/bluntfin/bluntfinq.bin"), d / "flow_t0.sol");
    expectErrorLine(runCubist({"info", d / "fin.xyz"}), {d / "fin.xyz", "no PLOT3D solution (q) file", "fin.q"});
    r = runCubist({"ingest", d / "fin.xyz", "--q", d / "flow_t0.sol", "-o", d / "fin.vdb"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("volume 40x32x32"), std::string::npos) << r.out;
    // the q file is an input too: no output may replace it
    fs::copy_file(d / "flow_t0.sol", d / "sol.vdb");
    expectErrorLine(runCubist({"ingest", d / "fin.xyz", "--q", d / "sol.vdb", "-o", d / "sol.vdb"}),
                    {"sol.vdb", "would overwrite the input"});
    EXPECT_EQ(fs::file_size(d / "sol.vdb"), 819712u);
    // bad values of the flags
    expectErrorLine(runCubist({"ingest", d / "r.vtr", "--resample", "9x8", "-o", d / "x.vdb"}), {"--resample 9x8", "WxHxD"});
    expectErrorLine(runCubist({"ingest", d / "r.vtr", "--resample", "0x8x8", "-o", d / "x.vdb"}), {"--resample 0x8x8"});
    expectErrorLine(runCubist({"info", d / "r.vtr", "--resample", "9x8x7x"}), {"--resample 9x8x7x"});
    expectErrorLine(runCubist({"ingest", test::sourcePath("data-samples/mri_head/HeadMRVolume.mhd"), "--resample", "8x8x8", "-o",
                               d / "x.vdb"}),
                    {"HeadMRVolume.mhd", "resample 8x8x8", "applies to rectilinear and structured grids and PLOT3D"});
    EXPECT_FALSE(fs::exists(d / "x.vdb"));
}

TEST_F(VolumeReadersCli, BadFilesFailInOneLineWithNoOutput)
{
    spit(d / "cut.slc", slc(5, 4, 3, 50));
    spit(d / "huge.slc", slc(2048, 1024, 1024, 100));
    spit(d / "xs.vtr", vtr("0 1 3 4"));
    spit(d / "lone_xyz.bin", test::slurp(test::sourcePath("data-samples/bluntfin/bluntfinxyz.bin")));
    spit(d / "s.vtk", structuredVtk("1 2 3e999 4 5 6 7 8"));
    spit(d / "lies.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_GRID\nDIMENSIONS 2 2 2\nPOINTS 2000000000 float\n0 0 0\n");
    spit(d / "mesh.vtu", "<VTKFile type=\"UnstructuredGrid\"/>");
    spit(d / "notes.txt", "hello");
    struct Case {
        std::string input;
        std::vector<std::string> mentions;
    };
    const std::vector<Case> cases = {
        {d / "cut.slc", {"truncated", "5x4x3 = 60 voxels", "50 bytes"}},
        {d / "huge.slc", {"2048x1024x1024 = 2147483648 voxels"}},
        {d / "xs.vtr", {"x coordinates holds 4 values", "3 points along its axis"}},
        {d / "lone_xyz.bin", {"no PLOT3D solution (q) file", "lone_q.bin"}},
        {d / "s.vtk", {"cannot read it as legacy VTK STRUCTURED_GRID"}},
        {d / "lies.vtk", {"POINTS 2000000000", "expected 8 points"}},
        {d / "mesh.vtu", {"VTK XML unstructured grid (.vtu)", ".slc", ".vtr .vts", "PLOT3D"}},
        {d / "notes.txt", {"extension '.txt' names no input format", ".slc", ".vtr .vts", "PLOT3D", ".mp4"}},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.input);
        auto m = c.mentions;
        m.insert(m.begin(), c.input);
        for (const auto& args : std::vector<std::vector<std::string>>{{"info", c.input}, {"ingest", c.input, "-o", d / "x.vdb"}}) {
            const auto r = runCubistFor(60, args);
            const std::string line = expectErrorLine(r, m);
            // none of VTK's own words: no class name with a pointer, no source file and line
            EXPECT_EQ(line.find("(0x"), std::string::npos) << line;
            EXPECT_EQ(line.find(".cxx"), std::string::npos) << line;
            EXPECT_EQ(line.find("ERR|"), std::string::npos) << line;
        }
        EXPECT_FALSE(fs::exists(d / "x.vdb"));
    }
}
