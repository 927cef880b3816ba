// A style file's data section in voronoi, tiles and shards (issue 14): each colours its
// primitives through the transfer function by a scalar field, sampled where the primitive
// takes its colour (voronoi: the worm's point, at the plane's or the pixel's time; tiles: the
// field's mean over each cell; shards: the field at each pixel's texel), on time planes and on
// other planes; keys a style cannot give a meaning to are refused, naming the file and the key.
#include <cubist/core/error.h>
#include <cubist/pipeline/data_map.h>
#include <cubist/pipeline/recipes.h>
#include <cubist/solids/bspline.h>
#include <cubist/style/params.h>
#include <cubist/style/styles.h>
#include <cubist/style/transfer.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "cube_fixtures.h"
#include "style_fixtures.h"
#include "test_support.h"

#include <cmath>
#include <filesystem>
#include <gtest/gtest.h>

using namespace cubist;
using style::TransferFunction;
namespace fs = std::filesystem;

namespace {

using cubist::test::errorOf;

void expectColour(const draw::Rgb& got, const std::array<double, 3>& want, double tol, const std::string& what)
{
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], tol) << what << " channel " << k;
}

/// A moving grey texture (so that flow and importance have something to follow) with two
/// more fields: temp = 100 + 3t (constant on each time plane) and ramp = x + 2y (constant in t).
volume::Cube dataVideo(int W = 32, int H = 24, int D = 8)
{
    volume::Cube cube = test::greyVideo(W, H, D, [](double x, double y, double t) {
        return 0.5 + 0.3 * std::sin(0.5 * x + 0.4 * t) * std::cos(0.45 * y);
    });
    for (const auto& [name, f] : {std::pair<std::string, std::function<double(double, double, double)>>{
                                      "temp", [](double, double, double z) { return 100 + 3 * z; }},
                                  {"ramp", [](double x, double y, double) { return x + 2 * y; }}}) {
        volume::Cube c = test::analyticCube(W, H, D, f, name);
        volume::setGrid(cube, volume::findGrid(c, name));
    }
    return cube;
}

} // namespace

TEST(DataStyles, VoronoiCellsTakeTheFieldAlongTheirWormOnTimeAndCuttingPlanes)
{
    // Two worms at rest on y = 20, x = 8 and x = 40; "temp" rises along the first (10 + t)
    // and stays at 25 along the second.
    std::vector<solids::Solid> worms;
    for (int i = 0; i < 2; ++i) {
        auto w = test::worm(i + 1, 0, 19, [i](double) { return std::array<double, 2>{8.0 + 32 * i, 20}; });
        std::vector<double> v(20);
        for (int t = 0; t < 20; ++t) v[t] = i == 0 ? 10 + t : 25;
        w.tracks.emplace_back("temp", solids::fitFrames(0, v));
        worms.push_back(std::move(w));
    }
    const style::Scene scene = test::sceneOf(worms);
    style::StyleParams p;
    p.style = style::StyleKind::Voronoi;
    p.voronoi.jitter = 0;
    p.data.colour.field = "temp";
    p.data.colour.range = {10, 30};
    auto st = style::makeStyle(p, scene);
    const TransferFunction tf(TransferFunction::preset("viridis"), 10, 30, false);
    // The time plane at t = 5: each cell the field at its worm's point.
    const auto d = st->frame(5);
    const auto& cells = std::get<draw::CellLayer>(d.layers.at(0)).cells;
    ASSERT_EQ(cells.size(), 2u);
    for (const auto& c : cells) expectColour(c.colour, tf.linear(c.id == 1 ? 15 : 25), 1e-6, "cell " + std::to_string(c.id));
    // An x-t plane through y = 20: pixel (i, j) lies at (i, 20, j); the cell of worm 1 takes
    // the field at the pixel's time.
    volume::SliceGeometry g;
    g.origin = {-0.5, 20, -0.5};
    g.du = {1, 0, 0};
    g.dv = {0, 0, 1};
    g.width = 64;
    g.height = 20;
    draw::DrawList xt;
    st->frame(g, 0, xt);
    const auto& px = std::get<draw::PixelLayer>(xt.layers.at(0));
    for (int j : {0, 7, 19}) {
        expectColour(px.colour[std::size_t(j) * 64 + 8], tf.linear(10 + j), 1e-5, "x-t pixel (8, " + std::to_string(j) + ")");
        expectColour(px.colour[std::size_t(j) * 64 + 3], tf.linear(10 + j), 1e-5, "x-t pixel (3, " + std::to_string(j) + ")");
        expectColour(px.colour[std::size_t(j) * 64 + 50], tf.linear(25), 1e-5, "x-t pixel (50, " + std::to_string(j) + ")");
    }
    // Without the data section the cells keep their worms' r, g, b.
    style::StyleParams plain = p;
    plain.data = {};
    const auto pd = style::makeStyle(plain, scene)->frame(5);
    expectColour(std::get<draw::CellLayer>(pd.layers.at(0)).cells.at(0).colour, {0.5, 0.2, 0.1}, 1e-6, "plain cell");
    // A field the worms lack is named, with the tracks they have.
    p.data.colour.field = "pressure";
    EXPECT_NE(errorOf([&] { style::makeStyle(p, scene); })
                  .find("voronoi style: data field 'pressure': worm 1 has no track of that name (tracks: x, y, r, g, b, orientation, temp)"),
              std::string::npos);
}

TEST(DataStyles, TilesFillEachCellWithTheFieldsMeanOverIt)
{
    volume::Cube cube = dataVideo();
    pipeline::KdTreeRecipe r;
    r.depth = 3;
    auto cells = pipeline::buildKdTree(cube, "", r);
    EXPECT_EQ(pipeline::sampleDataTracks(cells, cube, {"ramp"}), cells.size());
    // Each cell's track: the mean of ramp over the pixels whose centres lie in its rectangle,
    // by brute force at whole frames (the fit follows the means closely; ramp is steady in t).
    const int W = 32, H = 24;
    double worst = 0;
    for (const auto& c : cells)
        for (int t = 0; t < 8; ++t) {
            const double x0 = c.track("x0").at(t), y0 = c.track("y0").at(t), x1 = c.track("x1").at(t), y1 = c.track("y1").at(t);
            double sum = 0;
            int n = 0;
            for (int y = std::clamp(int(std::lround(y0)), 0, H - 1); y < std::clamp(int(std::lround(y1)), int(std::lround(y0)) + 1, H); ++y)
                for (int x = std::clamp(int(std::lround(x0)), 0, W - 1); x < std::clamp(int(std::lround(x1)), int(std::lround(x0)) + 1, W); ++x)
                    sum += x + 2 * y, ++n;
            ASSERT_GT(n, 0);
            worst = std::max(worst, std::abs(c.track("ramp").at(t) - sum / n));
        }
    EXPECT_LT(worst, 0.5) << "of a range of 77";
    // The style: every tile (depth 3, no lines) in the colour of its cell's mean.
    style::StyleParams p;
    p.style = style::StyleKind::Tiles;
    p.tiles.depth = 3;
    p.tiles.lineWidth = 0;
    p.data.colour.field = "ramp";
    p.data.colour.map = "cool_to_warm";
    p.data.colour.range = {0, 77};
    style::Scene scene = test::sceneOf(cells, W, H, 8);
    auto st = style::makeStyle(p, scene);
    const TransferFunction tf(TransferFunction::preset("cool_to_warm"), 0, 77, false);
    const auto d = st->frame(4);
    const auto& polys = std::get<draw::PolygonLayer>(d.layers.at(0)).polygons;
    ASSERT_EQ(polys.size(), 8u);
    for (const auto& poly : polys) {
        const solids::Solid* c = nullptr;
        for (const auto& s : cells)
            if (std::uint32_t(&s - cells.data()) + 1 == poly.id) c = &s;
        ASSERT_TRUE(c);
        expectColour(poly.colour, tf.linear(c->track("ramp").at(4)), 1e-6, "tile " + std::to_string(c->id));
    }
    // A cut through x = 10.5 along t (a y-t plane): each pixel the tile it falls in, by its mean.
    volume::SliceGeometry g;
    g.origin = {10.5, -0.5, -0.5};
    g.du = {0, 1, 0};
    g.dv = {0, 0, 1};
    g.width = H;
    g.height = 8;
    draw::DrawList cut;
    st->frame(g, 0, cut);
    const auto& px = std::get<draw::PixelLayer>(cut.layers.at(0));
    int checked = 0;
    for (int j = 0; j < 8; ++j)
        for (int i = 0; i < H; ++i) {
            const double y = i, t = j;
            for (const auto& c : cells) {
                if (c.id < 8 || c.id >= 16) continue; // depth 3
                if (10.5 >= c.track("x0").at(t) + 0.01 && 10.5 < c.track("x1").at(t) - 0.01 && y >= c.track("y0").at(t) + 0.01 &&
                    y < c.track("y1").at(t) - 0.01) {
                    expectColour(px.colour[std::size_t(j) * H + i], tf.linear(c.track("ramp").at(t)), 1e-5,
                                 "y-t pixel (" + std::to_string(i) + ", " + std::to_string(j) + ")");
                    ++checked;
                }
            }
        }
    EXPECT_GT(checked, 150);
    // Cells without the track are named.
    style::StyleParams q = p;
    q.data.colour.field = "pressure";
    EXPECT_NE(errorOf([&] { style::makeStyle(q, scene); }).find("tiles style: data field 'pressure': kd-cell 2 has no track"),
              std::string::npos);
}

TEST(DataStyles, KeysWithoutAMeaningAreRefusedNamingTheFile)
{
    const auto bad = [](const std::string& j) { return errorOf([&] { style::parseStyleParams(j, "look.json"); }); };
    EXPECT_NE(bad(R"({"style": "voronoi", "data": {"size": {"field": "rho"}}})")
                  .find("look.json: data.size.field = \"rho\": the voronoi style has no stroke size to map"),
              std::string::npos);
    EXPECT_NE(bad(R"({"style": "tiles", "data": {"opacity": {"field": "rho"}}})")
                  .find("look.json: data.opacity.field = \"rho\": the tiles style has no stroke opacity to map"),
              std::string::npos);
    EXPECT_NE(bad(R"({"style": "shards", "shards": {"video_b": "b.mp4"}, "data": {"colour": {"field": "rho"}}})")
                  .find("look.json: data.colour.field = \"rho\": with shards.video_b"),
              std::string::npos);
    EXPECT_NE(bad(R"({"style": "mosaic", "data": {"colour": {"field": "rho"}}})")
                  .find("look.json: data.colour.field = \"rho\": the mosaic style maps no data field"),
              std::string::npos);
    EXPECT_NE(bad(R"({"style": "slice", "data": {"colour": {"field": "rho"}}})").find("the slice style maps no data field"),
              std::string::npos);
    // what each style does map is read
    for (const char* s : {"paint", "voronoi", "tiles", "shards"})
        EXPECT_NO_THROW(style::parseStyleParams(std::string(R"({"style": ")") + s + R"(", "data": {"colour": {"field": "rho"}}})", "ok.json"));
    EXPECT_NO_THROW(style::parseStyleParams(R"({"data": {"size": {"field": "rho"}, "opacity": {"field": "t"}}})", "ok.json"));
    // the style set after reading (--style), checked by makeStyle
    auto p = style::parseStyleParams(R"({"data": {"size": {"field": "rho"}}})", "ok.json");
    p.style = style::StyleKind::Tiles;
    std::vector<solids::Solid> none;
    EXPECT_NE(errorOf([&] { style::makeStyle(p, test::sceneOf(none)); }).find("data.size.field = \"rho\": the tiles style has no stroke size"),
              std::string::npos);
}

// The whole run: voronoi, tiles and shards rendered from a generated cube through the field's
// transfer function, pixel by pixel in the EXR frames.
// Issue 14: shards textured from a field read that field alone, not every grid of the dataset.
// Proved by a grid it never needs holding a NaN: loading the whole cube refuses it (naming the
// field), while shards mapping "temp" render, with the same pixels as from a file without it.
TEST(DataStylesCli, ShardsFromAFieldLoadThatFieldAlone)
{
    test::TempDir d;
    volume::saveVdb(dataVideo(), d / "clean.vdb");
    volume::Cube dirty = dataVideo();
    {
        auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(volume::findGrid(dirty, "ramp")->deepCopyGrid());
        ASSERT_TRUE(g);
        g->tree().setValue(openvdb::Coord(3, 0, 5), std::nanf(""));
        g->setName("unused");
        volume::setGrid(dirty, g);
    }
    volume::saveVdb(dirty, d / "dirty.vdb");
    test::spit(d / "lines.json", R"({"lines": [{"keys": [{"frame": 0, "center": [16, 12], "direction": [1, 0.3]}]},
        {"keys": [{"frame": 0, "center": [10, 8], "direction": [0.2, 1]}]}]})");
    test::spit(d / "sh.json", R"({"style": "shards", "shards": {"time_jitter": 0, "zoom_jitter": 0},
        "data": {"colour": {"field": "temp", "range": [100, 121]}}})");
    // the whole cube (what an importance layer still loads, as every such render did before)
    // meets the NaN and says where
    test::expectErrorLine(test::runCubist({"render", d / "dirty.vdb", "--params", d / "sh.json", "--lines", d / "lines.json",
                                           "--frames", "4:5", "--layers", "importance", "-o", d / "out_whole"}),
                          {"dirty.vdb", "NaN in field 'unused'"});
    for (const char* in : {"clean", "dirty"}) {
        const auto r = test::runCubist({"render", d / (std::string(in) + ".vdb"), "--params", d / "sh.json", "--lines", d / "lines.json",
                                        "--frames", "4:5", "--float", "-o", d / (std::string("out_") + in)});
        ASSERT_EQ(r.status, 0) << in << ": " << r.err;
    }
    for (const char* f : {"shards.0005.exr", "shards.0006.exr"}) {
        int w = 0, h = 0;
        EXPECT_EQ(test::readExrChannel(d / "out_clean/" + f, "R", w, h), test::readExrChannel(d / "out_dirty/" + f, "R", w, h)) << f;
        EXPECT_EQ(test::readExrChannel(d / "out_clean/" + f, "data.temp", w, h),
                  test::readExrChannel(d / "out_dirty/" + f, "data.temp", w, h))
            << f;
    }
}

TEST(DataStylesCli, VoronoiTilesAndShardsRenderTheFieldsColours)
{
    test::TempDir d;
    volume::saveVdb(dataVideo(), d / "v.vdb");
    // temp is 100 + 3t on every time plane: every voronoi cell and every tile at T = 2 is
    // temp's colour at 106, its range the field's [100, 121].
    const TransferFunction warm(TransferFunction::preset("cool_to_warm"), 100, 121, false);
    test::spit(d / "vor.json", R"({"style": "voronoi", "voronoi": {"jitter": 0},
        "data": {"colour": {"field": "temp", "map": "cool_to_warm"}}})");
    test::spit(d / "tiles.json", R"({"style": "tiles", "tiles": {"depth": 3, "line_width": 0},
        "data": {"colour": {"field": "temp", "map": "cool_to_warm"}}})");
    for (const char* style : {"voronoi", "tiles"}) {
        const std::string out = d / (std::string("out_") + style);
        const auto r = test::runCubist({"render", d / "v.vdb", "--params", d / (std::string(style == std::string("voronoi") ? "vor" : "tiles") + ".json"),
                                        "--frames", "2:2", "--float", "-o", out});
        ASSERT_EQ(r.status, 0) << r.err;
        int w = 0, h = 0;
        const std::string frame = out + "/" + style + ".0003.exr";
        const auto R = test::readExrChannel(frame, "R", w, h), G = test::readExrChannel(frame, "G", w, h),
                   B = test::readExrChannel(frame, "B", w, h);
        ASSERT_EQ(w, 32);
        const auto want = warm.linear(106);
        int coloured = 0;
        for (std::size_t k = 0; k < R.size(); ++k) {
            if (R[k] == 0 && G[k] == 0 && B[k] == 0) continue; // voronoi's background, outside every cell
            ++coloured;
            EXPECT_NEAR(R[k], want[0], 1e-5) << style << " pixel " << k;
            EXPECT_NEAR(G[k], want[1], 1e-5) << style << " pixel " << k;
            EXPECT_NEAR(B[k], want[2], 1e-5) << style << " pixel " << k;
        }
        EXPECT_EQ(coloured, 32 * 24) << style;
        EXPECT_TRUE(fs::exists(out + "/" + style + ".legend.png")) << style;
    }
    // shards: ramp = x + 2y is steady in t, so with zoom 1 each pixel (i, j) shows its own
    // value's colour, whatever the shard's time offset.
    test::spit(d / "lines.json", R"({"lines": [{"keys": [{"frame": 0, "center": [10, 12], "direction": [1, 2]}]},
        {"keys": [{"frame": 0, "center": [16, 8], "direction": [1, 0]}]}]})");
    test::spit(d / "shards.json", R"({"style": "shards", "shards": {"zoom_jitter": 0, "outline": 0, "ring": 2},
        "data": {"colour": {"field": "ramp", "range": [0, 77]}}})");
    const auto r = test::runCubist({"render", d / "v.vdb", "--params", d / "shards.json", "--lines", d / "lines.json",
                                    "--frames", "3:3", "--float", "-o", d / "out_shards"});
    ASSERT_EQ(r.status, 0) << r.err;
    const TransferFunction vir(TransferFunction::preset("viridis"), 0, 77, false);
    int w = 0, h = 0;
    const std::string frame = d / "out_shards/shards.0004.exr";
    const auto R = test::readExrChannel(frame, "R", w, h), G = test::readExrChannel(frame, "G", w, h),
               B = test::readExrChannel(frame, "B", w, h);
    ASSERT_EQ(w, 32);
    for (int j = 0; j < 24; ++j)
        for (int i = 0; i < 32; ++i) {
            const auto want = vir.linear(i + 2 * j);
            const std::size_t k = std::size_t(j) * 32 + i;
            EXPECT_NEAR(R[k], want[0], 1e-4) << "shards pixel " << i << "," << j;
            EXPECT_NEAR(G[k], want[1], 1e-4) << "shards pixel " << i << "," << j;
            EXPECT_NEAR(B[k], want[2], 1e-4) << "shards pixel " << i << "," << j;
        }
    // and on an x-t plane through row 5: pixel (i, j) shows ramp(i, 5)
    const auto xt = test::runCubist({"render", d / "v.vdb", "--params", d / "shards.json", "--lines", d / "lines.json",
                                     "--xt", "5", "--float", "-o", d / "out_shards_xt"});
    ASSERT_EQ(xt.status, 0) << xt.err;
    const auto XR = test::readExrChannel(d / "out_shards_xt/shards.0001.exr", "R", w, h);
    ASSERT_EQ(w, 32);
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < 32; ++i) EXPECT_NEAR(XR[std::size_t(j) * 32 + i], vir.linear(i + 10)[0], 1e-4) << "x-t " << i << "," << j;
    // a key a style cannot map: one line naming the file and the key
    test::spit(d / "bad.json", R"({"style": "shards", "data": {"size": {"field": "ramp"}}})");
    const auto b = test::runCubist({"render", d / "v.vdb", "--params", d / "bad.json", "--lines", d / "lines.json", "-o", d / "out_bad"});
    test::expectErrorLine(b, {"bad.json", "data.size.field", "no stroke size"});
    EXPECT_FALSE(fs::exists(d / "out_bad"));
}
