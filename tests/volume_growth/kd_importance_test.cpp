// Importance and the summed-area table of any float field (issue 14, item 3): a scalar's
// importance (analysis::scalarImportance) is its gradient magnitude, smoothed as the colour's
// is; kd-tree cuts built from it (KdTreeRecipe importance "gradient:NAME") balance that
// field's gradient on a volume without colour, and tiles render such a volume by data.colour.
#include <cubist/analysis/cache.h>
#include <cubist/analysis/sat.h>
#include <cubist/analysis/scalar_importance.h>
#include <cubist/core/error.h>
#include <cubist/pipeline/recipes.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include "cube_fixtures.h"
#include "test_support.h"

#include <cmath>
#include <filesystem>
#include <gtest/gtest.h>
#include <set>

using namespace cubist;
namespace fs = std::filesystem;

TEST(ScalarImportance, ALinearFieldGivesItsGradientAndAConstantNone)
{
    const int W = 48, H = 40, D = 24;
    const volume::Cube ramp = test::analyticCube(W, H, D, [](double x, double y, double t) { return 2 * x + 3 * y + 0.5 * t; }, "rho");
    const auto imp = analysis::scalarImportance(ramp, "rho");
    ASSERT_EQ(imp.size(), std::size_t(W) * H * D);
    const double want = std::sqrt(4 + 9 + 0.25);
    double worst = 0;
    for (int t = 4; t < D - 4; ++t) // beyond the blurs' reach of the faces
        for (int y = 16; y < H - 16; ++y)
            for (int x = 16; x < W - 16; ++x) worst = std::max(worst, std::abs(imp[(std::size_t(t) * H + y) * W + x] - want));
    EXPECT_LT(worst, 1e-4 * want);
    const volume::Cube flat = test::analyticCube(16, 12, 6, [](double, double, double) { return 7.25; }, "rho");
    for (float v : analysis::scalarImportance(flat, "rho")) ASSERT_EQ(v, 0.0f);
    // a field the cube lacks is named, with those it has
    try {
        analysis::scalarImportance(flat, "temp");
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("temp"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("rho"), std::string::npos) << e.what();
    }
}

TEST(ScalarImportance, AnalyzeComputesAndCachesAFloatFieldsImportance)
{
    // ensureFields (what `cubist analyze --fields importance` runs) on a volume with one
    // float field: the "importance" grid is scalarImportance's frames, and a second run reads
    // it from the cache (the field named before the grid made a second one); orientation of
    // a float field is refused, naming it.
    const int W = 40, H = 32, D = 10;
    const volume::Cube made = test::analyticCube(W, H, D, [](double x, double y, double t) { return std::sin(0.3 * x) * y + t; }, "rho");
    test::TempDir dir;
    const std::string input = dir / "rho.vdb";
    volume::saveVdb(made, input);
    analysis::AnalysisRequest r;
    r.importance = true;
    volume::Cube cube = volume::loadCube(input);
    const auto first = analysis::ensureFields(cube, input, r);
    ASSERT_EQ(first.computed, std::vector<std::string>{"importance"});
    const auto want = analysis::scalarImportance(made, "rho");
    std::vector<float> got;
    ASSERT_EQ(volume::readFrames(cube, analysis::kImportanceField, 0, D, got), 1);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < want.size(); ++i) ASSERT_EQ(got[i], want[i]) << i;
    volume::Cube again = volume::loadCube(input);
    const auto second = analysis::ensureFields(again, input, r);
    EXPECT_EQ(second.reused, std::vector<std::string>{"importance"});
    EXPECT_TRUE(second.computed.empty());
    analysis::AnalysisRequest o;
    o.orientation = true;
    volume::Cube third = volume::loadCube(input);
    const std::string e = test::errorOf([&] { analysis::ensureFields(third, "", o); });
    EXPECT_NE(e.find("'rho' is not a colour"), std::string::npos) << e;
}

TEST(KdImportance, CutsBalanceTheGradientOfANamedField)
{
    // rho steps at x = 12 (its gradient lies about there), density "fog" is smooth elsewhere:
    // the root cut balances rho's gradient, so it sits at the step, not at the frame's middle.
    const int W = 64, H = 32, D = 12;
    volume::Cube cube = test::analyticCube(W, H, D, [](double x, double, double) { return std::tanh((x - 12) / 1.5); }, "rho");
    volume::Cube fog = test::analyticCube(W, H, D, [](double x, double y, double) { return 0.01 * x * y; }, "fog");
    volume::setGrid(cube, volume::findGrid(fog, "fog"));
    pipeline::KdTreeRecipe r;
    r.depth = 2;
    r.importance = "gradient:rho";
    const auto cells = pipeline::buildKdTree(cube, "", r);
    ASSERT_EQ(cells.size(), 6u); // depths 1 and 2
    const auto imp = analysis::scalarImportance(cube, "rho");
    const auto sat = analysis::SummedAreaTable::build(W, H, D, [&](int t, float* out) {
        std::copy(imp.begin() + std::ptrdiff_t(std::size_t(W) * H * t), imp.begin() + std::ptrdiff_t(std::size_t(W) * H * (t + 1)), out);
    });
    for (int t : {0, 5, 11}) {
        const double cut = cells[0].track("x1").at(t); // cell 2: the left half
        EXPECT_NEAR(cut, 12, 0.75) << "t " << t;
        // the importance splits evenly at the cut (rho is steady in t: any slab splits alike)
        const double left = sat.boxSum(0, 0, 0, cut, H, D), right = sat.boxSum(cut, 0, 0, W, H, D);
        EXPECT_NEAR(left / (left + right), 0.5, 0.05) << "t " << t;
        EXPECT_FALSE(cells[0].hasTrack("r")) << "a cube without colour gives no colour tracks";
    }
    // the same recipe by the colour's importance refuses a cube without colour; a bad value is named
    EXPECT_THROW(pipeline::buildKdTree(cube, "", pipeline::KdTreeRecipe{}), Error);
    try {
        pipeline::kdTreeRecipeFromJson(R"({"importance": "gradient:"})", "k.json");
        ADD_FAILURE() << "no error";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("k.json: importance"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("expected colour or gradient:NAME"), std::string::npos) << e.what();
    }
    // the solids' cache key names the field
    pipeline::KdTreeRecipe byFog = r;
    byFog.importance = "gradient:fog";
    EXPECT_NE(pipeline::cacheKey(r, cube, ""), pipeline::cacheKey(byFog, cube, ""));
}

TEST(KdImportanceCli, TilesRenderAScalarVolumeByItsGradientAndAFieldsColour)
{
    test::TempDir d;
    volume::Cube cube = test::analyticCube(40, 30, 8, [](double x, double y, double) { return std::hypot(x - 20, y - 15); }, "rho");
    volume::saveVdb(cube, d / "v.vdb");
    test::spit(d / "kd.json", R"({"importance": "gradient:rho", "depth": 3})");
    test::spit(d / "tiles.json", R"({"style": "tiles", "tiles": {"depth": 3}, "data": {"colour": {"field": "rho"}}})");
    auto r = test::runCubist({"render", d / "v.vdb", "--params", d / "tiles.json", "--recipe", d / "kd.json", "--frames", "0:1",
                              "--float", "--layers", "id", "-o", d / "out"});
    ASSERT_EQ(r.status, 0) << r.err;
    int w = 0, h = 0;
    const auto id = test::readExrChannel(d / "out/tiles.0001.exr", "id", w, h);
    ASSERT_EQ(w, 40);
    std::set<float> tiles(id.begin(), id.end());
    tiles.erase(0.0f); // dividing lines
    EXPECT_EQ(tiles.size(), 8u) << "depth 3: eight tiles";
    // without the gradient recipe the style says what a scalar volume needs
    r = test::runCubist({"render", d / "v.vdb", "--params", d / "tiles.json", "-o", d / "out2"});
    test::expectErrorLine(r, {"v.vdb", "colour", "gradient:FIELD", "data.colour.field"});
}

TEST(ScalarDensity, WormsCrowdWhereTheColourFieldsImportanceIsHigh)
{
    // rho steps at x = 12; worms coloured by rho with importance-driven density gather there
    const int W = 64, H = 32, D = 6;
    volume::Cube cube = test::analyticCube(W, H, D, [](double x, double, double) { return std::tanh((x - 12) / 1.5); }, "rho");
    pipeline::WormRecipe r;
    r.field = "constant:0,0";
    r.colour = "rho";
    r.separation = 8;
    r.minSeparation = 2;
    const auto countNear = [](const std::vector<solids::Solid>& worms, double x0, double x1) {
        int n = 0;
        for (const auto& w : worms) {
            const double x = w.track("x").at(w.t0);
            n += x >= x0 && x < x1;
        }
        return n;
    };
    const auto even = pipeline::buildWorms(cube, "", r);
    r.density = true;
    pipeline::BuildReport rep;
    const auto dense = pipeline::buildWorms(cube, "", r, {}, &rep);
    EXPECT_TRUE(cube.hasField("importance.rho")) << "the seeding importance, kept on the cube";
    for (const auto& n : rep.notes) EXPECT_EQ(n.find("spaced evenly"), std::string::npos) << n;
    const int nearEven = countNear(even, 8, 16), nearDense = countNear(dense, 8, 16), farDense = countNear(dense, 40, 48);
    EXPECT_GT(nearDense, 2 * nearEven) << nearDense << " worms by the step with density, " << nearEven << " without";
    EXPECT_GT(nearDense, 2 * farDense) << nearDense << " by the step, " << farDense << " as far off";
    for (const auto& w : dense) EXPECT_TRUE(w.hasTrack("importance")) << "value worms' importance track";
}
