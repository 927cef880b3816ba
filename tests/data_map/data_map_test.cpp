// Data mapped to rendering parameters at render time (issue 14, item 4): transfer functions
// (presets, control points, range, log, NaN, clamping), the style file's data section, paint
// drawing a field through them, the pipeline sampling a cube's field along worms, the legend,
// and `cubist render` writing the legend and the data layer beside the frames.
#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/pipeline/data_map.h>
#include <cubist/style/params.h>
#include <cubist/style/styles.h>
#include <cubist/style/transfer.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "cube_fixtures.h"
#include "style_fixtures.h"
#include "test_support.h"

#include <cmath>
#include <filesystem>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

using namespace cubist;
using style::TransferFunction;
namespace fs = std::filesystem;

namespace {

using cubist::test::errorOf;

void expectRgb(const std::array<double, 3>& got, std::array<double, 3> want, double tol = 1e-12)
{
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], tol) << "channel " << k;
}

const std::array<double, 3> kViridis0 = {0.267004, 0.004874, 0.329415}, kViridis16 = {0.127568, 0.566949, 0.550556},
                            kViridis1 = {0.277018, 0.050344, 0.375715}, kViridis32 = {0.993248, 0.906157, 0.143936};

} // namespace

TEST(TransferFunction, ViridisMapsKnownValuesToItsEntries)
{
    TransferFunction tf(TransferFunction::preset("viridis"), 10, 20, false);
    expectRgb(tf.srgb(10), kViridis0);
    expectRgb(tf.srgb(15), kViridis16); // u = 1/2: the 17th of 33 entries
    expectRgb(tf.srgb(20), kViridis32);
    // halfway between the first two entries (u = 1/64)
    const auto h = tf.srgb(10 + 10.0 / 64);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(h[k], 0.5 * (kViridis0[k] + kViridis1[k]), 1e-12);
    // linear light: the sRGB colour decoded
    const auto l = tf.linear(15);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(l[k], srgbToLinear(kViridis16[k]), 1e-12);
}

TEST(TransferFunction, CoolToWarmIsParaViewsDefault)
{
    TransferFunction tf(TransferFunction::preset("cool_to_warm"), -1, 1, false);
    expectRgb(tf.srgb(-1), {0.231373, 0.298039, 0.752941}, 1e-6);
    expectRgb(tf.srgb(0), {0.865003, 0.865003, 0.865003}, 1e-12);
    expectRgb(tf.srgb(1), {0.705882, 0.0156863, 0.14902}, 1e-12);
    expectRgb(tf.srgb(-0.5), {0.553523, 0.688409, 0.994917}, 1e-12); // VTK's diverging space at u = 1/4
}

TEST(TransferFunction, RangeIsClampedAndNaNTakesTheNaNColour)
{
    TransferFunction tf(TransferFunction::preset("viridis"), 10, 20, false, {0.25, 0.5, 0.75});
    expectRgb(tf.srgb(-1e30), kViridis0);
    expectRgb(tf.srgb(9.999), kViridis0);
    expectRgb(tf.srgb(20.001), kViridis32);
    expectRgb(tf.srgb(1e30), kViridis32);
    for (double v : {std::nan(""), double(INFINITY), -double(INFINITY)}) {
        const auto c = tf.linear(v);
        EXPECT_EQ(c[0], 0.25);
        EXPECT_EQ(c[1], 0.5);
        EXPECT_EQ(c[2], 0.75);
        EXPECT_NEAR(tf.srgb(v)[1], linearToSrgb(0.5), 1e-12);
    }
}

TEST(TransferFunction, LogScaleAndControlPoints)
{
    TransferFunction lg(TransferFunction::preset("viridis"), 1, 100, true);
    expectRgb(lg.srgb(10), kViridis16, 1e-9); // the geometric middle
    expectRgb(lg.srgb(0), kViridis0);         // <= 0 lies below any log range
    expectRgb(lg.srgb(-5), kViridis0);
    EXPECT_NEAR(lg.valueAt(0.5), 10, 1e-9);
    TransferFunction cp({{0, 0, 0, 0}, {0.25, 1, 0, 0}, {1, 0, 0, 1}}, 0, 8, false);
    expectRgb(cp.srgb(1), {0.5, 0, 0});  // u = 1/8
    expectRgb(cp.srgb(2), {1, 0, 0});    // on a point
    expectRgb(cp.srgb(5), {0.5, 0, 0.5}); // u = 5/8: halfway from 0.25 to 1
    EXPECT_NE(errorOf([] { TransferFunction::preset("jet"); }).find("'jet': expected viridis, cool_to_warm, grey"), std::string::npos);
    EXPECT_NE(errorOf([] { TransferFunction(TransferFunction::preset("grey"), 0, 10, true); }).find("expected lo > 0"), std::string::npos);
    EXPECT_NE(errorOf([] { TransferFunction(TransferFunction::preset("grey"), 3, 3, false); }).find("expected finite lo < hi"), std::string::npos);
    EXPECT_NE(errorOf([] { TransferFunction({{0, 0, 0, 0}, {0.5, 1, 1, 1}}, 0, 1, false); }).find("expected u from 0 to 1"), std::string::npos);
}

TEST(DataParams, StyleFileReadsWritesAndRefuses)
{
    const auto p = style::parseStyleParams(R"({"data": {"colour": {"field": "temp", "map": "cool_to_warm", "range": [1, 5],
        "scale": "log", "nan_colour": [0, 1, 0], "legend": false}, "size": {"field": "rho", "out": [1, 3]},
        "opacity": {"field": "temp", "range": [2, 4]}}})", "s.json");
    EXPECT_EQ(p.data.colour.field, "temp");
    EXPECT_EQ(p.data.colour.scale, style::DataScale::Log);
    EXPECT_FALSE(p.data.colour.legend);
    EXPECT_EQ(p.data.size.out[1], 3);
    EXPECT_EQ(p.data.fields(), (std::vector<std::string>{"temp", "rho"}));
    const auto q = style::parseStyleParams(style::toJson(p), "saved.json");
    EXPECT_EQ(style::toJson(q), style::toJson(p));
    EXPECT_EQ(style::needsOf(p).fields, p.data.fields());
    const auto bad = [](const std::string& j) { return errorOf([&] { style::parseStyleParams(j, "s.json"); }); };
    EXPECT_NE(bad(R"({"data": {"colour": {"range": [5, 1]}}})").find("s.json: data.colour.range = [5,1]: expected [lo, hi] with lo < hi"),
              std::string::npos);
    EXPECT_NE(bad(R"({"data": {"colour": {"range": [0, 1], "scale": "log"}}})").find("expected lo > 0 on a log scale"), std::string::npos);
    EXPECT_NE(bad(R"({"data": {"colour": {"map": "jet"}}})").find("data.colour.map = \"jet\": expected viridis, cool_to_warm, grey"),
              std::string::npos);
    EXPECT_NE(bad(R"({"data": {"colour": {"points": [[0, 0, 0, 0], [0.5, 1, 1, 1]]}}})").find("data.colour.points"), std::string::npos);
    EXPECT_NE(bad(R"({"data": {"opacity": {"out": [0, 2]}}})").find("data.opacity.out"), std::string::npos);
    EXPECT_NE(bad(R"({"data": {"hue": {}}})").find("unknown key data.hue"), std::string::npos);
}

namespace {

/// A paint scene of worms at rest, each with a constant "temp" track.
struct DataScene {
    std::vector<solids::Solid> worms;
    style::Scene scene;
    explicit DataScene(const std::vector<double>& temps)
    {
        for (std::size_t i = 0; i < temps.size(); ++i) {
            auto w = test::worm(i + 1, 0, 19, [i](double) { return std::array<double, 2>{8.0 + 12 * i, 20}; });
            w.tracks.emplace_back("temp", solids::fitFrames(0, std::vector<double>(20, temps[i])));
            worms.push_back(std::move(w));
        }
        scene = test::sceneOf(worms);
    }
};

style::StyleParams dataPaint()
{
    style::StyleParams p;
    p.paint.orientation = style::StrokeOrientation::Fixed;
    p.paint.importanceScale = 1;
    p.paint.sizeJitter = 0;
    p.paint.fadeFrames = 0;
    p.paint.texture = "none";
    return p;
}

const draw::Sprite* spriteOf(const draw::DrawList& d, std::uint32_t id)
{
    for (const auto& s : std::get<draw::SpriteLayer>(d.layers.at(0)).sprites)
        if (s.id == id) return &s;
    return nullptr;
}

} // namespace

TEST(DataPaint, StrokesTakeTheirColourSizeAndOpacityFromTheField)
{
    DataScene ds({10, 15, 20, 40, std::nan("")});
    auto p = dataPaint();
    p.data.colour.field = "temp";
    p.data.colour.range = {10, 20};
    p.data.colour.nanColour = {0, 1, 0};
    p.data.size.field = "temp";
    p.data.size.range = {10, 20};
    p.data.size.out = {1, 3};
    p.data.opacity.field = "temp";
    p.data.opacity.range = {10, 20};
    p.data.opacity.out = {0.5, 1};
    auto st = style::makeStyle(p, ds.scene);
    const auto d = st->frame(5);
    const TransferFunction tf(TransferFunction::preset("viridis"), 10, 20, false);
    const double L0 = 0.5 * p.paint.length;
    const struct { std::uint32_t id; double v; double size, alpha; } want[] = {
        {1, 10, 1, 0.5}, {2, 15, 2, 0.75}, {3, 20, 3, 1}, {4, 20, 3, 1}}; // 40 is clamped to 20
    for (const auto& w : want) {
        const draw::Sprite* s = spriteOf(d, w.id);
        ASSERT_TRUE(s) << w.id;
        const auto c = tf.linear(w.v);
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(s->colour[k], c[k], 1e-6) << "worm " << w.id;
        EXPECT_NEAR(std::hypot(s->ux, s->uy), L0 * w.size, 1e-4) << "worm " << w.id;
        EXPECT_NEAR(s->opacity, w.alpha, 1e-6) << "worm " << w.id;
    }
    const draw::Sprite* nan = spriteOf(d, 5);
    ASSERT_TRUE(nan);
    EXPECT_EQ(nan->colour[0], 0);
    EXPECT_EQ(nan->colour[1], 1);
    EXPECT_EQ(nan->colour[2], 0);
    // Without the data section the same worms draw their r, g, b tracks.
    const auto plain = style::makeStyle(dataPaint(), ds.scene)->frame(5);
    EXPECT_NEAR(spriteOf(plain, 1)->colour[0], 0.5, 1e-6);
    // A field the worms lack is named, with the tracks they have.
    p.data.size.field = "pressure";
    EXPECT_NE(errorOf([&] { style::makeStyle(p, ds.scene); })
                  .find("data field 'pressure': worm 1 has no track of that name (tracks: x, y, r, g, b, orientation, temp)"),
              std::string::npos);
}

// Issue 14, item 4: "the texture from other fields". data.texture scales the strength of
// paint's modulation texture by the field's place in its range, clamped to the draw list's
// [0, 1], on time planes and on cutting planes (the stroke-at-crossing path) alike.
TEST(DataPaint, TheTextureStrengthFollowsTheField)
{
    DataScene ds({10, 15, 20, 40, std::nan("")});
    auto p = dataPaint();
    p.paint.texture = "edges";
    p.paint.textureStrength = 0.4;
    p.data.texture.field = "temp";
    p.data.texture.range = {10, 20};
    ASSERT_EQ(p.data.texture.out[0], 0); // the default: a smooth stroke at the low end ...
    ASSERT_EQ(p.data.texture.out[1], 2); // ... twice the texture at the high end
    EXPECT_EQ(p.data.fields(), (std::vector<std::string>{"temp"}));
    EXPECT_EQ(style::needsOf(p).fields, (std::vector<std::string>{"temp"}));
    const struct { std::uint32_t id; double strength; } want[] = {
        {1, 0}, {2, 0.4}, {3, 0.8}, {4, 0.8}, {5, 0}}; // 40 is clamped to 20; NaN takes out[0]
    auto st = style::makeStyle(p, ds.scene);
    // a plane tilted off the time plane: each worm (at rest) is met once, at t = 5 + 0.01 (x + 0.5)
    volume::SliceGeometry tilted;
    tilted.origin = {-0.5, -0.5, 5};
    tilted.du = {1, 0, 0.01};
    tilted.dv = {0, 1, 0};
    tilted.width = 64;
    tilted.height = 48;
    draw::DrawList onPlane;
    st->frame(tilted, 5, onPlane);
    draw::DrawList onTime = st->frame(5);
    for (const draw::DrawList* d : {&onTime, &onPlane})
        for (const auto& w : want) {
            const draw::Sprite* s = spriteOf(*d, w.id);
            ASSERT_TRUE(s) << w.id;
            EXPECT_GE(s->modulate.texture, 0) << "worm " << w.id;
            EXPECT_NEAR(s->modulate.strength, w.strength, 1e-6) << "worm " << w.id;
        }
    // past 1 it is clamped; without data.texture every stroke takes paint.texture_strength
    p.paint.textureStrength = 0.8;
    EXPECT_NEAR(spriteOf(style::makeStyle(p, ds.scene)->frame(5), 3)->modulate.strength, 1.0, 1e-6);
    auto plain = p;
    plain.data.texture.field.clear();
    for (std::uint32_t id = 1; id <= 5; ++id)
        EXPECT_NEAR(spriteOf(style::makeStyle(plain, ds.scene)->frame(5), id)->modulate.strength, 0.8, 1e-6);
    // nothing to vary, or a style without strokes: refused by name
    auto none = p;
    none.paint.texture = "none";
    EXPECT_NE(errorOf([&] { style::checkDataUse(none, "look.json"); })
                  .find("look.json: data.texture.field = \"temp\": paint.texture is \"none\""),
              std::string::npos);
    EXPECT_NE(errorOf([&] { style::parseStyleParams(R"({"style": "voronoi", "data": {"texture": {"field": "rho"}}})", "v.json"); })
                  .find("v.json: data.texture.field = \"rho\": the voronoi style has no stroke texture to map"),
              std::string::npos);
    EXPECT_NE(errorOf([&] { style::parseStyleParams(R"({"data": {"texture": {"field": "rho", "out": [0, 11]}}})", "o.json"); })
                  .find("data.texture.out"),
              std::string::npos);
    // read and written with the rest of the data section
    const auto q = style::parseStyleParams(style::toJson(p), "saved.json");
    EXPECT_EQ(q.data.texture.field, "temp");
    EXPECT_EQ(style::toJson(q), style::toJson(p));
}

TEST(DataPipeline, FieldsAreSampledAlongWormsAndRangesFilledIn)
{
    // temp = x + 2y + 3z: trilinear sampling is exact on it.
    auto temp = [](double x, double y, double z) { return x + 2 * y + 3 * z; };
    volume::Cube cube = test::analyticCube(32, 24, 10, temp, "temp");
    std::vector<solids::Solid> worms = {test::worm(1, 0, 9, [](double t) { return std::array<double, 2>{5 + t, 7.5}; }),
                                        test::worm(2, 2, 8, [](double) { return std::array<double, 2>{20.25, 3}; })};
    EXPECT_EQ(pipeline::sampleDataTracks(worms, cube, {"temp"}), 2u);
    for (const auto& w : worms)
        for (double t = w.t0; t <= w.t1; t += 0.5) {
            const double x = w.track("x").at(t), y = w.track("y").at(t);
            EXPECT_NEAR(w.track("temp").at(t), temp(x, y, t), 2e-3) << "worm " << w.id << " t " << t;
        }
    EXPECT_EQ(pipeline::sampleDataTracks(worms, cube, {"temp"}), 0u); // there already
    style::DataParams dp;
    dp.colour.field = "temp";
    dp.size.field = "temp";
    dp.size.range = {3, 4}; // given: kept
    pipeline::resolveDataRanges(dp, &cube, worms);
    EXPECT_NEAR(dp.colour.range[0], 0, 1e-6);
    EXPECT_NEAR(dp.colour.range[1], 31 + 2 * 23 + 3 * 9, 1e-4);
    EXPECT_EQ(dp.size.range[0], 3);
    // a field the cube lacks: named, with the fields it has
    std::vector<solids::Solid> more = {test::worm(3, 0, 9, [](double) { return std::array<double, 2>{4, 4}; })};
    const std::string e = errorOf([&] { pipeline::sampleDataTracks(more, cube, {"pressure"}); });
    EXPECT_NE(e.find("pressure"), std::string::npos) << e;
    EXPECT_NE(e.find("temp"), std::string::npos) << e;
}

TEST(DataPipeline, LegendShowsTheMapAndItsValues)
{
    style::ColourByParams c;
    c.field = "temp";
    c.range = {100, 300};
    c.map = "grey";
    const Image img = pipeline::legendImage(c, 100, 4);
    ASSERT_EQ(img.channels, (std::vector<std::string>{"R", "G", "B", "A", "data.temp"}));
    for (int i : {0, 37, 99}) {
        const double v = 100 + 200 * (i + 0.5) / 100;
        EXPECT_NEAR(img.at(i, 3, 4), v, 1e-3);
        EXPECT_NEAR(img.at(i, 0, 0), srgbToLinear((i + 0.5) / 100), 1e-6); // grey: sRGB u
        EXPECT_EQ(img.at(i, 2, 3), 1);
    }
    c.range = {0, 0};
    EXPECT_NE(errorOf([&] { pipeline::legendImage(c); }).find("data.colour.range is unset"), std::string::npos);
}

// The whole run: a scalar volume's worms painted by a second field, through cool-to-warm.
TEST(DataRenderCli, LegendAndDataLayerBesideTheFrames)
{
    test::TempDir d;
    auto rho = [](double x, double y, double) { return std::hypot(x - 15.5, y - 11.5); };
    auto temp = [](double x, double y, double z) { return 100 + x + 2 * y + 3 * z; };
    volume::Cube cube = test::analyticCube(32, 24, 8, rho, "density");
    volume::Cube t = test::analyticCube(32, 24, 8, temp, "temp");
    volume::setGrid(cube, volume::findGrid(t, "temp"));
    volume::saveVdb(cube, d / "v.vdb");
    test::spit(d / "recipe.json", R"({"colour": "density", "field": "isodensity:density", "separation": 4})");
    test::spit(d / "style.json", R"({"paint": {"importance_scale": 1},
        "data": {"colour": {"field": "temp", "map": "cool_to_warm"}, "opacity": {"field": "density", "out": [0.5, 1]}}})");
    const auto r = test::runCubist({"render", d / "v.vdb", "--params", d / "style.json", "--recipe", d / "recipe.json",
                                    "--frames", "2:3", "--float", "--png", "-o", d / "out", "--save-params", d / "saved.json"});
    ASSERT_EQ(r.status, 0) << r.err;
    // The range in effect: the field's own (100 .. 100 + 31 + 46 + 21).
    const auto saved = style::readStyleParams(d / "saved.json");
    EXPECT_NEAR(saved.data.colour.range[0], 100, 1e-3);
    EXPECT_NEAR(saved.data.colour.range[1], 198, 1e-3);
    // The data layers: each pixel holds the fields at its voxel on the time plane.
    int w = 0, h = 0;
    const auto layer = test::readExrChannel(d / "out/paint.0003.exr", "data.temp", w, h);
    ASSERT_EQ(w, 32);
    ASSERT_EQ(h, 24);
    for (int y : {0, 11, 23})
        for (int x : {0, 17, 31}) EXPECT_NEAR(layer[std::size_t(y) * w + x], temp(x, y, 2), 1e-3) << x << "," << y;
    const auto dens = test::readExrChannel(d / "out/paint.0003.exr", "data.density", w, h);
    EXPECT_NEAR(dens[5 * 32 + 3], rho(3, 5, 2), 1e-4);
    // The legend: the value each column shows, and its colour through the map.
    const auto lv = test::readExrChannel(d / "out/paint.legend.exr", "data.temp", w, h);
    ASSERT_EQ(w, 256);
    const TransferFunction tf(TransferFunction::preset("cool_to_warm"), 100, 198, false);
    const auto lr = test::readExrChannel(d / "out/paint.legend.exr", "R", w, h);
    for (int i : {0, 128, 255}) {
        EXPECT_NEAR(lv[std::size_t(i)], 100 + 98 * (i + 0.5) / 256, 1e-3);
        EXPECT_NEAR(lr[std::size_t(i)], tf.linear(100 + 98 * (i + 0.5) / 256)[0], 1e-5);
    }
    const cv::Mat png = cv::imread(d / "out/paint.legend.png", cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(png.empty());
    EXPECT_EQ(png.cols, 256);
    const auto first = tf.srgb(100 + 98 * 0.5 / 256), last = tf.srgb(100 + 98 * 255.5 / 256);
    const auto bgr0 = png.at<cv::Vec4b>(0, 0), bgr1 = png.at<cv::Vec4b>(0, 255);
    EXPECT_NEAR(bgr0[2], first[0] * 255, 1.01);
    EXPECT_NEAR(bgr0[0], first[2] * 255, 1.01);
    EXPECT_NEAR(bgr1[2], last[0] * 255, 1.01);
    // A field the volume lacks is named, with those it has; nothing is written.
    test::spit(d / "bad.json", R"({"paint": {"importance_scale": 1}, "data": {"colour": {"field": "pressure"}}})");
    const auto b = test::runCubist({"render", d / "v.vdb", "--params", d / "bad.json", "--recipe", d / "recipe.json", "-o", d / "out2"});
    test::expectErrorLine(b, {"pressure", "density", "temp"});
    EXPECT_FALSE(fs::exists(d / "out2"));
}
