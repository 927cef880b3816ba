// Scientific volumes: VTK formats, raw, .vti output, and independent readers of our .vdb.
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include "cube_fixtures.h"
#include "test_support.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkMetaImageWriter.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkShortArray.h>
#include <vtkStructuredPointsWriter.h>
#include <vtkXMLImageDataReader.h>

using namespace cubist;
using namespace cubist::volume;

namespace {

double fieldF(int x, int y, int z) { return 3 * x - 2 * y + 0.5 * z * z - 7; }

/// 5 x 4 x 3 image: a float scalar "f" and a vector "v" = (x, y, z).
vtkNew<vtkImageData> makeImage()
{
    vtkNew<vtkImageData> img;
    img->SetDimensions(5, 4, 3);
    img->SetSpacing(0.5, 2, 3);
    img->SetOrigin(-1, 0, 10);
    vtkNew<vtkFloatArray> f;
    f->SetName("f");
    vtkNew<vtkFloatArray> v;
    v->SetName("v");
    v->SetNumberOfComponents(3);
    for (int z = 0; z < 3; ++z)
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 5; ++x) {
                f->InsertNextValue(float(fieldF(x, y, z)));
                v->InsertNextTuple3(x, y, z);
            }
    img->GetPointData()->SetScalars(f);
    img->GetPointData()->AddArray(v);
    return img;
}

void expectFieldF(const Cube& c, const std::string& name)
{
    ASSERT_EQ(c.info.width, 5);
    ASSERT_EQ(c.info.height, 4);
    ASSERT_EQ(c.info.depth, 3);
    for (int z = 0; z < 3; ++z)
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 5; ++x)
                ASSERT_FLOAT_EQ(sampleAt(c, name, {double(x), double(y), double(z)}, Interp::Nearest)[0],
                                float(fieldF(x, y, z)));
}

} // namespace

TEST(VtkFormats, LegacyStructuredPointsWithScalarsAndVectors)
{
    test::TempDir d;
    auto img = makeImage();
    vtkNew<vtkStructuredPointsWriter> w;
    w->SetFileName((d / "a.vtk").c_str());
    w->SetInputData(img);
    w->SetFileTypeToBinary();
    w->Write();
    const Cube c = loadCube(d / "a.vtk");
    expectFieldF(c, "f");
    EXPECT_DOUBLE_EQ(c.info.spacing.y, 2);
    EXPECT_DOUBLE_EQ(c.info.origin.z, 10);
    ASSERT_TRUE(c.hasField("v"));
    EXPECT_EQ(c.fieldType("v"), FieldType::Vec3);
    const auto v = sampleAt(c, "v", {4, 3, 2}, Interp::Nearest);
    EXPECT_FLOAT_EQ(v[0], 4);
    EXPECT_FLOAT_EQ(v[1], 3);
    EXPECT_FLOAT_EQ(v[2], 2);
}

TEST(VtkFormats, MetaImageAndFieldChoice)
{
    test::TempDir d;
    auto img = makeImage();
    vtkNew<vtkMetaImageWriter> w;
    w->SetFileName((d / "a.mhd").c_str());
    w->SetRAWFileName((d / "a.raw").c_str());
    w->SetInputData(img);
    w->SetCompression(false);
    w->Write();
    LoadOptions o;
    o.fields = {"MetaImage"}; // the MetaImage reader names its one array so
    Cube c;
    try {
        c = loadCube(d / "a.mhd");
    } catch (const Error& e) {
        FAIL() << e.what();
    }
    ASSERT_EQ(c.fieldNames().size(), 1u);
    expectFieldF(c, c.fieldNames()[0]);
}

// VTK's NRRD reader takes a fastest axis of 9 samples or fewer as vector components, so the
// test volume is 12 samples wide.
TEST(VtkFormats, NrrdWrittenByHand)
{
    test::TempDir d;
    {
        std::ofstream h(d / "a.nrrd", std::ios::binary);
        h << "NRRD0004\ntype: float\ndimension: 3\nsizes: 12 4 3\nspacings: 1 1 1.5\nencoding: raw\nendian: little\n\n";
        for (int z = 0; z < 3; ++z)
            for (int y = 0; y < 4; ++y)
                for (int x = 0; x < 12; ++x) {
                    const float v = float(fieldF(x, y, z));
                    h.write(reinterpret_cast<const char*>(&v), 4);
                }
    }
    const Cube c = loadCube(d / "a.nrrd");
    ASSERT_EQ(c.fieldNames().size(), 1u);
    EXPECT_EQ(c.info.width, 12);
    EXPECT_DOUBLE_EQ(c.info.spacing.z, 1.5);
    for (int z = 0; z < 3; ++z)
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 12; ++x)
                ASSERT_FLOAT_EQ(sampleAt(c, c.fieldNames()[0], {double(x), double(y), double(z)}, Interp::Nearest)[0],
                                float(fieldF(x, y, z)));
}

TEST(VtkFormats, VtiRoundTripThroughOurWriter)
{
    test::TempDir d;
    Cube cube = test::analyticCube(5, 4, 3, [](double x, double y, double z) { return fieldF(int(x), int(y), int(z)); }, "f");
    saveVti(cube, d / "a.vti");
    // VTK's own reader sees the array, dimensions and values.
    vtkNew<vtkXMLImageDataReader> r;
    r->SetFileName((d / "a.vti").c_str());
    r->Update();
    int dims[3];
    r->GetOutput()->GetDimensions(dims);
    EXPECT_EQ(dims[0], 5);
    EXPECT_EQ(dims[2], 3);
    auto* arr = r->GetOutput()->GetPointData()->GetArray("f");
    ASSERT_NE(arr, nullptr);
    EXPECT_FLOAT_EQ(float(arr->GetComponent(4 + 5 * (3 + 4 * 2), 0)), float(fieldF(4, 3, 2)));
    expectFieldF(loadCube(d / "a.vti"), "f");
}

TEST(Raw, LayoutsAndEndianness)
{
    test::TempDir d;
    {
        std::ofstream o(d / "a.raw", std::ios::binary);
        o.write("HDR!", 4);
        for (int z = 0; z < 3; ++z)
            for (int y = 0; y < 4; ++y)
                for (int x = 0; x < 5; ++x) {
                    const std::int16_t v = std::int16_t(fieldF(x, y, z) * 2);
                    const unsigned char b[2] = {static_cast<unsigned char>((v >> 8) & 0xff),
                                                static_cast<unsigned char>(v & 0xff)}; // big endian
                    o.write(reinterpret_cast<const char*>(b), 2);
                }
    }
    LoadOptions o;
    RawLayout L;
    L.shape = {5, 4, 3};
    L.type = "int16be";
    L.name = "density";
    L.headerBytes = 4;
    o.raw = L;
    o.spacing = {1, 1, 2.5};
    const Cube c = loadCube(d / "a.raw", o);
    EXPECT_DOUBLE_EQ(c.info.spacing.z, 2.5);
    for (int z = 0; z < 3; ++z)
        for (int x = 0; x < 5; ++x)
            EXPECT_FLOAT_EQ(sampleAt(c, "density", {double(x), 1, double(z)}, Interp::Nearest)[0],
                            float(std::int16_t(fieldF(x, 1, z) * 2)));
    L.type = "float32";
    o.raw = L;
    EXPECT_THROW(loadCube(d / "a.raw", o), ValueError); // size does not match the layout
    L.type = "complex64";
    o.raw = L;
    EXPECT_THROW(loadCube(d / "a.raw", o), ValueError);
}

TEST(Samples, RealMriVolumeLoads)
{
    const Cube c = loadCube(test::sourcePath("data-samples/mri_head/HeadMRVolume.mhd"));
    EXPECT_EQ(c.info.kind, "volume");
    EXPECT_EQ(c.info.width, 48);
    EXPECT_EQ(c.info.height, 62);
    EXPECT_EQ(c.info.depth, 42);
    EXPECT_DOUBLE_EQ(c.info.spacing.x, 4);
    const auto f = c.fields();
    ASSERT_EQ(f.size(), 1u);
    EXPECT_GT(f[0].max, 100); // uint8 MRI intensities
    EXPECT_LT(f[0].activeVoxels, c.info.voxelCount()); // air (zero) is not stored
}

// Independent readers: OpenVDB's vdb_print and Debian's python3-openvdb see our grids and
// metadata. Skipped (with a message) where the tools are not installed.
TEST(IndependentReaders, VdbPrintAndPyOpenVdb)
{
    test::TempDir d;
    Cube cube = loadCube(test::sourcePath("data-samples/moving_square"));
    saveVdb(cube, d / "sq.vdb");
    if (std::system("command -v vdb_print >/dev/null 2>&1") == 0) {
        const std::string cmd = "vdb_print -l " + (d / "sq.vdb") + " > " + (d / "p.txt");
        ASSERT_EQ(std::system(cmd.c_str()), 0);
        std::ifstream in(d / "p.txt");
        std::string all((std::istreambuf_iterator<char>(in)), {});
        EXPECT_NE(all.find("color"), std::string::npos) << all;
        EXPECT_NE(all.find("frame_count: 16"), std::string::npos) << all;
        EXPECT_NE(all.find("64 x 48 x 16"), std::string::npos) << all;
    } else {
        std::cout << "[  SKIPPED ] vdb_print not installed (libopenvdb-tools)\n";
    }
    if (std::system("/usr/bin/python3 -c 'import pyopenvdb' >/dev/null 2>&1") == 0) {
        const std::string py =
            "import pyopenvdb as vdb, sys\n"
            "grids, meta = vdb.readAll(sys.argv[1])\n"
            "g = [x for x in grids if x.name == 'color'][0]\n"
            "assert g['fps'] == 24.0, g['fps']\n"
            "assert meta['kind'] == 'video'\n"
            "v = g.getConstAccessor().getValue((6 + 2*3 + 1, 7 + 3 + 1, 3))\n"
            "assert min(v) > 0.99, v\n"
            "print('ok')\n";
        { std::ofstream(d / "check.py") << py; }
        const std::string cmd = "/usr/bin/python3 " + (d / "check.py") + " " + (d / "sq.vdb") + " > " + (d / "py.txt") + " 2>&1";
        const int rc = std::system(cmd.c_str());
        std::ifstream in(d / "py.txt");
        std::string all((std::istreambuf_iterator<char>(in)), {});
        EXPECT_EQ(rc, 0) << all;
        EXPECT_NE(all.find("ok"), std::string::npos) << all;
    } else {
        std::cout << "[  SKIPPED ] python3-openvdb not installed\n";
    }
}
