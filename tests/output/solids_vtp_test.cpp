#include <cubist/output/solids_vtp.h>

#include "test_support.h"

#include <gtest/gtest.h>
#include <vtkDataArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkXMLPolyDataReader.h>

using namespace cubist;

// VTK's own reader (what ParaView uses) sees one polyline per worm through (x(t), y(t), t).
TEST(SolidsVtp, WormsAreReadBackAsPolylines)
{
    test::TempDir d;
    std::vector<solids::Solid> worms;
    for (int k = 0; k < 3; ++k) {
        solids::Solid s;
        s.id = 7 + k;
        s.t0 = 2 * k;
        s.t1 = 2 * k + 10;
        std::vector<double> x(11), y(11), r(11, 0.5);
        for (int i = 0; i < 11; ++i) {
            x[i] = 3 + k + 0.5 * i;
            y[i] = 4 - 0.25 * i;
        }
        s.tracks.emplace_back("x", solids::fitFrames(s.t0, x));
        s.tracks.emplace_back("y", solids::fitFrames(s.t0, y));
        s.tracks.emplace_back("r", solids::fitFrames(s.t0, r));
        worms.push_back(s);
    }
    output::writeSolidsVtp(worms, d / "w.vtp");
    vtkNew<vtkXMLPolyDataReader> rd;
    rd->SetFileName((d / "w.vtp").c_str());
    rd->Update();
    vtkPolyData* pd = rd->GetOutput();
    EXPECT_EQ(pd->GetNumberOfLines(), 3);
    EXPECT_EQ(pd->GetNumberOfPoints(), 33);
    double p[3];
    pd->GetPoint(11 + 5, p); // worm 1, frame t0 + 5
    EXPECT_NEAR(p[0], 3 + 1 + 2.5, 1e-9);
    EXPECT_NEAR(p[1], 4 - 1.25, 1e-9);
    EXPECT_NEAR(p[2], 2 + 5, 1e-12);
    ASSERT_NE(pd->GetPointData()->GetArray("r"), nullptr);
    EXPECT_NEAR(pd->GetPointData()->GetArray("r")->GetComponent(20, 0), 0.5, 1e-9);
}

TEST(SolidsVtp, SweptSurfacesOfKdCutsAndCuttingLines)
{
    test::TempDir d;
    // Cell 2 sits at depth 1, where cuts are horizontal (y), here at y = 12 in a 20 x 30 cell.
    solids::Solid cell;
    cell.kind = solids::SolidKind::KdCell;
    cell.id = 2;
    cell.t0 = 0;
    cell.t1 = 9;
    auto constant = [](double v) { return solids::fitFrames(0, std::vector<double>(10, v)); };
    cell.tracks = {{"x0", constant(0)}, {"y0", constant(0)}, {"x1", constant(20)}, {"y1", constant(30)}, {"cut", constant(12)}};
    output::writeSolidsVtp({cell}, d / "k.vtp");
    vtkNew<vtkXMLPolyDataReader> rd;
    rd->SetFileName((d / "k.vtp").c_str());
    rd->Update();
    EXPECT_EQ(rd->GetOutput()->GetNumberOfPolys(), 9); // a quad between each pair of frames
    double p[3];
    rd->GetOutput()->GetPoint(1, p);
    EXPECT_NEAR(p[0], 20, 1e-9); // depth 1 cuts horizontally: the segment spans x0..x1 at y = cut
    EXPECT_NEAR(p[1], 12, 1e-9);

    solids::CuttingSurface diag{{solids::CuttingLineKey{0, {10, 10}, {1, 1}}}};
    output::writeCuttingSurfacesVtp({diag}, 40, 30, 5, d / "s.vtp");
    rd->SetFileName((d / "s.vtp").c_str());
    rd->Update();
    EXPECT_EQ(rd->GetOutput()->GetNumberOfPolys(), 4);
    rd->GetOutput()->GetPoint(1, p); // clipped where y reaches 30
    EXPECT_NEAR(p[0], 30, 1e-9);
    EXPECT_NEAR(p[1], 30, 1e-9);
}
