// cubist view --sweep (issue 14): the viewer's scenes are built from the turned volume, so
// its planes show what the cube turned beforehand (pipeline::sweepCube, as ingest --sweep
// writes it) shows; a bad axis is one error line before any window. Needs no display.
#include <cubist/core/error.h>
#include <cubist/pipeline/sweep.h>
#include <cubist/viewer/model.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "test_support.h"

#include "cube_fixtures.h"

#include <cmath>
#include <cstring>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::test;

namespace {

volume::Cube density(int W, int H, int D)
{
    return analyticCube(W, H, D, [](double x, double y, double z) { return std::hypot(x - 7.3, 1.4 * (y - 5.1)) + 0.2 * z * x; },
                        "density");
}

} // namespace

TEST(ViewerModel, SweepShowsTheTurnedVolume)
{
    TempDir dir;
    const volume::Cube cube = density(16, 12, 10);
    volume::saveVdb(cube, dir / "v.vdb");
    volume::saveVdb(pipeline::sweepCube(cube, pipeline::SweepAxis::Y), dir / "turned.vdb");
    viewer::ViewerOptions o;
    o.style = "slice";
    o.input = dir / "v.vdb";
    o.sweep = "y";
    viewer::ViewerModel swept(o);
    o.input = dir / "turned.vdb";
    o.sweep = "z";
    viewer::ViewerModel turned(o);
    o.input = dir / "v.vdb";
    viewer::ViewerModel plain(o);
    for (const Vec3 n : {Vec3{0, 0, 1}, Vec3{0.2, 0.3, 1}}) {
        swept.setPlane({7.5, 4.5, 6}, n);
        turned.setPlane({7.5, 4.5, 6}, n);
        const Image& a = swept.render();
        const Image& b = turned.render();
        ASSERT_EQ(a.width, b.width);
        ASSERT_EQ(a.height, b.height);
        ASSERT_EQ(a.data.size(), b.data.size());
        EXPECT_EQ(std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(float)), 0) << n.y;
    }
    // sweep y turns the 16 x 12 x 10 volume to (z, x, y): 10 x 16 x 12, not what the plain one shows
    plain.setPlane({7.5, 4.5, 6}, {0, 0, 1});
    swept.setPlane({7.5, 4.5, 6}, {0, 0, 1});
    const Image& p = plain.render();
    const Image& q = swept.render();
    EXPECT_TRUE(p.width != q.width || p.height != q.height ||
                std::memcmp(p.data.data(), q.data.data(), p.data.size() * sizeof(float)) != 0);
    o.sweep = "w";
    try {
        viewer::ViewerModel::checkInputs(o);
        ADD_FAILURE() << "no error";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("--sweep 'w': expected x, y or z"), std::string::npos) << e.what();
    }
}
