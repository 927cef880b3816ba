// Issue 14, item 6: SLC volumes, rectilinear and structured (curvilinear) grids and PLOT3D,
// the grids resampled onto an image with their validity mask, world spacing and origin carried;
// hostile files refused in one line naming the file and the value; anything else refused with
// the list of formats. Every input is written here: SLC and PLOT3D byte by byte (VTK writes
// neither), grids with VTK's writers.
#include <cubist/core/error.h>
#include <cubist/volume/io.h>
#include <cubist/volume/precheck.h>
#include <cubist/volume/slice.h>

#include "test_support.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <gtest/gtest.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkRectilinearGrid.h>
#include <vtkRectilinearGridWriter.h>
#include <vtkStructuredGrid.h>
#include <vtkStructuredGridWriter.h>
#include <vtkXMLRectilinearGridWriter.h>
#include <vtkXMLStructuredGridWriter.h>

using namespace cubist;
using namespace cubist::volume;
namespace fs = std::filesystem;
using test::slurp;
using test::spit;

namespace {

/// The one-line message loadCube throws for `path` (a failure where it loads).
/// `named`: the file the message must name (default: `path`).
std::string loadError(const std::string& path, const LoadOptions& o = {}, const std::string& named = "")
{
    try {
        loadCube(path, o);
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
        EXPECT_NE(m.find(named.empty() ? path : named), std::string::npos) << "the file is not named: " << m;
        return m;
    }
    ADD_FAILURE() << "no error for " << path;
    return "";
}

void expectMentions(const std::string& msg, const std::vector<std::string>& parts)
{
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
}

double at(const Cube& c, const std::string& field, int x, int y, int z, int comp = 0)
{
    return sampleAt(c, field, {double(x), double(y), double(z)}, Interp::Nearest)[std::size_t(comp)];
}

Vec3 world(const Cube& c, int x, int y, int z)
{
    return {c.info.origin.x + c.info.spacing.x * x, c.info.origin.y + c.info.spacing.y * y,
            c.info.origin.z + c.info.spacing.z * z};
}

// ---- SLC, written by hand: ASCII header, an icon, slices raw or run-length encoded ----

std::uint8_t slcValue(int x, int y, int z) { return std::uint8_t(1 + x + 5 * y + 20 * z); }

std::string slcHeader(int X, int Y, int Z, int bits, int compression, int iconW = 2, int iconH = 2)
{
    std::string s = "11111\n" + std::to_string(X) + " " + std::to_string(Y) + " " + std::to_string(Z) + " " +
                    std::to_string(bits) + "\n0.5 2 3\n0 0 0\n" + std::to_string(compression) + "\n" +
                    std::to_string(iconW) + " " + std::to_string(iconH) + " X";
    s += std::string(std::size_t(iconW) * std::size_t(iconH) * 3, '\x40');
    return s;
}

/// 5 x 4 x 3 voxels of slcValue: raw, or each slice run-length encoded (literal runs and the
/// zero count that ends a slice).
std::string slcFile(bool rle)
{
    std::string s = slcHeader(5, 4, 3, 8, rle ? 1 : 0);
    for (int z = 0; z < 3; ++z) {
        std::string plane;
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 5; ++x) plane.push_back(char(slcValue(x, y, z)));
        if (!rle) {
            s += plane;
            continue;
        }
        std::string enc; // literal runs of at most 7 bytes
        for (std::size_t i = 0; i < plane.size();) {
            const std::size_t n = std::min<std::size_t>(7, plane.size() - i);
            enc.push_back(char(0x80 | int(n)));
            enc += plane.substr(i, n);
            i += n;
        }
        enc.push_back('\0');
        s += std::to_string(enc.size()) + " X" + enc;
    }
    return s;
}

} // namespace

TEST(SlcReader, RawAndRunLengthSlicesGiveTheVoxelsAndSpacing)
{
    test::TempDir d;
    for (bool rle : {false, true}) {
        SCOPED_TRACE(rle ? "run-length" : "raw");
        const std::string f = d / (rle ? "rle.slc" : "raw.slc");
        spit(f, slcFile(rle));
        EXPECT_EQ(detectSource(f), SourceKind::Slc);
        const Cube c = loadCube(f);
        ASSERT_EQ(c.info.width, 5);
        ASSERT_EQ(c.info.height, 4);
        ASSERT_EQ(c.info.depth, 3);
        EXPECT_DOUBLE_EQ(c.info.spacing.x, 0.5);
        EXPECT_DOUBLE_EQ(c.info.spacing.y, 2);
        EXPECT_DOUBLE_EQ(c.info.spacing.z, 3);
        EXPECT_DOUBLE_EQ(c.info.origin.x, 0);
        ASSERT_EQ(c.fieldNames(), std::vector<std::string>{"SLCImage"});
        for (int z = 0; z < 3; ++z)
            for (int y = 0; y < 4; ++y)
                for (int x = 0; x < 5; ++x) ASSERT_EQ(at(c, "SLCImage", x, y, z), slcValue(x, y, z)) << x << "," << y << "," << z;
    }
    // a repeated run: a constant slice encoded as 20 copies of one byte
    std::string s = slcHeader(5, 4, 1, 8, 1);
    const std::string enc = std::string(1, char(20)) + char(9) + '\0';
    s += "3 X" + enc;
    spit(d / "const.slc", s);
    const Cube c = loadCube(d / "const.slc");
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 5; ++x) ASSERT_EQ(at(c, "SLCImage", x, y, 0), 9);
}

TEST(SlcReader, HostileFilesAreOneLineErrorsNamingTheValue)
{
    test::TempDir d;
    const std::string raw = slcFile(false);
    // truncated: the last slice cut short
    spit(d / "cut.slc", raw.substr(0, raw.size() - 7));
    expectMentions(loadError(d / "cut.slc"), {"truncated", "5x4x3", "60"});
    // a header claiming 2^31 voxels over a few bytes
    spit(d / "huge.slc", slcHeader(2048, 1024, 1024, 8, 0) + std::string(100, '\x01'));
    expectMentions(loadError(d / "huge.slc"), {"2048x1024x1024", "2147483648", "voxels"});
    // a slice of 2^31 voxels (VTK counts a slice in an int)
    spit(d / "plane.slc", slcHeader(65536, 32768, 1, 8, 0) + std::string(100, '\x01'));
    expectMentions(loadError(d / "plane.slc"), {"65536x32768", "2147483648", "2^31"});
    // sizes out of range, 16 bits, another compression, no icon, no magic
    spit(d / "zero.slc", slcHeader(0, 4, 3, 8, 0) + std::string(60, '\x01'));
    expectMentions(loadError(d / "zero.slc"), {"size 0 along x", "1 to 1048576"});
    spit(d / "bits.slc", slcHeader(5, 4, 3, 16, 0) + std::string(120, '\x01'));
    expectMentions(loadError(d / "bits.slc"), {"bits per voxel 16", "expected 8"});
    spit(d / "comp.slc", slcHeader(5, 4, 3, 8, 2) + std::string(60, '\x01'));
    expectMentions(loadError(d / "comp.slc"), {"compression 2"});
    spit(d / "icon.slc", slcHeader(5, 4, 3, 8, 0, 0, 0) + std::string(60, '\x01'));
    expectMentions(loadError(d / "icon.slc"), {"icon size 0x0"});
    spit(d / "bigicon.slc", slcHeader(5, 4, 3, 8, 0, 1000, 1000).substr(0, 60));
    expectMentions(loadError(d / "bigicon.slc"), {"1000x1000 icon", "3000000 bytes"});
    spit(d / "magic.slc", "12345\n5 4 3 8\n");
    expectMentions(loadError(d / "magic.slc"), {"magic number 11111"});
    // run-length slices that lie: a run past the slice's bytes, past the slice's voxels, no
    // end marker, too few voxels, a byte count past the file
    const std::string h1 = slcHeader(5, 4, 1, 8, 1);
    spit(d / "runpast.slc", h1 + "3 X" + std::string(1, char(0x80 | 10)) + "ab");
    expectMentions(loadError(d / "runpast.slc"), {"run-length slice 0", "past its 3 bytes"});
    spit(d / "over.slc", h1 + "5 X" + std::string(1, char(21)) + "a" + std::string(1, char(1)) + "b" + '\0');
    expectMentions(loadError(d / "over.slc"), {"more than the 5x4 = 20 voxels"});
    spit(d / "noend.slc", h1 + "2 X" + std::string(1, char(20)) + "a");
    expectMentions(loadError(d / "noend.slc"), {"without the zero count"});
    spit(d / "few.slc", h1 + "3 X" + std::string(1, char(19)) + "a" + '\0');
    expectMentions(loadError(d / "few.slc"), {"decodes to 19 voxels", "expected 5x4 = 20"});
    spit(d / "count.slc", h1 + "2000000000 X" + std::string(1, char(20)) + "a" + '\0');
    expectMentions(loadError(d / "count.slc"), {"declares 2000000000 bytes"});
    // the pure check on every prefix of a valid run-length file: an error or the header, never a crash
    const std::string rle = slcFile(true);
    for (std::size_t n = 0; n < rle.size(); ++n) {
        const auto* bytes = reinterpret_cast<const unsigned char*>(rle.data());
        EXPECT_THROW(checkSlcFile(memoryReader(bytes, n), n, "prefix.slc"), ValueError) << n;
    }
}

// ---- rectilinear grids ----

namespace {

/// vtkResampleToImage samples the grid's bounds moved inward by this fraction of their extent.
constexpr double kMargin = 2e-6;

const double kXs[] = {0, 1, 3, 6, 10}, kYs[] = {-1, 0, 2, 2.5}, kZs[] = {5, 5.5, 7};

/// A linear field: trilinear interpolation reproduces it exactly on any hexahedral cell.
double linearF(double x, double y, double z) { return 2 * x - y + 3 * z + 1; }

vtkNew<vtkRectilinearGrid> rectGrid()
{
    vtkNew<vtkRectilinearGrid> g;
    g->SetDimensions(5, 4, 3);
    vtkNew<vtkDoubleArray> xs, ys, zs;
    for (double v : kXs) xs->InsertNextValue(v);
    for (double v : kYs) ys->InsertNextValue(v);
    for (double v : kZs) zs->InsertNextValue(v);
    g->SetXCoordinates(xs);
    g->SetYCoordinates(ys);
    g->SetZCoordinates(zs);
    vtkNew<vtkFloatArray> f, v;
    f->SetName("f");
    v->SetName("vel");
    v->SetNumberOfComponents(3);
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) {
                f->InsertNextValue(float(linearF(kXs[i], kYs[j], kZs[k])));
                v->InsertNextTuple3(kXs[i], kYs[j], kZs[k]);
            }
    g->GetPointData()->AddArray(f);
    g->GetPointData()->AddArray(v);
    return g;
}

/// Every image point of `c` holds linearF (and vel its position) within `tol` where the
/// mask says it lies inside; `inside(x, y, z)` (world) must be inside, `outside` outside.
void expectLinearOnImage(const Cube& c, double tol, const std::function<bool(const Vec3&)>& inside = {},
                         const std::function<bool(const Vec3&)>& outside = {}, bool vel = true)
{
    int in = 0, out = 0;
    for (int z = 0; z < c.info.depth; ++z)
        for (int y = 0; y < c.info.height; ++y)
            for (int x = 0; x < c.info.width; ++x) {
                const Vec3 p = world(c, x, y, z);
                const double m = at(c, "vtkValidPointMask", x, y, z);
                ASSERT_TRUE(m == 0 || m == 1) << m;
                if (inside && inside(p)) {
                    ASSERT_EQ(m, 1) << "(" << p.x << ", " << p.y << ", " << p.z << ") is inside";
                }
                if (outside && outside(p)) {
                    ASSERT_EQ(m, 0) << "(" << p.x << ", " << p.y << ", " << p.z << ") is outside";
                }
                if (m == 1) {
                    ++in;
                    ASSERT_NEAR(at(c, "f", x, y, z), linearF(p.x, p.y, p.z), tol) << x << "," << y << "," << z;
                    if (vel) {
                        ASSERT_NEAR(at(c, "vel", x, y, z, 0), p.x, tol);
                        ASSERT_NEAR(at(c, "vel", x, y, z, 1), p.y, tol);
                        ASSERT_NEAR(at(c, "vel", x, y, z, 2), p.z, tol);
                    }
                } else {
                    ++out;
                    ASSERT_EQ(at(c, "f", x, y, z), 0) << "outside the domain a field is 0";
                }
            }
    EXPECT_GT(in, 0);
    (void)out;
}

} // namespace

TEST(GridReaders, RectilinearGridsResampleOntoAnImageWithSpacingAndOrigin)
{
    test::TempDir d;
    auto g = rectGrid();
    {
        vtkNew<vtkXMLRectilinearGridWriter> w;
        w->SetFileName((d / "r.vtr").c_str());
        w->SetInputData(g);
        w->Write();
        vtkNew<vtkXMLRectilinearGridWriter> a;
        a->SetFileName((d / "ascii.vtr").c_str());
        a->SetInputData(g);
        a->SetDataModeToAscii();
        a->Write();
        vtkNew<vtkRectilinearGridWriter> l;
        l->SetFileName((d / "r.vtk").c_str());
        l->SetInputData(g);
        l->SetFileTypeToBinary();
        l->Write();
        vtkNew<vtkRectilinearGridWriter> la;
        la->SetFileName((d / "ascii.vtk").c_str());
        la->SetInputData(g);
        la->Write();
    }
    for (const char* name : {"r.vtr", "ascii.vtr", "r.vtk", "ascii.vtk"}) {
        SCOPED_TRACE(name);
        EXPECT_EQ(detectSource(d / name), SourceKind::VtkGrid);
        std::vector<std::string> notes;
        LoadOptions o;
        o.note = [&](const std::string& n) { notes.push_back(n); };
        const Cube c = loadCube(d / name, o);
        ASSERT_EQ(c.info.width, 5);
        ASSERT_EQ(c.info.height, 4);
        ASSERT_EQ(c.info.depth, 3);
        // the image spans the grid's bounds at its own point counts (less VTK's inward margin
        // of 1e-6 of the extent at each end: kMargin below)
        EXPECT_NEAR(c.info.origin.x, 0, kMargin * 10);
        EXPECT_NEAR(c.info.origin.y, -1, kMargin * 3.5);
        EXPECT_NEAR(c.info.origin.z, 5, kMargin * 2);
        EXPECT_NEAR(c.info.spacing.x, 10.0 / 4, kMargin * 10);
        EXPECT_NEAR(c.info.spacing.y, 3.5 / 3, kMargin * 3.5);
        EXPECT_NEAR(c.info.spacing.z, 1, kMargin * 2);
        EXPECT_TRUE(c.hasField("vtkValidPointMask"));
        EXPECT_EQ(c.fieldType("vel"), FieldType::Vec3);
        // a linear field: exact at every image point, up to float rounding
        expectLinearOnImage(c, 1e-4, [](const Vec3&) { return true; });
        ASSERT_EQ(notes.size(), 1u);
        expectMentions(notes[0], {name, "resampled a rectilinear 5x4x3 grid onto 5x4x3 image points", "vtkResampleToImage",
                                  "linear", "vtkValidPointMask"});
    }
    // a size of the user's choice; the origin stays, the spacing follows
    LoadOptions o;
    o.resample = {9, 8, 7};
    const Cube c = loadCube(d / "r.vtr", o);
    ASSERT_EQ(c.info.width, 9);
    ASSERT_EQ(c.info.height, 8);
    ASSERT_EQ(c.info.depth, 7);
    EXPECT_NEAR(c.info.spacing.x, 10.0 / 8, kMargin * 10);
    EXPECT_NEAR(c.info.spacing.y, 3.5 / 7, kMargin * 3.5);
    EXPECT_NEAR(c.info.spacing.z, 2.0 / 6, kMargin * 2);
    EXPECT_NEAR(c.info.origin.y, -1, kMargin * 3.5);
    expectLinearOnImage(c, 1e-4, [](const Vec3&) { return true; });
    // fields: the mask comes along whatever is asked for; frames select z slices (origin follows)
    LoadOptions f;
    f.fields = {"f"};
    f.frames = parseFrameRange("1:2");
    const Cube s = loadCube(d / "r.vtk", f);
    EXPECT_EQ(s.fieldNames(), (std::vector<std::string>{"f", "vtkValidPointMask"}));
    EXPECT_EQ(s.info.depth, 2);
    EXPECT_NEAR(s.info.origin.z, 6, kMargin * 2 * 2);
    EXPECT_NEAR(at(s, "f", 0, 0, 0), linearF(0, -1, 6), 1e-4);
}

TEST(GridReaders, AUniformRectilinearGridResampledAtItsPointsIsThatGridWithinVtksMargin)
{
    test::TempDir d;
    vtkNew<vtkRectilinearGrid> g;
    g->SetDimensions(4, 3, 2);
    vtkNew<vtkDoubleArray> xs, ys, zs;
    for (int i = 0; i < 4; ++i) xs->InsertNextValue(-2 + 0.75 * i);
    for (int j = 0; j < 3; ++j) ys->InsertNextValue(10 + 2 * j);
    for (int k = 0; k < 2; ++k) zs->InsertNextValue(0.5 * k);
    g->SetXCoordinates(xs);
    g->SetYCoordinates(ys);
    g->SetZCoordinates(zs);
    vtkNew<vtkFloatArray> f;
    f->SetName("f");
    for (int i = 0; i < 24; ++i) f->InsertNextValue(float((i * 37) % 11) - 4.5f); // no linear pattern
    g->GetPointData()->AddArray(f);
    vtkNew<vtkXMLRectilinearGridWriter> w;
    w->SetFileName((d / "u.vtr").c_str());
    w->SetInputData(g);
    w->Write();
    const Cube c = loadCube(d / "u.vtr");
    EXPECT_NEAR(c.info.origin.x, -2, kMargin * 2.25);
    EXPECT_NEAR(c.info.spacing.x, 0.75, kMargin * 2.25);
    EXPECT_NEAR(c.info.spacing.y, 2, kMargin * 4);
    // the values move by at most the steepest slope (10 over 0.75) times the margin
    for (int i = 0; i < 24; ++i) EXPECT_NEAR(at(c, "f", i % 4, (i / 4) % 3, i / 12), float((i * 37) % 11) - 4.5f, 1e-4) << i;
}

// ---- structured (curvilinear) grids: a quarter of an annulus ----

namespace {

constexpr int kR = 6, kT = 9, kZ = 4;

vtkNew<vtkStructuredGrid> annulus()
{
    vtkNew<vtkStructuredGrid> g;
    g->SetDimensions(kR, kT, kZ);
    vtkNew<vtkPoints> pts;
    vtkNew<vtkFloatArray> f, v;
    f->SetName("f");
    v->SetName("vel");
    v->SetNumberOfComponents(3);
    for (int k = 0; k < kZ; ++k)
        for (int j = 0; j < kT; ++j)
            for (int i = 0; i < kR; ++i) {
                const double r = 1 + i / double(kR - 1), t = j / double(kT - 1) * M_PI / 2, z = 0.5 * k;
                const double x = r * std::cos(t), y = r * std::sin(t);
                pts->InsertNextPoint(x, y, z);
                f->InsertNextValue(float(linearF(x, y, z)));
                v->InsertNextTuple3(x, y, z);
            }
    g->SetPoints(pts);
    g->GetPointData()->AddArray(f);
    g->GetPointData()->AddArray(v);
    return g;
}

} // namespace

TEST(GridReaders, CurvilinearGridsResampleWithAMaskOfTheirDomain)
{
    test::TempDir d;
    auto g = annulus();
    {
        vtkNew<vtkXMLStructuredGridWriter> w;
        w->SetFileName((d / "a.vts").c_str());
        w->SetInputData(g);
        w->Write();
        vtkNew<vtkStructuredGridWriter> l;
        l->SetFileName((d / "a.vtk").c_str());
        l->SetInputData(g);
        l->SetFileTypeToBinary();
        l->Write();
    }
    for (const char* name : {"a.vts", "a.vtk"}) {
        SCOPED_TRACE(name);
        std::vector<std::string> notes;
        LoadOptions o;
        o.resample = {21, 21, 4};
        o.note = [&](const std::string& n) { notes.push_back(n); };
        const Cube c = loadCube(d / name, o);
        ASSERT_EQ(c.info.width, 21);
        ASSERT_EQ(c.info.depth, 4);
        EXPECT_NEAR(c.info.origin.x, 0, kMargin * 2); // r cos(pi/2)
        EXPECT_NEAR(c.info.origin.y, 0, kMargin * 2);
        EXPECT_NEAR(c.info.spacing.x, 2.0 / 20, kMargin * 2);
        EXPECT_NEAR(c.info.spacing.z, 0.5, kMargin * 1.5);
        // chords of 11.25 degrees lie within 0.005 of the inner circle and 0.01 of the outer
        auto radius = [](const Vec3& p) { return std::hypot(p.x, p.y); };
        expectLinearOnImage(
            c, 1e-4, [&](const Vec3& p) { return radius(p) > 1.05 && radius(p) < 1.95; },
            [&](const Vec3& p) { return radius(p) < 0.95 || radius(p) > 2.0001; });
        ASSERT_EQ(notes.size(), 1u);
        expectMentions(notes[0], {"resampled a curvilinear 6x9x4 grid onto 21x21x4 image points",
                                  "points outside the domain are masked"});
    }
    // a flat grid takes one image point along its flat axis, and refuses more
    vtkNew<vtkStructuredGrid> flat;
    flat->SetDimensions(3, 2, 1);
    vtkNew<vtkPoints> pts;
    vtkNew<vtkFloatArray> f;
    f->SetName("f");
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 3; ++i) {
            pts->InsertNextPoint(i + 0.25 * j, j, 4);
            f->InsertNextValue(float(linearF(i + 0.25 * j, j, 4)));
        }
    flat->SetPoints(pts);
    flat->GetPointData()->AddArray(f);
    vtkNew<vtkXMLStructuredGridWriter> w;
    w->SetFileName((d / "flat.vts").c_str());
    w->SetInputData(flat);
    w->Write();
    const Cube c = loadCube(d / "flat.vts");
    EXPECT_EQ(c.info.depth, 1);
    EXPECT_DOUBLE_EQ(c.info.spacing.z, 1);
    EXPECT_DOUBLE_EQ(c.info.origin.z, 4);
    expectLinearOnImage(c, 1e-4, {}, {}, false);
    LoadOptions o;
    o.resample = {4, 4, 2};
    expectMentions(loadError(d / "flat.vts", o), {"LoadOptions::resample 4x4x2", "flat along z", "expected 1"});
}

// ---- PLOT3D, written by hand ----

namespace {

constexpr int kPx = 4, kPy = 3, kPz = 2;
const double kU[3] = {2.0, 0.5, -1.0};
double rhoAt(int i, int j, int k) { return 1 + 0.1 * i + 0.05 * j + 0.2 * k; }
double pAt(int i, int j, int k) { return 1 + 0.01 * i + 0.02 * k + 0.03 * j; }

struct Writer {
    bool big;
    std::string out;
    void i32(std::int32_t v)
    {
        unsigned char b[4];
        std::memcpy(b, &v, 4);
        if (big) std::reverse(b, b + 4);
        out.append(reinterpret_cast<char*>(b), 4);
    }
    void f32(float v)
    {
        std::int32_t i;
        std::memcpy(&i, &v, 4);
        i32(i);
    }
};

/// A uniform box grid (x = 0.5 i, y = 0.4 j, z = 0.3 k) and its solution: density rhoAt,
/// a constant velocity kU, pressure pAt (gamma 1.4). `records`: Fortran record markers.
std::pair<std::string, std::string> plot3dPair(bool big, bool records)
{
    Writer x{big, {}}, q{big, {}};
    const int n = kPx * kPy * kPz;
    auto rec = [&](Writer& w, int bytes) {
        if (records) w.i32(bytes);
    };
    rec(x, 12), x.i32(kPx), x.i32(kPy), x.i32(kPz), rec(x, 12);
    rec(x, n * 12);
    for (int c = 0; c < 3; ++c)
        for (int k = 0; k < kPz; ++k)
            for (int j = 0; j < kPy; ++j)
                for (int i = 0; i < kPx; ++i) x.f32(float(c == 0 ? 0.5 * i : c == 1 ? 0.4 * j : 0.3 * k));
    rec(x, n * 12);
    rec(q, 12), q.i32(kPx), q.i32(kPy), q.i32(kPz), rec(q, 12);
    rec(q, 16), q.f32(0.5f), q.f32(0.1f), q.f32(1000.f), q.f32(0.f), rec(q, 16);
    rec(q, n * 20);
    for (int c = 0; c < 5; ++c)
        for (int k = 0; k < kPz; ++k)
            for (int j = 0; j < kPy; ++j)
                for (int i = 0; i < kPx; ++i) {
                    const double r = rhoAt(i, j, k);
                    const double e = pAt(i, j, k) / 0.4 + 0.5 * r * (kU[0] * kU[0] + kU[1] * kU[1] + kU[2] * kU[2]);
                    q.f32(float(c == 0 ? r : c < 4 ? r * kU[c - 1] : e));
                }
    rec(q, n * 20);
    return {x.out, q.out};
}

void expectPlot3dSolution(const Cube& c)
{
    ASSERT_EQ(c.info.width, kPx);
    ASSERT_EQ(c.info.height, kPy);
    ASSERT_EQ(c.info.depth, kPz);
    EXPECT_NEAR(c.info.spacing.x, 0.5, 1e-5);
    EXPECT_NEAR(c.info.spacing.y, 0.4, 1e-5);
    EXPECT_NEAR(c.info.spacing.z, 0.3, 1e-5);
    EXPECT_NEAR(c.info.origin.x, 0, 1e-5);
    for (const char* f : {"Density", "Momentum", "StagnationEnergy", "Temperature", "Pressure", "Velocity", "vtkValidPointMask"})
        EXPECT_TRUE(c.hasField(f)) << f;
    for (int k = 0; k < kPz; ++k)
        for (int j = 0; j < kPy; ++j)
            for (int i = 0; i < kPx; ++i) {
                // VTK's derived functions: pressure (110) = (gamma - 1)(e - rho |u|^2 / 2),
                // temperature (120) = p / (rho R) with R = 1, velocity (200) = momentum / rho
                ASSERT_NEAR(at(c, "Density", i, j, k), rhoAt(i, j, k), 1e-5);
                ASSERT_NEAR(at(c, "Pressure", i, j, k), pAt(i, j, k), 1e-4);
                ASSERT_NEAR(at(c, "Temperature", i, j, k), pAt(i, j, k) / rhoAt(i, j, k), 1e-4);
                for (int a = 0; a < 3; ++a) ASSERT_NEAR(at(c, "Velocity", i, j, k, a), kU[a], 1e-5);
                ASSERT_EQ(at(c, "vtkValidPointMask", i, j, k), 1);
            }
}

} // namespace

TEST(Plot3dReader, GridAndSolutionGiveDensityAndVtksDerivedFields)
{
    test::TempDir d;
    for (bool big : {true, false})
        for (bool records : {false, true}) {
            SCOPED_TRACE(std::string(big ? "big-endian" : "little-endian") + (records ? ", records" : ", C"));
            const auto [xyz, q] = plot3dPair(big, records);
            const std::string grid = d / "cavityxyz.bin";
            spit(grid, xyz);
            spit(d / "cavityq.bin", q);
            EXPECT_EQ(detectSource(grid), SourceKind::Plot3d);
            EXPECT_EQ(inputFiles(grid), (std::vector<std::string>{grid, d / "cavityq.bin"}));
            std::vector<std::string> notes;
            LoadOptions o;
            o.note = [&](const std::string& n) { notes.push_back(n); };
            expectPlot3dSolution(loadCube(grid, o));
            ASSERT_EQ(notes.size(), 1u);
            expectMentions(notes[0], {"resampled a curvilinear 4x3x2 grid onto 4x3x2 image points"});
            // the layout found is the one written
            const Plot3dLayout L = checkPlot3dGrid(memoryReader(reinterpret_cast<const unsigned char*>(xyz.data()), xyz.size()),
                                                   xyz.size(), "g");
            EXPECT_EQ(L.bigEndian, big);
            EXPECT_EQ(L.byteCounts, records);
            EXPECT_EQ(L.blocks.size(), 1u);
            EXPECT_EQ(L.precision, 4);
            EXPECT_FALSE(L.iblank);
        }
    // other names: grid.xyz finds grid.q; a q file of another name is given
    const auto [xyz, q] = plot3dPair(true, false);
    spit(d / "grid.xyz", xyz);
    spit(d / "grid.q", q);
    expectPlot3dSolution(loadCube(d / "grid.xyz"));
    spit(d / "mesh.x", xyz);
    spit(d / "solution_t10.dat", q);
    LoadOptions o;
    o.plot3dQ = d / "solution_t10.dat";
    expectPlot3dSolution(loadCube(d / "mesh.x", o));
    EXPECT_EQ(detectSource(d / "cavityq.bin"), SourceKind::Plot3d);
    expectMentions(loadError(d / "cavityq.bin"), {"PLOT3D solution (q) file", "name its grid (xyz) file"});
}

TEST(Plot3dReader, HostilePairsAreOneLineErrors)
{
    test::TempDir d;
    const auto [xyz, q] = plot3dPair(true, false);
    // no q file beside the grid, or one given that is not there
    spit(d / "lonexyz.bin", xyz);
    expectMentions(loadError(d / "lonexyz.bin"), {"no PLOT3D solution (q) file", "loneq.bin", "lonexyz.q"});
    LoadOptions o;
    o.plot3dQ = d / "nothere.q";
    expectMentions(loadError(d / "lonexyz.bin", o), {"nothere.q", "no such file", "PLOT3D solution of", "lonexyz.bin"});
    // a q file of another grid, and a truncated one
    std::string other = q;
    other[3] = 5; // 5 x 3 x 2 points
    spit(d / "otherxyz.bin", xyz);
    spit(d / "otherq.bin", other);
    expectMentions(loadError(d / "otherxyz.bin", {}, d / "otherq.bin"), {"5x3x2", "otherxyz.bin", "4x3x2", "expected the same"});
    spit(d / "shortxyz.bin", xyz);
    spit(d / "shortq.bin", q.substr(0, q.size() - 40));
    expectMentions(loadError(d / "shortxyz.bin", {}, d / "shortq.bin"), {"truncated", "needs 508 bytes", "holds 468"});
    // a truncated grid, a grid whose sizes fit no layout, a block count of 2^31 - 1, ASCII
    spit(d / "cutxyz.bin", xyz.substr(0, xyz.size() - 4));
    spit(d / "cutq.bin", q);
    expectMentions(loadError(d / "cutxyz.bin"), {"cutxyz.bin", "no binary PLOT3D layout", std::to_string(xyz.size() - 4)});
    Writer many{false, {}}; // Fortran records around a block count of 2^31 - 1
    many.i32(4), many.i32(0x7fffffff), many.i32(4);
    many.out += std::string(200, '\x01');
    spit(d / "manyxyz.bin", many.out);
    spit(d / "manyq.bin", q);
    expectMentions(loadError(d / "manyxyz.bin"), {"manyxyz.bin", "2147483647 blocks"});
    Writer cmany{false, {}}; // no records: 70000 blocks read as C-style (VTK would size a vector by it)
    cmany.i32(70000);
    cmany.out += std::string(70100, '\x01');
    spit(d / "cmanyxyz.bin", cmany.out);
    spit(d / "cmanyq.bin", q);
    expectMentions(loadError(d / "cmanyxyz.bin"), {"cmanyxyz.bin", "no binary PLOT3D layout", "70000 blocks"});
    spit(d / "textxyz.bin", "4 3 2\n0.0 0.5 1.0 1.5\n");
    spit(d / "textq.bin", q);
    expectMentions(loadError(d / "textxyz.bin"), {"ASCII PLOT3D"});
    // Fortran records that declare 2^31 points
    Writer big{false, {}};
    big.i32(12), big.i32(2048), big.i32(1024), big.i32(1024), big.i32(12);
    big.i32(0);
    big.out += std::string(64, '\0');
    spit(d / "hugexyz.bin", big.out);
    spit(d / "hugeq.bin", q);
    expectMentions(loadError(d / "hugexyz.bin"), {"hugexyz.bin", "2147483648 points"});
}

TEST(Plot3dReader, TheBluntFinSample)
{
    const std::string grid = test::sourcePath("data-samples/bluntfin/bluntfinxyz.bin");
    std::vector<std::string> notes;
    LoadOptions o;
    o.note = [&](const std::string& n) { notes.push_back(n); };
    const Cube c = loadCube(grid, o);
    EXPECT_EQ(c.info.width, 40);
    EXPECT_EQ(c.info.height, 32);
    EXPECT_EQ(c.info.depth, 32);
    // the grid's bounds (VTK: x -7.8157..14.3622, y 0..8.3276, z 0..5.7243) give origin and spacing
    EXPECT_NEAR(c.info.origin.x, -7.815747, 1e-4);
    EXPECT_NEAR(c.info.origin.y, 0, 1e-4);
    EXPECT_NEAR(c.info.spacing.x, (14.362204 + 7.815747) / 39, 1e-5);
    EXPECT_NEAR(c.info.spacing.z, 5.724251 / 31, 1e-5);
    ASSERT_EQ(notes.size(), 1u);
    expectMentions(notes[0], {"resampled a curvilinear 40x32x32 grid onto 40x32x32 image points",
                              "points outside the domain are masked"});
    // inside the domain the data's ranges hold (density 0.19..4.98, temperature 0.60..2.07)
    int inside = 0;
    for (int z = 0; z < 32; ++z)
        for (int y = 0; y < 32; ++y)
            for (int x = 0; x < 40; ++x) {
                if (at(c, "vtkValidPointMask", x, y, z) != 1) continue;
                ++inside;
                const double rho = at(c, "Density", x, y, z), t = at(c, "Temperature", x, y, z);
                ASSERT_GE(rho, 0.19);
                ASSERT_LE(rho, 4.98);
                ASSERT_GE(t, 0.598);
                ASSERT_LE(t, 2.072);
            }
    EXPECT_GT(inside, 40 * 32 * 32 / 2);
    EXPECT_LT(inside, 40 * 32 * 32);
}

// ---- hostile grids ----

TEST(GridReaders, MismatchedAndLyingGridFilesAreOneLineErrors)
{
    test::TempDir d;
    auto g = rectGrid();
    vtkNew<vtkXMLRectilinearGridWriter> a;
    a->SetFileName((d / "ascii.vtr").c_str());
    a->SetInputData(g);
    a->SetDataModeToAscii();
    a->Write();
    const std::string text = slurp(d / "ascii.vtr");
    // the x coordinates: 5 values in the file; one more, one fewer (VTK's reader says nothing)
    const std::string xs = "0 1 3 6 10";
    ASSERT_NE(text.find(xs), std::string::npos);
    std::string longer = text, shorter = text;
    longer.replace(longer.find(xs), xs.size(), "0 1 3 6 10 15");
    shorter.replace(shorter.find(xs), xs.size(), "0 1 3 6");
    spit(d / "long.vtr", longer);
    spit(d / "short.vtr", shorter);
    expectMentions(loadError(d / "long.vtr"), {"x coordinates", "holds 6 values", "5 points along its axis", "expected 5"});
    expectMentions(loadError(d / "short.vtr"), {"x coordinates", "holds 4 values", "expected 5"});
    // binary: a coordinate block whose byte count is not the axis's
    vtkNew<vtkXMLRectilinearGridWriter> b;
    b->SetFileName((d / "bin.vtr").c_str());
    b->SetInputData(g);
    b->SetDataModeToBinary();
    b->SetCompressorTypeToNone();
    b->Write();
    EXPECT_NO_THROW(loadCube(d / "bin.vtr"));
    {
        vtkNew<vtkRectilinearGrid> g6;
        g6->DeepCopy(g);
        vtkNew<vtkDoubleArray> xs6;
        for (double v : {0., 1., 3., 6., 10., 15.}) xs6->InsertNextValue(v);
        g6->SetXCoordinates(xs6); // 6 x values for the 5 points the dimensions say
        vtkNew<vtkXMLRectilinearGridWriter> w6;
        w6->SetFileName((d / "six.vtr").c_str());
        w6->SetInputData(g6);
        w6->Write();
        expectMentions(loadError(d / "six.vtr"), {"six.vtr", "x coordinates", "48 bytes", "expected 40"});
    }
    // a WholeExtent of 2^60 points over a small file: the memory budget says no before VTK reads
    std::string huge = text;
    huge.replace(huge.find("WholeExtent=\"0 4 0 3 0 2\""), 25, "WholeExtent=\"0 1048575 0 1048575 0 1048575\"");
    spit(d / "huge.vtr", huge);
    expectMentions(loadError(d / "huge.vtr"), {"a rectilinear 1048576x1048576x1048576 grid", "memory limit"});
    // a piece outside the whole extent, too many components, an unknown type
    std::string piece = text;
    piece.replace(piece.find("Extent=\"0 4 0 3 0 2\"", piece.find("<Piece")), 20, "Extent=\"0 9 0 3 0 2\"");
    spit(d / "piece.vtr", piece);
    expectMentions(loadError(d / "piece.vtr"), {"piece 0 Extent", "outside the WholeExtent"});
    std::string comps = text;
    comps.replace(comps.find("NumberOfComponents=\"3\""), 22, "NumberOfComponents=\"1000000000\"");
    spit(d / "comps.vtr", comps);
    expectMentions(loadError(d / "comps.vtr"), {"NumberOfComponents", "1000000000", "expected 1 to 16"});
    // a .vts named .vtr
    vtkNew<vtkXMLStructuredGridWriter> s;
    s->SetFileName((d / "named.vtr").c_str());
    s->SetInputData(annulus());
    s->Write();
    expectMentions(loadError(d / "named.vtr"), {"StructuredGrid", "expected the two to agree"});
    // legacy: coordinate counts, POINTS, POINT_DATA and field arrays that lie
    const std::string head = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 2 2\n";
    spit(d / "xc.vtk", head + "X_COORDINATES 2000000000 float\n0 1 2\n");
    expectMentions(loadError(d / "xc.vtk"), {"X_COORDINATES 2000000000", "expected 3 coordinates"});
    const std::string coords = "X_COORDINATES 3 float\n0 1 2\nY_COORDINATES 2 float\n0 1\nZ_COORDINATES 2 float\n0 1\n";
    spit(d / "yc.vtk", head + "X_COORDINATES 3 float\n0 1\nY_COORDINATES 2 float\n0 1\n");
    expectMentions(loadError(d / "yc.vtk"), {"X_COORDINATES", "declares 3 values, but holds 2", "Y_COORDINATES"});
    spit(d / "pd.vtk", head + coords + "POINT_DATA 13\nSCALARS s float\nLOOKUP_TABLE default\n1 2 3 4 5 6 7 8 9 10 11 12\n");
    expectMentions(loadError(d / "pd.vtk"), {"POINT_DATA 13", "expected 12 points"});
    spit(d / "fa.vtk", head + coords + "POINT_DATA 12\nFIELD FieldData 1\nf 100000 1000000 float\n1 2 3\n");
    expectMentions(loadError(d / "fa.vtk"), {"field array 'f'", "100000000000 values"});
    spit(d / "sc.vtk", head + coords + "POINT_DATA 12\nSCALARS s float 1\nLOOKUP_TABLE default\n1 2 3 4 5\n");
    expectMentions(loadError(d / "sc.vtk"), {"SCALARS 's'", "declares 12 values"});
    spit(d / "sc2.vtk", head + coords + "POINT_DATA 12\nSCALARS s float 1\nLOOKUP_TABLE default\n1 2 3 4 5\nVECTORS v float\n" +
                          std::string(60, '1'));
    expectMentions(loadError(d / "sc2.vtk"), {"SCALARS 's'", "declares 12 values, but holds 5 before 'VECTORS'"});
    const std::string sg = "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_GRID\nDIMENSIONS 3 2 2\n";
    spit(d / "pts.vtk", sg + "POINTS 13 float\n" + std::string(13 * 12, '\0'));
    expectMentions(loadError(d / "pts.vtk"), {"POINTS 13", "expected 12 points"});
    spit(d / "cutpts.vtk", sg + "POINTS 12 float\n" + std::string(100, '\0'));
    expectMentions(loadError(d / "cutpts.vtk"), {"truncated", "POINTS", "144"});
    // the walk on every prefix of a valid legacy binary file: an error or the header, never a crash
    vtkNew<vtkStructuredGridWriter> l;
    l->SetFileName((d / "ok.vtk").c_str());
    l->SetInputData(annulus());
    l->SetFileTypeToBinary();
    l->Write();
    const std::string ok = slurp(d / "ok.vtk");
    const auto* bytes = reinterpret_cast<const unsigned char*>(ok.data());
    EXPECT_NO_THROW(checkLegacyVtkGrid(memoryReader(bytes, ok.size()), ok.size(), "ok.vtk"));
    for (std::size_t n = 0; n < ok.size(); n += 7) {
        try {
            checkLegacyVtkGrid(memoryReader(bytes, n), n, "prefix.vtk");
        } catch (const ValueError&) {
        }
    }
}

TEST(GridReaders, OtherFormatsAreRefusedNamingThemAndTheFormatsRead)
{
    test::TempDir d;
    spit(d / "mesh.vtu", "<VTKFile type=\"UnstructuredGrid\"/>");
    spit(d / "notes.txt", "hello");
    spit(d / "noext", "hello");
    spit(d / "poly.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 0 float\n");
    const std::vector<std::string> formats = {".slc", ".vtr .vts", "RECTILINEAR_GRID and STRUCTURED_GRID", "PLOT3D",
                                              ".vdb", ".vti", ".mhd", ".nrrd", ".mp4", ".exr", ".raw"};
    auto m = loadError(d / "mesh.vtu");
    expectMentions(m, {"VTK XML unstructured grid (.vtu)", "is not an input cubist reads"});
    expectMentions(m, formats);
    m = loadError(d / "notes.txt");
    expectMentions(m, {"extension '.txt' names no input format"});
    expectMentions(m, formats);
    expectMentions(loadError(d / "noext"), {"no extension names its format", ".slc"});
    expectMentions(loadError(d / "poly.vtk"), {"DATASET POLYDATA", "polygonal data", "STRUCTURED_GRID"});
    EXPECT_EQ(detectSource(d / "notes.txt"), SourceKind::Unknown);
    EXPECT_EQ(detectSource(d / "clip.mp4"), SourceKind::Video);
    // the grid options on inputs they do not apply to
    spit(d / "v.raw", std::string(8, '\x01'));
    LoadOptions r;
    r.resample = {4, 4, 4};
    expectMentions(loadError(test::sourcePath("data-samples/mri_head/HeadMRVolume.mhd"), r),
                   {"LoadOptions::resample 4x4x4", "applies to rectilinear and structured grids and PLOT3D"});
    LoadOptions q;
    q.plot3dQ = "x.q";
    expectMentions(loadError(d / "mesh.vtu", q), {"mesh.vtu"});
    expectMentions(loadError(test::sourcePath("data-samples/mri_head/HeadMRVolume.mhd"), q), {"LoadOptions::plot3dQ", "PLOT3D grids"});
    // sizes of the user's choice are checked
    test::TempDir e;
    vtkNew<vtkXMLRectilinearGridWriter> w;
    w->SetFileName((e / "r.vtr").c_str());
    w->SetInputData(rectGrid());
    w->Write();
    LoadOptions z;
    z.resample = {5, 0, 3};
    expectMentions(loadError(e / "r.vtr", z), {"LoadOptions::resample 5x0x3", "1 to 1048576"});
    LoadOptions big;
    big.resample = {1048576, 1048576, 1048576};
    expectMentions(loadError(e / "r.vtr", big), {"resampling a rectilinear 5x4x3 grid onto 1048576x1048576x1048576 image points"});
}
