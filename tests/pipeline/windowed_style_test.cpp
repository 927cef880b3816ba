// Issue 15, item 4: paint drawn from a solids file a window of frames at a time
// (pipeline::WindowedStyle) against paint drawn from every solid: the same draw lists, frame
// for frame, on time planes and cutting planes, holding only the solids alive near the frames.
#include <cubist/core/error.h>
#include <cubist/pipeline/scene_builder.h>
#include <cubist/pipeline/windowed_style.h>
#include <cubist/solids/bspline.h>
#include <cubist/solids/solids_file.h>
#include <cubist/style/styles.h>

#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>
#include <variant>

using namespace cubist;
using namespace cubist::pipeline;

namespace {

constexpr int kW = 64, kH = 48, kD = 240;

/// Worms of random lives over kD frames (a few alive for all of it), in id order as grow
/// writes them, with orientation and importance tracks.
solids::SolidsFile worms(int count)
{
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    solids::SolidsFile f;
    f.metadata = "{\"kind\": \"worms\"}";
    for (int k = 0; k < count; ++k) {
        solids::Solid s;
        s.kind = solids::SolidKind::Worm;
        s.id = std::uint64_t(k);
        const bool forever = k % 97 == 0;
        const int t0 = forever ? 0 : int(u(rng) * (kD - 8));
        const int n = forever ? kD : std::min(kD - t0, 4 + int(u(rng) * u(rng) * 60));
        std::vector<double> x(n), y(n), r(n), g(n), b(n), o(n), im(n);
        const double x0 = u(rng) * kW, y0 = u(rng) * kH, vx = u(rng) - 0.5, vy = u(rng) - 0.5;
        for (int i = 0; i < n; ++i) {
            x[i] = x0 + vx * i;
            y[i] = y0 + vy * i;
            r[i] = u(rng), g[i] = 0.5, b[i] = double(i) / n;
            o[i] = 0.1 * i;
            im[i] = u(rng);
        }
        s.t0 = t0;
        s.t1 = t0 + n - 1;
        for (const auto& [name, v] : {std::pair<const char*, std::vector<double>*>{"x", &x}, {"y", &y}, {"r", &r}, {"g", &g},
                                      {"b", &b}, {"orientation", &o}, {"importance", &im}})
            s.tracks.emplace_back(name, solids::fitFrames(t0, *v));
        f.solids.push_back(std::move(s));
    }
    return f;
}

style::Scene baseScene()
{
    style::Scene s;
    s.width = kW;
    s.height = kH;
    s.depth = kD;
    s.fps = 24;
    return s;
}

void expectSameList(const draw::DrawList& a, const draw::DrawList& b, const std::string& where)
{
    ASSERT_EQ(a.width, b.width) << where;
    ASSERT_EQ(a.height, b.height) << where;
    ASSERT_EQ(a.textures.size(), b.textures.size()) << where;
    ASSERT_EQ(a.layers.size(), b.layers.size()) << where;
    for (std::size_t l = 0; l < a.layers.size(); ++l) {
        ASSERT_TRUE(std::holds_alternative<draw::SpriteLayer>(a.layers[l])) << where;
        const auto& sa = std::get<draw::SpriteLayer>(a.layers[l]).sprites;
        const auto& sb = std::get<draw::SpriteLayer>(b.layers[l]).sprites;
        ASSERT_EQ(sa.size(), sb.size()) << where;
        for (std::size_t i = 0; i < sa.size(); ++i) {
            const auto &p = sa[i], &q = sb[i];
            const bool same = p.cx == q.cx && p.cy == q.cy && p.ux == q.ux && p.uy == q.uy && p.vx == q.vx && p.vy == q.vy &&
                              p.mask == q.mask && p.opacity == q.opacity && p.id == q.id &&
                              std::memcmp(&p.colour, &q.colour, sizeof p.colour) == 0 &&
                              std::memcmp(&p.modulate, &q.modulate, sizeof p.modulate) == 0;
            ASSERT_TRUE(same) << where << ": sprite " << i << " (id " << p.id << " / " << q.id << ")";
        }
    }
}

} // namespace

TEST(WindowedStyle, PaintsWhatPaintOfEverySolidPaintsHoldingOnlyTheLiveOnes)
{
    test::TempDir d;
    const solids::SolidsFile f = worms(1500);
    solids::writeSolids(f, d / "w.cbs");
    const auto file = std::make_shared<const solids::SolidsReader>(d / "w.cbs");
    style::Scene all = baseScene();
    all.solids = &f.solids;
    struct Case {
        const char* name;
        style::StyleParams p;
    };
    std::vector<Case> cases;
    cases.push_back({"default", {}});
    {
        style::StyleParams p; // a time curve that runs back and jumps, shifted and jittered
        p.time.keys = {{0, 20}, {60, 100}, {90, 40}, {150, 230}};
        p.transform.timeShift = 3.5;
        p.transform.jitterTime = 2.25;
        p.paint.fadeFrames = 6;
        p.paint.fraction = 0.6;
        cases.push_back({"time curve, shift, jitter, fade, fraction", p});
    }
    {
        style::StyleParams p;
        p.paint.orientation = style::StrokeOrientation::Track;
        p.paint.importanceScale = 0.5;
        p.transform.rotate = 20;
        p.transform.jitterOffset = 3;
        cases.push_back({"orientation track, importance, pose", p});
    }
    for (const auto& c : cases) {
        ASSERT_TRUE(drawsFromLiveSolids(c.p)) << c.name;
        auto whole = style::makeStyle(c.p, all);
        for (const int chunk : {1, 7, 16}) {
            WindowedStyle win(c.p, baseScene(), file, chunk);
            draw::DrawList a, b;
            for (int T = 0; T < kD; T += (chunk == 16 ? 1 : 3)) {
                whole->frame(double(T), a);
                win.frame(double(T), b);
                expectSameList(a, b, std::string(c.name) + ", chunk " + std::to_string(chunk) + ", T " + std::to_string(T));
                if (HasFatalFailure()) return;
            }
            // out of order, and between frames
            for (const double T : {200.0, 3.0, 3.5, 120.25, 0.0, 239.0}) {
                whole->frame(T, a);
                win.frame(T, b);
                expectSameList(a, b, std::string(c.name) + " at " + std::to_string(T));
            }
            EXPECT_LT(win.mostHeld(), f.solids.size() / 3) << c.name << ": held at once, of " << f.solids.size();
            EXPECT_GT(win.mostHeld(), 0u);
        }
    }
    // cutting planes: x-t (every time at once), oblique, and time planes
    const style::StyleParams p;
    auto whole = style::makeStyle(p, all);
    WindowedStyle win(p, baseScene(), file);
    std::vector<volume::SliceGeometry> planes;
    planes.push_back({{0, 20, 0}, {1, 0, 0}, {0, 0, 1}, kW, kD});                    // x-t at y = 20
    planes.push_back({{0, 0, 100}, {1, 0, 0.05}, {0, 1, 0.3}, kW, kH});              // oblique
    planes.push_back({{0, 0, 37}, {1, 0, 0}, {0, 1, 0}, kW, kH});                    // t = 37
    planes.push_back({{0, 0, 37.5 - 24}, {1, 0, 0}, {0, 1, 1}, kW, kH});             // steep
    for (std::size_t k = 0; k < planes.size(); ++k) {
        draw::DrawList a, b;
        whole->frame(planes[k], 0, a);
        win.frame(planes[k], 0, b);
        ASSERT_EQ(a.layers.size(), b.layers.size());
        // a cut draws its sprites (and a plane's worm crossings) as paint does: compare what
        // the list holds
        for (std::size_t l = 0; l < a.layers.size(); ++l) {
            ASSERT_EQ(a.layers[l].index(), b.layers[l].index());
            if (std::holds_alternative<draw::SpriteLayer>(a.layers[l])) {
                draw::DrawList la, lb;
                la.width = lb.width = a.width;
                la.height = lb.height = a.height;
                la.layers.push_back(a.layers[l]);
                lb.layers.push_back(b.layers[l]);
                la.textures = a.textures;
                lb.textures = b.textures;
                expectSameList(la, lb, "plane " + std::to_string(k));
            }
        }
    }
}

TEST(WindowedStyle, RefusesWhatMakeStyleRefusesAndBadChunkSettings)
{
    test::TempDir d;
    solids::SolidsFile f = worms(40);
    for (auto& s : f.solids) s.tracks.pop_back(), s.tracks.pop_back(); // no orientation, importance
    solids::writeSolids(f, d / "w.cbs");
    const auto file = std::make_shared<const solids::SolidsReader>(d / "w.cbs");
    style::StyleParams p;
    p.paint.orientation = style::StrokeOrientation::Track;
    try {
        WindowedStyle w(p, baseScene(), file);
        ADD_FAILURE() << "paint.orientation = track without orientation tracks was accepted";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("orientation"), std::string::npos) << e.what();
    }
    solids::writeSolids(solids::SolidsFile{}, d / "none.cbs");
    EXPECT_THROW(WindowedStyle(style::StyleParams{}, baseScene(), std::make_shared<const solids::SolidsReader>(d / "none.cbs")),
                 ValueError);
    // which styles draw from the live solids alone
    style::StyleParams q;
    EXPECT_TRUE(drawsFromLiveSolids(q));
    q.data.colour.field = "density"; // its range from all the solids
    EXPECT_FALSE(drawsFromLiveSolids(q));
    q.data.colour.range = {0, 2};
    EXPECT_TRUE(drawsFromLiveSolids(q));
    q.data.size.field = "density";
    EXPECT_FALSE(drawsFromLiveSolids(q));
    q = {};
    q.style = style::StyleKind::Voronoi;
    EXPECT_FALSE(drawsFromLiveSolids(q));
    // makeSceneStyle: the file's windowed style, CUBIST_SOLIDS_CHUNK checked
    SceneData sd;
    sd.scene = baseScene();
    sd.params.paint.orientation = style::StrokeOrientation::Motion; // what these worms can serve
    sd.params.paint.importanceScale = 1;
    sd.solidsFile = std::make_shared<const solids::SolidsReader>(d / "w.cbs");
    for (const char* bad : {"0", "-3", "12x", "", "99999999999"}) {
        if (!*bad) continue;
        ::setenv("CUBIST_SOLIDS_CHUNK", bad, 1);
        try {
            makeSceneStyle(sd);
            ADD_FAILURE() << bad;
        } catch (const ValueError& e) {
            EXPECT_NE(std::string(e.what()).find("CUBIST_SOLIDS_CHUNK"), std::string::npos) << e.what();
        }
    }
    ::setenv("CUBIST_SOLIDS_CHUNK", "5", 1);
    auto s = makeSceneStyle(sd);
    EXPECT_NE(dynamic_cast<WindowedStyle*>(s.get()), nullptr);
    ::unsetenv("CUBIST_SOLIDS_CHUNK");
}

TEST(WindowedStyle, BuildSceneLeavesTheWormsInTheirFileAndLoadsNoCube)
{
    // A chunked cube's worms grown streamed into the cache, its whole-input cache hit, and
    // given solids: the scene holds a SolidsReader, no solid and no cube (a cube loaded beside
    // the file would hold what streaming saves).
    test::TempDir d;
    const std::string seq = test::writePngSequence(d / "seq", 40, 30, 20);
    ASSERT_EQ(test::runCubist({"ingest", seq, "-o", d / "long.vdb", "--chunk-frames", "8"}).status, 0);
    style::StyleParams p;
    SceneRequest r;
    r.input = d / "long.vdb";
    r.windowSolids = true;
    ::setenv("CUBIST_CACHE_DIR", (d / "cache").c_str(), 1);
    for (int pass = 0; pass < 2; ++pass) { // grown, then the cache's
        const auto s = buildScene(p, r);
        EXPECT_TRUE(s->solidsFile) << pass;
        EXPECT_TRUE(s->solids.empty()) << pass;
        EXPECT_FALSE(s->cube) << pass << ": the cube was loaded";
        EXPECT_EQ(s->scene.width, 40);
        EXPECT_EQ(s->scene.depth, 20);
        ASSERT_TRUE(s->solidsFile);
        EXPECT_GT(s->solidsFile->size(), 10u);
        EXPECT_NE(dynamic_cast<WindowedStyle*>(makeSceneStyle(*s).get()), nullptr);
    }
    // without windowSolids (the viewer): every solid held, the same ones
    r.windowSolids = false;
    const auto held = buildScene(p, r);
    EXPECT_FALSE(held->solidsFile);
    EXPECT_FALSE(held->cube);
    const auto again = buildScene(p, SceneRequest{r.input, "", false, {}, {}, SweepAxis::Z, {}, 24, 24, true});
    ASSERT_TRUE(again->solidsFile);
    EXPECT_EQ(held->solids.size(), again->solidsFile->size());
    // given solids
    solids::SolidsFile f;
    f.solids = held->solids;
    solids::writeSolids(f, d / "given.cbs");
    SceneRequest g;
    g.input = d / "long.vdb";
    g.solids = d / "given.cbs";
    g.windowSolids = true;
    const auto given = buildScene(p, g);
    EXPECT_TRUE(given->solidsFile);
    EXPECT_TRUE(given->solids.empty());
    EXPECT_FALSE(given->cube);
    // voronoi keeps every solid
    style::StyleParams v;
    v.style = style::StyleKind::Voronoi;
    SceneRequest rv = g;
    const auto vor = buildScene(v, rv);
    EXPECT_FALSE(vor->solidsFile);
    EXPECT_EQ(vor->solids.size(), held->solids.size());
    ::unsetenv("CUBIST_CACHE_DIR");
}
