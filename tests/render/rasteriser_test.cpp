#include "style_fixtures.h"

#include <cubist/core/error.h>
#include <cubist/core/hash.h>
#include <cubist/draw/brushes.h>
#include <cubist/render/rasteriser.h>
#include <cubist/solids/shards.h>
#include <cubist/style/ring.h>
#include <cubist/style/styles.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <tbb/global_control.h>

using namespace cubist;
using namespace cubist::style;
using namespace cubist::draw;
using cubist::render::Rasteriser;
using cubist::test::sceneOf;
using cubist::test::worm;

namespace {

/// How many polygons of a layer cover each pixel: each drawn alone, white over black.
std::vector<int> coverage(const PolygonLayer& layer, int W, int H)
{
    std::vector<int> count(std::size_t(W) * H, 0);
    Rasteriser r;
    for (const auto& p : layer.polygons) {
        DrawList d;
        d.width = W;
        d.height = H;
        d.background = {0, 0, 0};
        PolygonLayer one;
        one.polygons.push_back(p);
        one.polygons.back().texture = -1;
        one.polygons.back().texture2 = -1;
        one.polygons.back().modulate.texture = -1;
        one.polygons.back().colour = {1, 1, 1};
        one.polygons.back().opacity = 1;
        d.layers.emplace_back(one);
        const Image img = r.draw(d);
        for (std::size_t i = 0; i < count.size(); ++i) count[i] += img.data[i * 4] > 0.5f;
    }
    return count;
}

std::vector<solids::CuttingSurface> randomLines(int n, int W, int H, std::uint32_t seed)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> x(0, W), y(0, H), a(0, M_PI);
    std::vector<solids::CuttingSurface> out;
    for (int i = 0; i < n; ++i) {
        solids::CuttingSurface s;
        for (int k = 0; k < 2; ++k) {
            const double th = a(rng);
            s.keys.push_back({k * 10.0, {x(rng), y(rng)}, {std::cos(th), std::sin(th)}});
        }
        out.push_back(s);
    }
    return out;
}

class ConstantSource final : public FrameSource {
public:
    ConstantSource(int W, int H, int D) : mW(W), mH(H), mD(D) {}
    int width() const override { return mW; }
    int height() const override { return mH; }
    int frameCount() const override { return mD; }
    std::string name() const override { return "constant"; }
    TexturePtr read(int t) override
    {
        auto x = std::make_shared<Texture>();
        x->width = mW;
        x->height = mH;
        x->channels = 3;
        x->data.resize(std::size_t(mW) * mH * 3);
        for (std::size_t i = 0; i < x->data.size(); ++i) x->data[i] = float((i * 7 + t) % 13) / 13;
        return x;
    }

private:
    int mW, mH, mD;
};

} // namespace

TEST(Coverage, ShardsCoverEveryPixelOnce)
{
    const int W = 97, H = 61;
    ConstantSource src(W, H, 12);
    for (std::uint32_t seed : {1u, 2u, 3u}) {
        Scene sc;
        sc.width = W;
        sc.height = H;
        sc.depth = 12;
        sc.video = &src;
        sc.lines = randomLines(12, W, H, seed);
        // degenerate lines too: two coincident, one through a corner, one axis-aligned on pixel edges
        sc.lines.push_back(sc.lines[0]);
        // and lines through pixel centres, where the strict/inclusive rule decides
        solids::CuttingSurface corner, edge, centres, diagonal;
        corner.keys.push_back({0, {0, 0}, {1, 1}});
        edge.keys.push_back({0, {40, 10}, {0, 1}});
        centres.keys.push_back({0, {20.5, 10}, {0, 1}});
        diagonal.keys.push_back({0, {10.5, 10.5}, {1, 1}});
        for (const auto& l : {corner, edge, centres, diagonal}) sc.lines.push_back(l);
        StyleParams p;
        p.style = style::StyleKind::Shards;
        p.shards.ring = 2;
        auto st = makeStyle(p, sc);
        for (double T : {0.0, 4.5, 11.0}) {
            const auto d = st->frame(T);
            const auto cov = coverage(std::get<PolygonLayer>(d.layers[0]), W, H);
            for (std::size_t i = 0; i < cov.size(); ++i) ASSERT_EQ(cov[i], 1) << "seed " << seed << " T " << T << " pixel " << i;
        }
    }
}

TEST(Coverage, MosaicTilesCoverEveryPixelOnce)
{
    const int W = 90, H = 50;
    ConstantSource src(W, H, 12);
    Scene sc;
    sc.width = W;
    sc.height = H;
    sc.depth = 12;
    sc.video = &src;
    StyleParams p;
    p.style = style::StyleKind::Mosaic;
    p.mosaic.ring = 2;
    p.mosaic.cols = 7;
    p.mosaic.rows = 3;
    auto st = makeStyle(p, sc);
    const auto d = st->frame(3);
    const auto& layer = std::get<PolygonLayer>(d.layers[0]);
    EXPECT_EQ(layer.polygons.size(), 21u);
    const auto cov = coverage(layer, W, H);
    for (std::size_t i = 0; i < cov.size(); ++i) ASSERT_EQ(cov[i], 1) << i;
}

namespace {

/// A kd-tree of depth `depth` over W x H x D, cuts moving with time (id, x0.. tracks, cut, r g b).
std::vector<solids::Solid> kdTree(int depth, int W, int H, int D)
{
    std::vector<solids::Solid> out;
    const int nodes = 1 << (depth + 1);
    std::vector<std::array<double, 4>> rect(nodes);
    for (int n = 2; n < nodes; ++n) {
        solids::Solid s;
        s.kind = solids::SolidKind::KdCell;
        s.id = n;
        s.t0 = 0;
        s.t1 = D - 1;
        std::vector<double> cut(D), x1(D), col(D);
        for (int t = 0; t < D; ++t) {
            cut[t] = 0.3 + 0.4 * std::fmod(n * 0.618 + t * 0.05, 1.0); // a fraction, mapped below
            col[t] = std::fmod(n * 0.37, 1.0);
            x1[t] = W * (0.4 + 0.02 * t); // the root's cut for node 2
        }
        s.tracks.emplace_back("x1", solids::fitFrames(0, x1));
        s.tracks.emplace_back("cutFraction", solids::fitFrames(0, cut));
        for (const char* c : {"r", "g", "b"}) s.tracks.emplace_back(c, solids::fitFrames(0, col));
        out.push_back(s);
    }
    // absolute cut positions: a fraction of the span the cell can have at any time is not known
    // here, so use positions that are valid for the whole frame: clamped by the style
    for (auto& s : out) {
        std::vector<double> c(D);
        const int level = int(std::log2(double(s.id)));
        for (int t = 0; t < D; ++t) {
            c[t] = (level % 2 ? H : W) * s.track("cutFraction").at(t);
            if (s.id % 2 == 0) c[t] = std::floor(c[t]) + 0.5; // through pixel centres
        }
        s.tracks.emplace_back("cut", solids::fitFrames(0, c));
    }
    return out;
}

} // namespace

TEST(Coverage, KdTilesCoverEveryPixelOnceAtEveryDepth)
{
    const int W = 80, H = 60, D = 10;
    const auto cells = kdTree(6, W, H, D);
    const Scene sc = sceneOf(cells, W, H, D);
    StyleParams p;
    p.style = style::StyleKind::Tiles;
    for (double depth : {1.0, 3.0, 4.5, 6.0}) {
        p.tiles.depth = depth;
        auto st = makeStyle(p, sc);
        for (double T : {0.0, 3.3, 9.0}) {
            const auto d = st->frame(T);
            int layers = 0;
            for (const auto& l : d.layers)
                if (const auto* pl = std::get_if<PolygonLayer>(&l)) {
                    ++layers;
                    const auto cov = coverage(*pl, W, H);
                    for (std::size_t i = 0; i < cov.size(); ++i) ASSERT_EQ(cov[i], 1) << depth << " " << T << " " << i;
                }
            EXPECT_EQ(layers, depth == std::floor(depth) ? 1 : 2);
        }
    }
    p.tiles.depth = 7; // deeper than the tree
    EXPECT_THROW(makeStyle(p, sc), ValueError);
}

TEST(Tiles, DepthChangesBlendWithoutPopping)
{
    const int W = 64, H = 48, D = 10;
    const auto cells = kdTree(5, W, H, D);
    const Scene sc = sceneOf(cells, W, H, D);
    StyleParams p;
    p.style = style::StyleKind::Tiles;
    p.tiles.lineWidth = 1;
    Rasteriser r;
    auto imageAt = [&](double depth) {
        p.tiles.depth = depth;
        return r.draw(makeStyle(p, sc)->frame(4));
    };
    // approaching depth 3 from below converges to depth 3 itself
    const Image a = imageAt(3 - 1e-4), b = imageAt(3);
    double maxDiff = 0;
    for (std::size_t i = 0; i < a.data.size(); ++i) maxDiff = std::max(maxDiff, double(std::abs(a.data[i] - b.data[i])));
    EXPECT_LT(maxDiff, 1e-3);
    // half-way is the mean of the two levels (where no dividing line is drawn)
    const Image lo = imageAt(2), mid = imageAt(2.5);
    double err = 0;
    int n = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const std::size_t i = (std::size_t(y) * W + x) * 4;
            if (lo.data[i] == 0 || b.data[i] == 0 || mid.data[i] == 0) continue; // line pixels
            err = std::max(err, double(std::abs(mid.data[i] - 0.5f * (lo.data[i] + b.data[i]))));
            ++n;
        }
    EXPECT_GT(n, W * H / 2);
    EXPECT_LT(err, 1e-5);
}

TEST(Voronoi, EqualsBruteForceNearestLine)
{
    const int W = 83, H = 57;
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> x(-10, W + 10), y(-10, H + 10), v(-6, 6);
    for (int trial = 0; trial < 12; ++trial) {
        CellLayer layer;
        const int n = trial < 4 ? 1 + trial : 40 + 30 * trial;
        for (int i = 0; i < n; ++i) {
            Cell c;
            c.ax = x(rng);
            c.ay = y(rng);
            const float dx = trial % 3 == 0 ? 0 : v(rng), dy = trial % 3 == 0 ? 0 : v(rng);
            c.bx = c.ax + dx;
            c.by = c.ay + dy;
            if (trial == 6 && i % 2) { // exact duplicates and grid-aligned points: ties
                c = layer.cells[i - 1];
            }
            if (trial == 7) {
                c.ax = c.bx = float(5 * (i % 16));
                c.ay = c.by = float(5 * (i / 16));
            }
            c.colour = {float(i % 7) / 7, float(i % 5) / 5, float(i % 3) / 3};
            c.id = i + 1;
            layer.cells.push_back(c);
        }
        for (double radius : {0.0, 3.0, 9.5, 30.0}) {
            layer.radius = radius;
            const auto ref = render::nearestCellsBruteForce(layer, W, H);
            DrawList d;
            d.width = W;
            d.height = H;
            d.layers.emplace_back(layer);
            render::RasterOptions o;
            o.idChannel = true;
            const Image img = Rasteriser().draw(d, o);
            for (int i = 0; i < W * H; ++i) {
                ASSERT_EQ(int(img.data[i * 5 + 4]), ref[i] + 1) << "trial " << trial << " radius " << radius << " pixel " << i;
                if (ref[i] >= 0) ASSERT_EQ(img.data[i * 5], layer.cells[ref[i]].colour[0]);
                else ASSERT_EQ(img.data[i * 5], 1.0f); // the background shows outside every cone
            }
        }
    }
}

TEST(Voronoi, ExtendModesMakeLinesOrPoints)
{
    std::vector<solids::Solid> s = {worm(1, 0, 19, [](double t) { return std::array<double, 2>{10 + 2 * t, 20}; })};
    Scene sc;
    sc.width = 64;
    sc.height = 48;
    sc.depth = 20;
    sc.solids = &s;
    StyleParams p;
    p.style = style::StyleKind::Voronoi;
    p.voronoi.extent = 3;
    p.voronoi.jitter = 0;
    for (const auto mode : {VoronoiExtend::Both, VoronoiExtend::Forward, VoronoiExtend::Backward, VoronoiExtend::Off}) {
        p.voronoi.extend = mode;
        const auto d = makeStyle(p, sc)->frame(5);
        const Cell& c = std::get<CellLayer>(d.layers[0]).cells.at(0);
        const std::string m = toString(mode);
        EXPECT_NEAR(c.ax, m == "both" || m == "backward" ? 20 - 6 : 20, 1e-3) << m;
        EXPECT_NEAR(c.bx, m == "both" || m == "forward" ? 20 + 6 : 20, 1e-3) << m;
    }
}

namespace {

std::vector<solids::Solid> manyWorms(int n, int W, int H, std::uint32_t seed)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> x(0, W), y(0, H), v(-1, 1), c(0, 1), o(0, M_PI);
    std::vector<solids::Solid> out;
    for (int i = 0; i < n; ++i) {
        const double x0 = x(rng), y0 = y(rng), vx = v(rng), vy = v(rng);
        out.push_back(worm(i + 1, int(i % 3), 19, [=](double t) { return std::array<double, 2>{x0 + vx * t, y0 + vy * t}; },
                           {c(rng), c(rng), c(rng)}, o(rng)));
    }
    return out;
}

} // namespace

TEST(Paint, DeterministicAcrossThreadCountsAndSolidOrder)
{
    const int W = 120, H = 90;
    auto s = manyWorms(1500, W, H, 3);
    StyleParams p;
    p.paint.importanceScale = 1;
    p.paint.stretch = 1;
    auto frameWith = [&](const std::vector<solids::Solid>& solids, int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
        Scene sc;
        sc.width = W;
        sc.height = H;
        sc.depth = 20;
        sc.solids = &solids;
        render::RasterOptions o;
        return Rasteriser().draw(makeStyle(p, sc)->frame(7.5), o);
    };
    const Image one = frameWith(s, 1), two = frameWith(s, 2), eight = frameWith(s, 8);
    EXPECT_EQ(one.data, two.data);
    EXPECT_EQ(one.data, eight.data);
    auto shuffled = s;
    std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(9));
    const Image sh = frameWith(shuffled, 2);
    EXPECT_EQ(one.data, sh.data); // the drawing order comes from the solids, not the file's order
    // and the frame is not blank: strokes cover most of it
    int painted = 0;
    for (int i = 0; i < W * H; ++i) painted += one.data[i * 4] != p.paint.background[0];
    EXPECT_GT(painted, W * H / 2);
}

TEST(Rasteriser, PremultipliedOverInLinearLight)
{
    DrawList d;
    d.width = 4;
    d.height = 2;
    d.background = {0.2f, 0.4f, 0.6f};
    PolygonLayer l;
    Polygon p;
    p.vertices = {{0, 0}, {4, 0}, {4, 2}, {0, 2}};
    p.colour = {1, 0, 0};
    p.opacity = 0.25f;
    l.polygons.push_back(p);
    d.layers.emplace_back(l);
    const Image img = Rasteriser().draw(d);
    EXPECT_FLOAT_EQ(img.at(1, 1, 0), 0.25f * 1 + 0.75f * 0.2f);
    EXPECT_FLOAT_EQ(img.at(1, 1, 1), 0.75f * 0.4f);
    EXPECT_FLOAT_EQ(img.at(1, 1, 3), 1.0f);
    // transparent background: alpha accumulates as coverage
    d.backgroundAlpha = 0;
    const Image t = Rasteriser().draw(d);
    EXPECT_FLOAT_EQ(t.at(2, 0, 3), 0.25f);
    EXPECT_FLOAT_EQ(t.at(2, 0, 0), 0.25f); // premultiplied
}

TEST(Rasteriser, BadTextureIndicesAreErrors)
{
    DrawList d;
    d.width = 4;
    d.height = 4;
    SpriteLayer l;
    Sprite s;
    s.cx = 2;
    s.cy = 2;
    s.mask = 3;
    l.sprites.push_back(s);
    d.layers.emplace_back(l);
    EXPECT_THROW(Rasteriser().draw(d), ValueError);
    DrawList e;
    EXPECT_THROW(Rasteriser().draw(e), ValueError); // zero size
}

/// The sprites' textures are checked in parallel chunks of the list, and the first bad one in
/// list order is the one reported, whichever chunk holds it.
TEST(Rasteriser, TheFirstBadSpriteTextureInListOrderIsReported)
{
    DrawList d;
    d.width = 64;
    d.height = 64;
    const int mask = d.addTexture(draw::builtinBrushes()[0]);
    SpriteLayer l;
    Sprite s;
    s.cx = 32;
    s.cy = 32;
    s.ux = 4;
    s.vy = 2;
    s.mask = mask;
    l.sprites.assign(10000, s); // chunks of 4096: 0-4095, 4096-8191, 8192-9999
    l.sprites[9000].mask = 7;
    l.sprites[5000].modulate = {9, 0.5f};
    auto message = [&](const SpriteLayer& layer) -> std::string {
        DrawList e = d;
        e.layers.emplace_back(layer);
        try {
            Rasteriser().draw(e);
        } catch (const ValueError& err) {
            return err.what();
        }
        return "no error";
    };
    EXPECT_NE(message(l).find("sprite modulation names texture 9"), std::string::npos) << message(l);
    l.sprites[100].mask = 8;
    EXPECT_NE(message(l).find("sprite mask names texture 8"), std::string::npos) << message(l);
    l.sprites[100].mask = mask;
    l.sprites[5000].modulate = {};
    EXPECT_NE(message(l).find("sprite mask names texture 7"), std::string::npos) << message(l);
}

TEST(Rasteriser, ExtremePrimitivesAreSafe)
{
    const int W = 50, H = 40;
    DrawList d;
    d.width = W;
    d.height = H;
    d.background = {0.25f, 0.25f, 0.25f};
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    SpriteLayer sl;
    auto sprite = [](float cx, float cy, float ux, float vy) {
        Sprite s;
        s.cx = cx;
        s.cy = cy;
        s.ux = ux;
        s.uy = 0;
        s.vx = 0;
        s.vy = vy;
        s.colour = {1, 0, 0};
        return s;
    };
    sl.sprites = {sprite(10, 10, 1e-4f, 1e-4f),   // sub-pixel: a pixel centre it misses
                  sprite(25, 20, 0, 3),           // degenerate: zero area
                  sprite(1e9f, 1e9f, 5, 5),       // far outside
                  sprite(-1e30f, 3, 5, 5),
                  sprite(nan, 5, 5, 5),           // not a number
                  sprite(5, 5, inf, 5),
                  sprite(25, 20, 1e6f, 1e6f)};    // covers everything
    d.layers.emplace_back(sl);
    CellLayer cl;
    Cell a;
    a.ax = a.bx = nan;
    a.ay = a.by = 3;
    Cell b;
    b.ax = -1e30f;
    b.bx = 1e30f;
    b.ay = b.by = 20; // a line across everything
    b.colour = {0, 0, 1};
    cl.cells = {a, b};
    DrawList dc = d;
    dc.layers = {cl};
    PolygonLayer pl;
    Polygon p;
    p.vertices = {{0, 0}, {1e300, 0}, {0, 1e300}};
    p.planes = {{1, 0, 0, true}, {0, 1, 0, true}, {-1, -1, 1e300, false}};
    p.colour = {0, 1, 0};
    Polygon q = p;
    q.vertices = {{nan, 0}, {1, 1}, {0, 1}};
    pl.polygons = {p, q};
    DrawList dp = d;
    dp.layers = {pl};
    for (const DrawList* list : {&d, &dc, &dp}) {
        const Image img = Rasteriser().draw(*list);
        for (float v : img.data) ASSERT_TRUE(std::isfinite(v));
    }
    // the huge sprite covers every pixel with the mask-less solid colour; the Voronoi line and
    // the huge triangle take every pixel too
    const Image s = Rasteriser().draw(d);
    for (int i = 0; i < W * H; ++i) EXPECT_FLOAT_EQ(s.data[i * 4], 1.0f) << i;
    const Image c = Rasteriser().draw(dc);
    for (int i = 0; i < W * H; ++i) EXPECT_FLOAT_EQ(c.data[i * 4 + 2], 1.0f) << i;
    const Image t = Rasteriser().draw(dp);
    for (int i = 0; i < W * H; ++i) EXPECT_FLOAT_EQ(t.data[i * 4 + 1], 1.0f) << i;
}

TEST(Rasteriser, PolygonsBlendTwoTextures)
{
    auto flat = [](float v) {
        auto t = std::make_shared<Texture>();
        t->width = 4;
        t->height = 4;
        t->channels = 3;
        t->data.assign(48, v);
        return TexturePtr(t);
    };
    DrawList d;
    d.width = 4;
    d.height = 4;
    PolygonLayer l;
    Polygon p;
    p.vertices = {{0, 0}, {4, 0}, {4, 4}, {0, 4}};
    p.texture = d.addTexture(flat(0.2f));
    p.texture2 = d.addTexture(flat(0.6f));
    p.mix = 0.25f;
    l.polygons.push_back(p);
    d.layers.emplace_back(l);
    const Image img = Rasteriser().draw(d);
    for (int i = 0; i < 16; ++i) EXPECT_NEAR(img.data[i * 4], 0.3f, 1e-6);
    std::get<PolygonLayer>(d.layers[0]).polygons[0].texture2 = 7; // a bad index is an error
    EXPECT_THROW(Rasteriser().draw(d), ValueError);
}

TEST(Rasteriser, SecondTexturesModulateSpritesPolygonsAndCells)
{
    auto grey = [](float v, int channels) {
        auto t = std::make_shared<Texture>();
        t->width = 8;
        t->height = 8;
        t->channels = channels;
        t->data.assign(std::size_t(64) * channels, v);
        return TexturePtr(t);
    };
    const int W = 16, H = 16;
    auto frameWith = [&](Layer layer, const TexturePtr& mod) {
        DrawList d;
        d.width = W;
        d.height = H;
        d.background = {0, 0, 0};
        const int m = d.addTexture(mod);
        std::visit(
            [&](auto& l) {
                using T = std::decay_t<decltype(l)>;
                if constexpr (std::is_same_v<T, SpriteLayer>) l.sprites[0].modulate = {m, 0.8f};
                else if constexpr (std::is_same_v<T, PolygonLayer>) l.polygons[0].modulate = {m, 0.8f};
                else if constexpr (std::is_same_v<T, CellLayer>) l.modulate = {m, 0.8f};
            },
            layer);
        d.layers.push_back(layer);
        return Rasteriser().draw(d);
    };
    // colour x (1 - strength + strength x m) with m = 0.5 and strength 0.8: x 0.6
    SpriteLayer sl;
    Sprite s;
    s.cx = 8;
    s.cy = 8;
    s.ux = 20;
    s.vy = 20;
    s.colour = {1, 0.5f, 0.25f};
    sl.sprites = {s};
    PolygonLayer pl;
    Polygon p;
    p.vertices = {{0, 0}, {16, 0}, {16, 16}, {0, 16}};
    p.colour = {1, 0.5f, 0.25f};
    pl.polygons = {p};
    CellLayer cl;
    Cell c;
    c.ax = c.bx = 8;
    c.ay = c.by = 8;
    c.colour = {1, 0.5f, 0.25f};
    cl.cells = {c};
    for (const Layer& layer : {Layer(sl), Layer(pl), Layer(cl)}) {
        const Image img = frameWith(layer, grey(0.5f, 1));
        for (int i = 0; i < W * H; ++i) {
            ASSERT_NEAR(img.data[i * 4 + 0], 0.6f, 1e-5) << layer.index() << " " << i;
            ASSERT_NEAR(img.data[i * 4 + 1], 0.3f, 1e-5);
            ASSERT_NEAR(img.data[i * 4 + 2], 0.15f, 1e-5);
        }
    }
}

namespace {

/// A sprite list that reaches every case of the composite: strokes of 0.2-40 px at any angle
/// (axis-aligned ones among them, so a row's span is bounded by one pair of edges), degenerate
/// and off-frame ones, each built-in brush, no mask, with and without the modulation texture,
/// opacities near 0 and 1; as a first layer (the tile filled as drawn) and a second.
DrawList spriteTorture(int W, int H, int n, std::uint32_t seed)
{
    DrawList d;
    d.width = W;
    d.height = H;
    d.background = {0.2f, 0.3f, 0.4f};
    d.backgroundAlpha = 0.9f;
    std::vector<int> masks;
    for (const auto& b : draw::builtinBrushes()) masks.push_back(d.addTexture(b));
    auto mod = std::make_shared<Texture>();
    mod->width = 13;
    mod->height = 7;
    for (int i = 0; i < 13 * 7; ++i) mod->data.push_back(float((i * 5) % 11) / 10);
    const int m = d.addTexture(mod);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u01(0, 1);
    for (int layer = 0; layer < 2; ++layer) {
        SpriteLayer sl;
        for (int i = 0; i < n; ++i) {
            Sprite s;
            s.cx = -20 + (W + 40) * u01(rng);
            s.cy = -20 + (H + 40) * u01(rng);
            const float len = 0.2f + 20 * u01(rng) * u01(rng), wid = 0.2f + 6 * u01(rng);
            const int kind = int(8 * u01(rng));
            float th = 6.2831853f * u01(rng);
            if (kind == 0) th = 0;
            if (kind == 1) th = 1.5707964f;
            const float c = kind == 1 ? 0.0f : std::cos(th), sn = kind == 0 ? 0.0f : std::sin(th);
            s.ux = c * len;
            s.uy = sn * len;
            s.vx = -sn * wid;
            s.vy = c * wid;
            if (kind == 2 && i % 5 == 0) s.vx = s.ux, s.vy = s.uy; // degenerate
            s.mask = kind == 3 ? -1 : masks[std::size_t(i) % masks.size()];
            if (u01(rng) < 0.7f) s.modulate = {m, u01(rng)};
            s.colour = {u01(rng), u01(rng), u01(rng)};
            s.opacity = kind == 4 ? 1.0f : u01(rng);
            s.id = std::uint32_t(i + 1 + layer * n);
            sl.sprites.push_back(s);
        }
        d.layers.emplace_back(std::move(sl));
    }
    return d;
}

std::uint64_t imageHash(const Image& img)
{
    return fnv1a64(std::string(reinterpret_cast<const char*>(img.data.data()), img.data.size() * sizeof(float)));
}

} // namespace

/// The composite's bits, recorded before it was vectorised further (issue 16, item 1): a
/// change of the per-pixel arithmetic (an FMA, another order, a stepped row) changes them.
/// CUBIST_GOLDEN_RECORD=1 prints the hashes instead of comparing.
TEST(Sprites, CompositeReproducesRecordedBitsAtEveryThreadCount)
{
    const DrawList d = spriteTorture(203, 157, 6000, 17);
    const bool record = std::getenv("CUBIST_GOLDEN_RECORD") != nullptr;
    // every version of the composite the CPU runs (AVX2 where it has it, SSE2, scalar)
    const char* before = std::getenv("CUBIST_SIMD");
    const std::string kept = before ? before : "";
    for (const char* simd : {"", "sse2", "scalar"}) {
        SCOPED_TRACE(std::string("CUBIST_SIMD=") + simd);
        if (*simd) setenv("CUBIST_SIMD", simd, 1);
        else unsetenv("CUBIST_SIMD");
        for (const bool withId : {false, true}) {
            std::uint64_t first = 0;
            for (const int threads : {1, 2, 3}) {
                tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
                render::RasterOptions o;
                o.idChannel = withId;
                render::RasterStats st;
                Image img;
                Rasteriser r;
                r.draw(d, img, o, &st);
                r.draw(d, img, o, &st); // a reused rasteriser and image draw the same
                const std::uint64_t h = imageHash(img);
                if (threads == 1) first = h;
                EXPECT_EQ(h, first) << threads << " threads";
                if (threads != 1) continue;
                if (record) {
                    std::printf("%s withId %d: hash %016llx composites %lld\n", simd, int(withId),
                                static_cast<unsigned long long>(h), static_cast<long long>(st.composites));
                    continue;
                }
                EXPECT_EQ(h, withId ? 0x18c3947815e998d7ull : 0xe4a60abaa88e12b0ull) << std::hex << h;
                EXPECT_EQ(st.composites, 515002);
            }
        }
    }
    if (before) setenv("CUBIST_SIMD", kept.c_str(), 1);
    else unsetenv("CUBIST_SIMD");
}
