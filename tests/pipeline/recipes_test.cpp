// Recipes for solids (issue 11, item 2): one declaration per recipe reads, writes, checks and
// hashes every field; `cubist grow` and `cubist render` build the same solids from one recipe.
#include <cubist/core/error.h>
#include <cubist/core/hash.h>
#include <cubist/pipeline/recipes.h>
#include <cubist/solids/solids_file.h>
#include <cubist/volume/io.h>

#include "test_support.h"

#include <cstdio>
#include <filesystem>
#include <functional>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

using namespace cubist;
using namespace cubist::pipeline;
using nlohmann::json;
using test::runCubist;
namespace fs = std::filesystem;

namespace {

style::StyleParams styleNamed(const std::string& name)
{
    style::StyleParams p;
    EXPECT_TRUE(style::styleKindOf(name, p.style)) << name;
    return p;
}

/// Values of the same JSON type as `v` that a field might accept, other than `v` itself.
std::vector<json> otherValues(const json& v, std::mt19937& rng)
{
    std::vector<json> out;
    if (v.is_boolean()) {
        out.push_back(!v.get<bool>());
    } else if (v.is_number_integer()) {
        const long long x = v.get<long long>();
        for (long long d : {1, -1, 2, 3, -2}) out.push_back(x + d);
        out.push_back(std::uniform_int_distribution<long long>(1, 16)(rng));
    } else if (v.is_number()) {
        const double x = v.get<double>();
        std::uniform_real_distribution<double> u01(0.0, 1.0), u(0.5, 20.0);
        for (double c : {u01(rng), u(rng), x * 1.5, x + 0.25, x / 2, x - 0.25, 1.0, 0.3, 7.0}) out.push_back(c);
    } else if (v.is_string()) {
        for (const char* c : {"rk4", "euler", "rk2", "constant:1.5,-0.5", "flow", "some_vec3", "gradient:some_float"}) out.push_back(c);
    }
    std::vector<json> different;
    for (const auto& o : out)
        if (o != v) different.push_back(o);
    return different;
}

/// Every field of a recipe walked through its declaration (fieldsOf): for each, a recipe that
/// differs in that field alone, read back through fromJson.
template <class R>
void forEachFieldChanged(const R& base, const std::function<R(const std::string&, const std::string&)>& read,
                         const std::function<void(const std::string& key, const R&)>& check)
{
    std::mt19937 rng(7);
    const json j = json::parse(toJson(base));
    const auto fields = fieldsOf(base);
    ASSERT_EQ(fields.size(), j.size()) << "every written key is declared once";
    for (const auto& f : fields) {
        ASSERT_TRUE(j.contains(f.key)) << f.key;
        bool changed = false;
        for (const auto& v : otherValues(j[f.key], rng)) {
            json k = j;
            k[f.key] = v;
            R r;
            try {
                r = read(k.dump(), "test");
            } catch (const ValueError&) {
                continue; // outside the field's range: try another
            }
            check(f.key, r);
            changed = true;
            break;
        }
        EXPECT_TRUE(changed) << f.key << ": no other valid value found to walk it";
    }
}

/// A random valid recipe: each field, with probability 1/2, set to a random accepted value.
template <class R>
R randomRecipe(const std::function<R(const std::string&, const std::string&)>& read, std::mt19937& rng)
{
    json j = json::parse(toJson(R{}));
    for (const auto& f : fieldsOf(R{})) {
        if (rng() % 2) continue;
        for (const auto& v : otherValues(j[f.key], rng)) {
            json k = j;
            k[f.key] = v;
            try {
                read(k.dump(), "random");
            } catch (const ValueError&) {
                continue;
            }
            j = k;
            break;
        }
    }
    return read(j.dump(), "random");
}

/// The solids themselves (not the metadata) compared exactly.
void expectSameSolids(const std::vector<solids::Solid>& a, const std::vector<solids::Solid>& b)
{
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].kind, b[i].kind);
        EXPECT_EQ(a[i].id, b[i].id);
        EXPECT_EQ(a[i].t0, b[i].t0);
        EXPECT_EQ(a[i].t1, b[i].t1);
        ASSERT_EQ(a[i].tracks.size(), b[i].tracks.size()) << "solid " << i;
        for (std::size_t k = 0; k < a[i].tracks.size(); ++k) {
            const auto& [na, ta] = a[i].tracks[k];
            const auto& [nb, tb] = b[i].tracks[k];
            EXPECT_EQ(na, nb);
            EXPECT_EQ(ta.layout.t0(), tb.layout.t0());
            EXPECT_EQ(ta.layout.t1(), tb.layout.t1());
            EXPECT_EQ(ta.control, tb.control) << "solid " << i << " track " << na;
            EXPECT_EQ(ta.lo, tb.lo);
            EXPECT_EQ(ta.hi, tb.hi);
        }
    }
}

std::string hex(std::uint64_t v)
{
    char s[20];
    std::snprintf(s, sizeof s, "%016llx", static_cast<unsigned long long>(v));
    return s;
}

} // namespace

TEST(Recipes, DefaultsOfEveryStyleRoundTripThroughJson)
{
    EXPECT_EQ(wormRecipeFromJson(toJson(WormRecipe{}), "t"), WormRecipe{});
    EXPECT_EQ(kdTreeRecipeFromJson(toJson(KdTreeRecipe{}), "t"), KdTreeRecipe{});
    EXPECT_EQ(shardRecipeFromJson(toJson(ShardRecipe{}), "t"), ShardRecipe{});
    EXPECT_EQ(wormRecipeFromJson("{}", "t"), WormRecipe{}); // missing keys keep their defaults
    for (const auto& name : style::styleNames()) {
        const auto s = defaultRecipe(styleNamed(name));
        EXPECT_EQ(wormRecipeFromJson(toJson(s.worms), name), s.worms) << name;
        EXPECT_EQ(kdTreeRecipeFromJson(toJson(s.kdTree), name), s.kdTree) << name;
        EXPECT_NO_THROW(validate(s.worms)) << name;
        EXPECT_NO_THROW(validate(s.kdTree)) << name;
    }
}

TEST(Recipes, DefaultRecipesKeepTodaysRenderDefaults)
{
    const auto paint = defaultRecipe(styleNamed("paint"));
    EXPECT_EQ(paint.kind, StyleRecipe::Kind::Worms);
    EXPECT_EQ(paint.worms.separation, 6);
    EXPECT_TRUE(paint.worms.density);
    EXPECT_EQ(paint.worms.minSeparation, 3);
    EXPECT_TRUE(paint.worms.orientation);
    auto flat = styleNamed("paint");
    flat.paint.importanceScale = 1;
    flat.paint.orientation = style::StrokeOrientation::Motion;
    EXPECT_FALSE(defaultRecipe(flat).worms.density);
    EXPECT_FALSE(defaultRecipe(flat).worms.orientation);
    const auto voronoi = defaultRecipe(styleNamed("voronoi"));
    EXPECT_EQ(voronoi.kind, StyleRecipe::Kind::Worms);
    EXPECT_EQ(voronoi.worms.separation, 14);
    EXPECT_FALSE(voronoi.worms.density);
    EXPECT_FALSE(voronoi.worms.orientation);
    auto tiles = styleNamed("tiles");
    tiles.tiles.depth = 3.2;
    tiles.tiles.depthKeys = {{0, 2}, {10, 4.5}};
    EXPECT_EQ(defaultRecipe(tiles).kind, StyleRecipe::Kind::KdTree);
    EXPECT_EQ(defaultRecipe(tiles).kdTree.depth, 5); // the deepest, rounded up
    EXPECT_EQ(defaultRecipe(styleNamed("shards")).kind, StyleRecipe::Kind::Shards);
    EXPECT_EQ(defaultRecipe(styleNamed("mosaic")).kind, StyleRecipe::Kind::None);
    EXPECT_EQ(defaultRecipe(styleNamed("slice")).kind, StyleRecipe::Kind::None);
    // cubist grow's own defaults: the recipe's
    EXPECT_EQ(WormRecipe{}.separation, 8);
    EXPECT_EQ(KdTreeRecipe{}.depth, 6);
}

TEST(Recipes, RandomValidRecipesRoundTripThroughJson)
{
    std::mt19937 rng(11);
    for (int i = 0; i < 200; ++i) {
        const auto w = randomRecipe<WormRecipe>(wormRecipeFromJson, rng);
        EXPECT_EQ(wormRecipeFromJson(toJson(w), "t"), w) << toJson(w);
        EXPECT_EQ(hash(wormRecipeFromJson(toJson(w), "t")), hash(w));
        EXPECT_NO_THROW(validate(w)) << toJson(w);
        const auto k = randomRecipe<KdTreeRecipe>(kdTreeRecipeFromJson, rng);
        EXPECT_EQ(kdTreeRecipeFromJson(toJson(k), "t"), k) << toJson(k);
        EXPECT_NO_THROW(validate(k)) << toJson(k);
        const auto s = randomRecipe<ShardRecipe>(shardRecipeFromJson, rng);
        EXPECT_EQ(shardRecipeFromJson(toJson(s), "t"), s) << toJson(s);
    }
    // values that do not print short survive too (the text holds every bit)
    WormRecipe w;
    w.separation = 6.1234567890123457;
    w.testRatio = 1.0 / 3.0;
    EXPECT_EQ(wormRecipeFromJson(toJson(w), "t").separation, w.separation);
    EXPECT_EQ(wormRecipeFromJson(toJson(w), "t").testRatio, w.testRatio);
}

TEST(Recipes, BadValuesAndUnknownKeysNameTheKey)
{
    auto expectNamed = [](const std::function<void()>& f, const std::vector<std::string>& words) {
        try {
            f();
            ADD_FAILURE() << "no error; expected one naming " << words.front();
        } catch (const ValueError& e) {
            for (const auto& w : words) EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what();
        }
    };
    for (const auto& f : fieldsOf(WormRecipe{})) {
        for (const json& bad : {json("x"), json(1e300), json(-1e300), json::array(), json(nullptr)}) {
            const auto current = json::parse(toJson(WormRecipe{}))[f.key];
            if (bad.type() == current.type() && bad.is_string()) continue; // a string field may take "x"
            expectNamed([&] { wormRecipeFromJson(json{{f.key, bad}}.dump(), "r.json"); }, {"r.json", f.key});
        }
    }
    for (const auto& f : fieldsOf(KdTreeRecipe{}))
        expectNamed([&] { kdTreeRecipeFromJson(json{{f.key, "x"}}.dump(), "k.json"); }, {"k.json", f.key});
    expectNamed([] { wormRecipeFromJson(R"({"separation": 0.1})", "r.json"); }, {"separation = 0.1", "[0.5, "});
    expectNamed([] { wormRecipeFromJson(R"({"integrator": "rk3"})", "r.json"); }, {"integrator", "rk4"});
    expectNamed([] { wormRecipeFromJson(R"({"field": "constant:1"})", "r.json"); }, {"field", "constant:dx,dy"});
    expectNamed([] { kdTreeRecipeFromJson(R"({"balance": 0.5})", "k.json"); }, {"balance = 0.5", "[0, 0.5)"});
    expectNamed([] { kdTreeRecipeFromJson(R"({"depth": 2.5})", "k.json"); }, {"depth = 2.5", "integer"});
    expectNamed([] { wormRecipeFromJson(R"({"sepration": 6})", "r.json"); }, {"unknown key sepration", "separation"});
    expectNamed([] { wormRecipeFromJson("[1]", "r.json"); }, {"r.json", "object"});
    expectNamed([] { wormRecipeFromJson("{", "r.json"); }, {"r.json"});
    // the library's own checks name the option, not a flag
    WormRecipe w;
    w.separation = 0;
    expectNamed([&] { validate(w); }, {"GrowOptions::separation 0 is outside [0.5, "});
    w = WormRecipe{};
    w.step = 2;
    expectNamed([&] { validate(w); }, {"GrowOptions::step 2 is outside [0.01, 1]"});
    w = WormRecipe{};
    w.testRatio = 0;
    expectNamed([&] { validate(w); }, {"GrowOptions::testRatio"});
    KdTreeRecipe k;
    k.depth = 17;
    expectNamed([&] { validate(k); }, {"KdTreeOptions::depth 17"});
    // every field names an option
    for (const auto& f : fieldsOf(WormRecipe{})) EXPECT_FALSE(f.option.empty()) << f.key;
    for (const auto& f : fieldsOf(KdTreeRecipe{})) EXPECT_FALSE(f.option.empty()) << f.key;
}

class RecipesOnACube : public ::testing::Test {
protected:
    static void SetUpTestSuite()
    {
        dir = new test::TempDir;
        const auto r = runCubist({"ingest", test::sourcePath("data-samples/box_320x240_150f.mp4"), "--frames", "0:11",
                                  "--scale", "0.5", "-o", *dir / "box.vdb"});
        ASSERT_EQ(r.status, 0) << r.err;
    }
    static void TearDownTestSuite()
    {
        delete dir;
        dir = nullptr;
    }
    static test::TempDir* dir;
};
test::TempDir* RecipesOnACube::dir = nullptr;

TEST_F(RecipesOnACube, ChangingAnyFieldChangesTheCacheKey)
{
    const std::string input = *dir / "box.vdb";
    const volume::Cube cube = volume::loadCube(input);
    for (const auto& base : {WormRecipe{}, defaultRecipe(styleNamed("paint")).worms}) {
        const std::string key = cacheKey(base, cube, input);
        std::set<std::string> keys{key};
        forEachFieldChanged<WormRecipe>(base, wormRecipeFromJson, [&](const std::string& field, const WormRecipe& r) {
            EXPECT_NE(r, base) << field;
            EXPECT_NE(hash(r), hash(base)) << field;
            EXPECT_NE(cacheKey(r, cube, input), key) << field;
            keys.insert(cacheKey(r, cube, input));
        });
        EXPECT_EQ(keys.size(), fieldsOf(base).size() + 1) << "one key per field changed";
    }
    const KdTreeRecipe kd;
    forEachFieldChanged<KdTreeRecipe>(kd, kdTreeRecipeFromJson, [&](const std::string& field, const KdTreeRecipe& r) {
        EXPECT_NE(hash(r), hash(kd)) << field;
        EXPECT_NE(cacheKey(r, cube, input), cacheKey(kd, cube, input)) << field;
    });
    const ShardRecipe sh;
    forEachFieldChanged<ShardRecipe>(sh, shardRecipeFromJson, [&](const std::string& field, const ShardRecipe& r) {
        EXPECT_NE(hash(r), hash(sh)) << field;
    });
    // the fields made from are in the key: another input, another key
    fs::copy_file(input, *dir / "copy.vdb", fs::copy_options::overwrite_existing);
    EXPECT_NE(cacheKey(WormRecipe{}, cube, *dir / "copy.vdb"), cacheKey(WormRecipe{}, cube, input));
}

TEST_F(RecipesOnACube, OneRecipeGivesIdenticalWormsThroughGrowAndRender)
{
    const std::string input = *dir / "box.vdb";
    for (const std::string style : {"paint", "voronoi"}) {
        const WormRecipe recipe = defaultRecipe(styleNamed(style)).worms;
        test::spit(*dir / (style + "-recipe.json"), toJson(recipe));
        auto r = runCubist({"grow", input, "--recipe", *dir / (style + "-recipe.json"), "-o", *dir / (style + "-grown.cbs")});
        ASSERT_EQ(r.status, 0) << r.err;
        r = runCubist({"render", "--style", style, input, "--frames", "3:3", "-o", *dir / (style + "-out")});
        ASSERT_EQ(r.status, 0) << r.err;
        // render cached its worms under the recipe's key
        const volume::Cube cube = volume::loadCube(input);
        const std::string cached = *dir / ("box.vdb.cubist-cache/worms-" + hex(fnv1a64(cacheKey(recipe, cube, input))) + ".cbs");
        ASSERT_TRUE(fs::exists(cached)) << cached;
        const auto grown = solids::readSolids(*dir / (style + "-grown.cbs"));
        const auto rendered = solids::readSolids(cached);
        ASSERT_GT(grown.solids.size(), 10u) << style;
        expectSameSolids(grown.solids, rendered.solids);
        // both record the recipe they were made from
        EXPECT_EQ(json::parse(grown.metadata)["recipe"], json::parse(toJson(recipe))) << style;
        EXPECT_EQ(json::parse(rendered.metadata)["recipe"], json::parse(toJson(recipe))) << style;
        EXPECT_EQ(wormRecipeFromJson(json::parse(grown.metadata)["recipe"].dump(), "metadata"), recipe);
    }
    // a flag overrides the recipe file, and the file's values are what was used
    auto r = runCubist({"grow", input, "--recipe", *dir / "paint-recipe.json", "--separation", "9", "-o", *dir / "o.cbs"});
    ASSERT_EQ(r.status, 0) << r.err;
    const auto meta = json::parse(solids::readSolids(*dir / "o.cbs").metadata)["recipe"];
    EXPECT_EQ(meta["separation"], 9);
    EXPECT_EQ(meta["density"], true);
    EXPECT_EQ(meta["orientation"], true);
    // a bad recipe file is refused naming the file and the key; a bad flag names the flag
    test::spit(*dir / "bad.json", R"({"test_ratio": 2})");
    r = runCubist({"grow", input, "--recipe", *dir / "bad.json", "-o", *dir / "b.cbs"});
    test::expectErrorLine(r, {"bad.json", "test_ratio = 2", "(0, 1]"});
    r = runCubist({"grow", input, "--spacing", "0", "-o", *dir / "b.cbs"});
    test::expectErrorLine(r, {"--spacing 0 is outside (0, "});
    r = runCubist({"grow", input, "--kind", "kdtree", "--depth", "20", "-o", *dir / "b.cbs"});
    test::expectErrorLine(r, {"--depth 20 is outside [1, 16]"});
    r = runCubist({"render", "--style", "voronoi", input, "--separation", "-1", "--frames", "3:3", "-o", *dir / "b"});
    test::expectErrorLine(r, {"--separation -1 is outside [0.5, "});
    EXPECT_FALSE(fs::exists(*dir / "b.cbs"));
}

TEST_F(RecipesOnACube, OneRecipeGivesIdenticalKdTreesThroughGrowAndRender)
{
    const std::string input = *dir / "box.vdb";
    const KdTreeRecipe recipe = defaultRecipe(styleNamed("tiles")).kdTree;
    test::spit(*dir / "kd-recipe.json", toJson(recipe));
    auto r = runCubist({"grow", input, "--kind", "kdtree", "--recipe", *dir / "kd-recipe.json", "-o", *dir / "kd.cbs"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"render", "--style", "tiles", input, "--frames", "3:3", "-o", *dir / "tiles-out"});
    ASSERT_EQ(r.status, 0) << r.err;
    const volume::Cube cube = volume::loadCube(input);
    const std::string cached = *dir / ("box.vdb.cubist-cache/kdtree-" + hex(fnv1a64(cacheKey(recipe, cube, input))) + ".cbs");
    ASSERT_TRUE(fs::exists(cached)) << cached;
    const auto grown = solids::readSolids(*dir / "kd.cbs");
    ASSERT_GT(grown.solids.size(), 60u);
    expectSameSolids(grown.solids, solids::readSolids(cached).solids);
    EXPECT_EQ(json::parse(grown.metadata)["recipe"], json::parse(toJson(recipe)));
}

TEST_F(RecipesOnACube, RenderReadsTheRecipeFileGrowReads)
{
    const std::string input = *dir / "box.vdb";
    const volume::Cube cube = volume::loadCube(input);
    auto cachedWorms = [&](const WormRecipe& r) {
        return *dir / ("box.vdb.cubist-cache/worms-" + hex(fnv1a64(cacheKey(r, cube, input))) + ".cbs");
    };
    // voronoi: the file's keys over the style's default recipe; grow reads the same file over
    // its own defaults, and the two agree wherever the file speaks
    test::spit(*dir / "v.json", R"({"separation": 10, "step": 0.5, "integrator": "rk4", "spacing": 3, "test_ratio": 0.6})");
    WormRecipe want = defaultRecipe(styleNamed("voronoi")).worms;
    want.separation = 10;
    want.step = 0.5;
    want.integrator = "rk4";
    want.spacing = 3;
    want.testRatio = 0.6;
    auto r = runCubist({"grow", input, "--recipe", *dir / "v.json", "-o", *dir / "v.cbs"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"render", "--style", "voronoi", input, "--recipe", *dir / "v.json", "--frames", "3:3", "-o", *dir / "v-out"});
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_TRUE(fs::exists(cachedWorms(want))) << "render did not grow the file's recipe";
    const auto grown = solids::readSolids(*dir / "v.cbs");
    const auto rendered = solids::readSolids(cachedWorms(want));
    ASSERT_GT(grown.solids.size(), 10u);
    EXPECT_EQ(json::parse(grown.metadata)["recipe"], json::parse(toJson(want)));
    EXPECT_EQ(json::parse(rendered.metadata)["recipe"], json::parse(toJson(want)));
    expectSameSolids(grown.solids, rendered.solids);

    // paint: the same for a file that sets what paint's default and grow's differ in
    test::spit(*dir / "p.json", R"({"separation": 7, "min_separation": 4, "density": true, "orientation": true, "spacing": 5})");
    WormRecipe paint = defaultRecipe(styleNamed("paint")).worms;
    paint.separation = 7;
    paint.minSeparation = 4;
    paint.spacing = 5;
    ASSERT_TRUE(paint.density && paint.orientation);
    r = runCubist({"grow", input, "--recipe", *dir / "p.json", "-o", *dir / "p.cbs"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"render", "--style", "paint", input, "--recipe", *dir / "p.json", "--frames", "3:3", "-o", *dir / "p-out"});
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_TRUE(fs::exists(cachedWorms(paint)));
    const auto grownPaint = solids::readSolids(*dir / "p.cbs");
    EXPECT_EQ(json::parse(grownPaint.metadata)["recipe"], json::parse(toJson(paint)));
    expectSameSolids(grownPaint.solids, solids::readSolids(cachedWorms(paint)).solids);
    // a key the file leaves out keeps the style's default (paint: density and orientation on)
    test::spit(*dir / "p5.json", R"({"spacing": 5})");
    WormRecipe paint5 = defaultRecipe(styleNamed("paint")).worms;
    paint5.spacing = 5;
    r = runCubist({"render", "--style", "paint", input, "--recipe", *dir / "p5.json", "--frames", "3:3", "-o", *dir / "p5-out"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(cachedWorms(paint5)));
    // a flag overrides the file
    r = runCubist({"render", "--style", "paint", input, "--recipe", *dir / "p.json", "--separation", "9", "--frames",
                   "3:3", "-o", *dir / "p9-out"});
    ASSERT_EQ(r.status, 0) << r.err;
    WormRecipe paint9 = paint;
    paint9.separation = 9;
    EXPECT_TRUE(fs::exists(cachedWorms(paint9)));

    // tiles: a kd-tree recipe
    test::spit(*dir / "k.json", R"({"depth": 7, "balance": 0.2})");
    KdTreeRecipe kd = defaultRecipe(styleNamed("tiles")).kdTree;
    kd.depth = 7;
    kd.balance = 0.2;
    r = runCubist({"grow", input, "--kind", "kdtree", "--recipe", *dir / "k.json", "-o", *dir / "k.cbs"});
    ASSERT_EQ(r.status, 0) << r.err;
    r = runCubist({"render", "--style", "tiles", input, "--recipe", *dir / "k.json", "--frames", "3:3", "-o", *dir / "k-out"});
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string cachedKd = *dir / ("box.vdb.cubist-cache/kdtree-" + hex(fnv1a64(cacheKey(kd, cube, input))) + ".cbs");
    ASSERT_TRUE(fs::exists(cachedKd)) << cachedKd;
    const auto grownKd = solids::readSolids(*dir / "k.cbs");
    EXPECT_EQ(json::parse(grownKd.metadata)["recipe"], json::parse(toJson(kd)));
    expectSameSolids(grownKd.solids, solids::readSolids(cachedKd).solids);
}

TEST_F(RecipesOnACube, RenderRefusesABadRecipeFileInOneLine)
{
    const std::string input = *dir / "box.vdb";
    const std::string out = *dir / "bad-out";
    auto render = [&](const std::string& style, const std::string& json, std::vector<std::string> more = {}) {
        test::spit(*dir / "bad-recipe.json", json);
        std::vector<std::string> args = {"render", "--style", style, input, "--recipe", *dir / "bad-recipe.json",
                                         "--frames", "3:3", "-o", out};
        args.insert(args.end(), more.begin(), more.end());
        return runCubist(args);
    };
    test::expectErrorLine(render("voronoi", R"({"separaton": 10})"), {"bad-recipe.json", "unknown key separaton"});
    test::expectErrorLine(render("paint", R"({"test_ratio": 2})"), {"bad-recipe.json", "test_ratio = 2", "(0, 1]"});
    test::expectErrorLine(render("voronoi", R"({"depth": 7})"), {"bad-recipe.json", "unknown key depth"}); // a kd-tree key
    test::expectErrorLine(render("tiles", R"({"separation": 7})"), {"bad-recipe.json", "unknown key separation"});
    test::expectErrorLine(render("tiles", R"({"depth": 0})"), {"bad-recipe.json", "depth = 0", "[1, 16]"});
    test::expectErrorLine(render("voronoi", R"([1, 2])"), {"bad-recipe.json", "a JSON object"});
    test::expectErrorLine(render("voronoi", R"({"separation": )"), {"bad-recipe.json", "not valid JSON"});
    for (const std::string style : {"slice", "mosaic", "shards"})
        test::expectErrorLine(render(style, R"({"spacing": 3})"),
                              {"--recipe", "bad-recipe.json", "the " + style + " style makes no solids from a recipe"});
    ASSERT_EQ(runCubist({"grow", input, "-o", *dir / "w.cbs"}).status, 0);
    test::expectErrorLine(render("voronoi", R"({"spacing": 3})", {"--solids", *dir / "w.cbs"}), {"--recipe", "with --solids"});
    test::expectErrorLine(runCubist({"render", "--style", "voronoi", input, "--recipe", *dir / "none.json", "-o", out}),
                          {"none.json"});
    EXPECT_FALSE(fs::exists(out));
}
