// World placement (issue 14): a turned (swept) cube and the worms grown through it land on
// the original dataset: CubeInfo::axes with spacing and origin (index to world), applied by
// the .vti writer (a direction matrix) and the .vtp writer, with anisotropic spacing
// (1, 1, 1.5) as the issue asks.
#include <cubist/output/solids_vtp.h>
#include <cubist/pipeline/sweep.h>
#include <cubist/volume/io.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include "cube_fixtures.h"
#include "test_support.h"

#include <cmath>
#include <filesystem>
#include <gtest/gtest.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkMatrix3x3.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkXMLImageDataReader.h>
#include <vtkXMLPolyDataReader.h>

using namespace cubist;
namespace fs = std::filesystem;

namespace {

// v = x + 10 y + 100 z of the source index: which source voxel a value came from is visible.
double v(double x, double y, double z) { return x + 10 * y + 100 * z; }

volume::Cube source()
{
    volume::Cube c = test::analyticCube(8, 6, 5, v, "v");
    c.info.spacing = {1, 1, 1.5};
    c.info.origin = {10, 20, 30};
    auto g = volume::findGrid(c, "v");
    g->setTransform(volume::cubeTransform(c.info));
    return c;
}

/// The source index of a world point of the source cube.
std::array<double, 3> sourceIndex(const double w[3]) { return {w[0] - 10, w[1] - 20, (w[2] - 30) / 1.5}; }

} // namespace

TEST(WorldPlacement, TurnedCubeKeepsItsVoxelsWorldPositions)
{
    const volume::Cube src = source();
    for (auto axis : {pipeline::SweepAxis::X, pipeline::SweepAxis::Y, pipeline::SweepAxis::Z}) {
        const volume::Cube t = pipeline::sweepCube(src, axis);
        volume::FieldSampler s(t, "v", volume::Interp::Nearest);
        for (int k = 0; k < t.info.depth; ++k)
            for (int j = 0; j < t.info.height; ++j)
                for (int i = 0; i < t.info.width; ++i) {
                    const Vec3 w = t.info.toWorld({double(i), double(j), double(k)});
                    const double ww[3] = {w.x, w.y, w.z};
                    const auto si = sourceIndex(ww);
                    ASSERT_NEAR(s.at({double(i), double(j), double(k)})[0], v(si[0], si[1], si[2]), 1e-3)
                        << pipeline::toString(axis) << " voxel " << i << "," << j << "," << k;
                }
    }
    const volume::Cube x = pipeline::sweepCube(src, pipeline::SweepAxis::X);
    EXPECT_EQ(x.info.axes, (std::array<int, 3>{1, 2, 0}));
    EXPECT_TRUE(x.info.turned());
    // turning twice composes: x then x again is the sweep along y's turn (cyclic)
    const volume::Cube xx = pipeline::sweepCube(x, pipeline::SweepAxis::X);
    EXPECT_EQ(xx.info.axes, pipeline::sweepCube(src, pipeline::SweepAxis::Y).info.axes);
}

TEST(WorldPlacement, VtiAndVtpOfATurnedCubeLandOnTheDataset)
{
    test::TempDir d;
    const volume::Cube src = source();
    for (auto axis : {pipeline::SweepAxis::Z, pipeline::SweepAxis::X, pipeline::SweepAxis::Y}) {
        const volume::Cube t = pipeline::sweepCube(src, axis);
        const std::string vti = d / (std::string("t_") + pipeline::toString(axis) + ".vti");
        volume::saveVti(t, vti);
        vtkNew<vtkXMLImageDataReader> r;
        r->SetFileName(vti.c_str());
        r->Update();
        vtkImageData* img = r->GetOutput();
        vtkDataArray* arr = img->GetPointData()->GetArray("v");
        ASSERT_TRUE(arr) << vti;
        int dims[3];
        img->GetDimensions(dims);
        for (int k = 0; k < dims[2]; ++k)
            for (int j = 0; j < dims[1]; ++j)
                for (int i = 0; i < dims[0]; ++i) {
                    double w[3];
                    img->TransformContinuousIndexToPhysicalPoint(i, j, k, w);
                    const auto si = sourceIndex(w);
                    const vtkIdType id = (vtkIdType(k) * dims[1] + j) * dims[0] + i;
                    ASSERT_NEAR(arr->GetTuple1(id), v(si[0], si[1], si[2]), 1e-3) << vti << " point " << i << "," << j << "," << k;
                }
        // a worm through the turned cube: its .vtp points are where its samples came from
        solids::Solid worm;
        worm.id = 1;
        worm.t0 = 0;
        worm.t1 = t.info.depth - 1;
        std::vector<double> xs, ys, vs;
        volume::FieldSampler s(t, "v", volume::Interp::Linear);
        for (int k = 0; k <= worm.t1; ++k) {
            xs.push_back(1.5 + 0.25 * k);
            ys.push_back(2.25);
            vs.push_back(s.at({xs.back(), ys.back(), double(k)})[0]);
        }
        worm.tracks.emplace_back("x", solids::fitFrames(0, xs));
        worm.tracks.emplace_back("y", solids::fitFrames(0, ys));
        worm.tracks.emplace_back("value", solids::fitFrames(0, vs));
        const std::string vtp = d / (std::string("w_") + pipeline::toString(axis) + ".vtp");
        output::writeSolidsVtp({worm}, vtp, &t.info);
        vtkNew<vtkXMLPolyDataReader> pr;
        pr->SetFileName(vtp.c_str());
        pr->Update();
        vtkPolyData* pd = pr->GetOutput();
        ASSERT_EQ(pd->GetNumberOfPoints(), vtkIdType(xs.size()));
        vtkDataArray* val = pd->GetPointData()->GetArray("value");
        for (vtkIdType p = 0; p < pd->GetNumberOfPoints(); ++p) {
            double w[3];
            pd->GetPoint(p, w);
            const auto si = sourceIndex(w);
            EXPECT_NEAR(val->GetTuple1(p), v(si[0], si[1], si[2]), 2e-3) << vtp << " point " << p;
        }
    }
}

TEST(WorldPlacement, AxesSurviveAVdbAndTheCli)
{
    test::TempDir d;
    const volume::Cube src = source();
    volume::saveVdb(src, d / "src.vdb");
    const volume::Cube t = pipeline::sweepCube(src, pipeline::SweepAxis::X);
    volume::saveVdb(t, d / "t.vdb");
    const volume::Cube back = volume::loadCube(d / "t.vdb");
    EXPECT_EQ(back.info.axes, t.info.axes);
    EXPECT_NEAR(back.info.spacing.y, 1.5, 1e-12);
    EXPECT_NEAR(back.info.toWorld({1, 2, 3}).z, t.info.toWorld({1, 2, 3}).z, 1e-12);
    // cubist ingest --sweep x to .vti: a direction matrix turns it back onto the dataset
    auto r = test::runCubist({"ingest", d / "src.vdb", "--sweep", "x", "-o", d / "t.vti"});
    ASSERT_EQ(r.status, 0) << r.err;
    vtkNew<vtkXMLImageDataReader> ir;
    const std::string vti = d / "t.vti";
    ir->SetFileName(vti.c_str());
    ir->Update();
    double w[3];
    ir->GetOutput()->TransformContinuousIndexToPhysicalPoint(2, 3, 4, w); // turned (y, z, x) = source (4, 2, 3)
    EXPECT_NEAR(w[0], 14, 1e-9);
    EXPECT_NEAR(w[1], 22, 1e-9);
    EXPECT_NEAR(w[2], 34.5, 1e-9);
    // cubist grow --sweep x --vtp: worm points in the dataset's world, inside its bounds
    r = test::runCubist({"grow", d / "src.vdb", "--sweep", "x", "--field", "isodensity:v", "--colour", "v", "--separation",
                         "2", "-o", d / "w.cbs", "--vtp", d / "w.vtp"});
    ASSERT_EQ(r.status, 0) << r.err;
    vtkNew<vtkXMLPolyDataReader> pr;
    const std::string vtp = d / "w.vtp";
    pr->SetFileName(vtp.c_str());
    pr->Update();
    vtkPolyData* pd = pr->GetOutput();
    ASSERT_GT(pd->GetNumberOfPoints(), 0);
    vtkDataArray* val = pd->GetPointData()->GetArray("value");
    ASSERT_TRUE(val);
    // A worm's points lie within a voxel of the dataset (a worm may end a step past a face);
    // where they lie inside it, the value it recorded is the field at that world point.
    vtkIdType inside = 0;
    for (vtkIdType p = 0; p < pd->GetNumberOfPoints(); ++p) {
        pd->GetPoint(p, w);
        EXPECT_GE(w[0], 10 - 1);
        EXPECT_LE(w[0], 17 + 1);
        EXPECT_GE(w[1], 20 - 1);
        EXPECT_LE(w[1], 25 + 1);
        EXPECT_GE(w[2], 30 - 1.5);
        EXPECT_LE(w[2], 36 + 1.5);
        const auto si = sourceIndex(w);
        if (!(si[0] >= 0 && si[0] <= 7 && si[1] >= 0 && si[1] <= 5 && si[2] >= 0 && si[2] <= 4)) continue;
        ++inside;
        EXPECT_NEAR(val->GetTuple1(p), v(si[0], si[1], si[2]), 0.05) << "point " << p;
    }
    EXPECT_GE(inside, 20); // of 69 on this small volume: many worms run along its faces
}
