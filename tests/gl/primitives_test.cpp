// The OpenGL back end, one primitive at a time, against the CPU rasteriser on the same list,
// and against what the primitive must draw by definition (drawlist.h).
#include "gl_support.h"

#include <cubist/core/error.h>
#include <cubist/draw/brushes.h>
#include <cubist/render/rasteriser.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace cubist;
using namespace cubist::draw;
using cubist::test::compare;
using cubist::test::glRenderer;

namespace {

DrawList frame(int W, int H, Rgb bg = {0.1f, 0.2f, 0.3f}, float alpha = 1)
{
    DrawList d;
    d.width = W;
    d.height = H;
    d.background = bg;
    d.backgroundAlpha = alpha;
    return d;
}

std::shared_ptr<Texture> noiseTexture(int w, int h, int channels, std::uint32_t seed, const std::string& name)
{
    auto t = std::make_shared<Texture>();
    t->width = w;
    t->height = h;
    t->channels = channels;
    t->name = name;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0, 1);
    t->data.resize(std::size_t(w) * h * channels);
    for (float& v : t->data) v = u(rng);
    return t;
}

/// CPU and GL images of the list, with ids.
struct Both {
    Image cpu, gl;
    test::Parity p;
};
Both both(const DrawList& d)
{
    Both b;
    render::RasterOptions ro;
    ro.idChannel = true;
    b.cpu = render::Rasteriser().draw(d, ro);
    gl::DrawOptions go;
    go.idChannel = true;
    b.gl = glRenderer().draw(d, go);
    b.p = compare(b.cpu, b.gl);
    return b;
}

/// The contract the README states for every primitive: the same pixels covered (ids equal
/// everywhere), colours within float rounding of the blend (a GPU's blend unit may fuse its
/// multiply-add), and on Mesa's llvmpipe (here and in CI) bit-identical.
void expectParity(const Both& b, const char* what)
{
    ASSERT_EQ(b.gl.width, b.cpu.width) << what;
    ASSERT_EQ(b.gl.channels, b.cpu.channels) << what;
    EXPECT_EQ(b.p.idDiffer, 0u) << what << ": " << b.p.text();
    EXPECT_EQ(b.p.over2, 0u) << what << ": " << b.p.text();
    EXPECT_LE(b.p.maxAbs, 1e-6) << what << ": " << b.p.text();
    if (test::isLlvmpipe()) {
        EXPECT_EQ(b.p.identical, b.p.pixels) << what << ": " << b.p.text();
    }
    std::cout << "[ parity ] " << what << ": " << b.p.text() << "\n";
}

} // namespace

TEST(GlContext, DescribesItself)
{
    const std::string& s = glRenderer().description();
    EXPECT_NE(s.find("OpenGL"), std::string::npos) << s;
    std::cout << "[ context ] " << s << "\n";
}

TEST(GlPrimitives, BackgroundOnly)
{
    const DrawList d = frame(37, 23, {0.25f, 0.5f, 0.75f}, 0.5f);
    const Image img = glRenderer().draw(d);
    ASSERT_EQ(img.width, 37);
    ASSERT_EQ(img.height, 23);
    ASSERT_EQ(img.numChannels(), 4);
    for (std::size_t i = 0; i < std::size_t(37) * 23; ++i) {
        ASSERT_EQ(img.data[i * 4 + 0], 0.25f * 0.5f);
        ASSERT_EQ(img.data[i * 4 + 1], 0.5f * 0.5f);
        ASSERT_EQ(img.data[i * 4 + 2], 0.75f * 0.5f);
        ASSERT_EQ(img.data[i * 4 + 3], 0.5f);
    }
}

TEST(GlPrimitives, OnePolygonCoversItsHalfPlanesAndIsRowZeroAtTheTop)
{
    // the square [10, 20) x [3, 8): pixel centres x + 0.5 in (10, 20), y + 0.5 in (3, 8)
    DrawList d = frame(32, 16, {0, 0, 0}, 0);
    PolygonLayer l;
    Polygon p;
    p.vertices = {{10, 3}, {20, 3}, {20, 8}, {10, 8}};
    p.planes = {{1, 0, -10, false}, {-1, 0, 20, false}, {0, 1, -3, false}, {0, -1, 8, false}};
    p.colour = {1, 0.5f, 0.25f};
    p.opacity = 0.75f;
    p.id = 7;
    l.polygons.push_back(p);
    d.layers.emplace_back(l);
    const auto b = both(d);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 32; ++x) {
            const bool in = x >= 10 && x < 20 && y >= 3 && y < 8;
            ASSERT_EQ(b.gl.at(x, y, 3), in ? 0.75f : 0.0f) << x << "," << y;
            ASSERT_EQ(b.gl.at(x, y, 0), in ? 0.75f : 0.0f) << x << "," << y;
            ASSERT_EQ(b.gl.at(x, y, 4), in ? 7.0f : 0.0f) << x << "," << y;
        }
    expectParity(b, "square polygon");
}

TEST(GlPrimitives, TexturedModulatedPolygonsWithTwoTexturesAndSaturation)
{
    DrawList d = frame(120, 90);
    const int t0 = d.addTexture(noiseTexture(50, 40, 3, 1, "a"));
    const int t1 = d.addTexture(noiseTexture(50, 40, 3, 2, "b"));
    const int m = d.addTexture(noiseTexture(17, 13, 1, 3, "m"));
    PolygonLayer l;
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(0, 1);
    for (int k = 0; k < 40; ++k) {
        // a random triangle from three lines through random points
        Polygon p;
        const double cx = 120 * u(rng), cy = 90 * u(rng), r = 5 + 30 * u(rng);
        for (int j = 0; j < 3; ++j) {
            const double a0 = 2 * M_PI * (j + 0.3 * u(rng)) / 3;
            p.vertices.push_back({cx + r * std::cos(a0), cy + r * std::sin(a0)});
        }
        for (int j = 0; j < 3; ++j) {
            const auto& A = p.vertices[std::size_t(j)];
            const auto& B = p.vertices[std::size_t((j + 1) % 3)];
            // inside on the left of A -> B (counter-clockwise in y-down coordinates)
            HalfPlane h{-(B[1] - A[1]), B[0] - A[0], 0, j == 0};
            h.c = -(h.a * A[0] + h.b * A[1]);
            if (h.a * cx + h.b * cy + h.c < 0) h = {-h.a, -h.b, -h.c, h.inclusive};
            p.planes.push_back(h);
        }
        p.texture = k % 3 == 0 ? -1 : t0;
        p.texture2 = t1;
        p.mix = k % 2 ? float(u(rng)) : 0.0f;
        p.saturation = k % 4 == 1 ? 1.7f : 1.0f;
        p.texel = {0.4 * u(rng) + 0.2, 0.1 * u(rng), -3 * u(rng), -0.1 * u(rng), 0.4 * u(rng) + 0.2, 2 * u(rng)};
        if (k % 5 != 4) p.modulate = {m, float(u(rng))};
        p.modTexel = {0.7, 0.2, -5, -0.3, 0.9, 11}; // wraps over and over
        p.colour = {float(u(rng)), float(u(rng)), float(u(rng))};
        p.opacity = float(0.3 + 0.7 * u(rng));
        p.id = std::uint32_t(k + 1);
        l.polygons.push_back(p);
    }
    d.layers.emplace_back(l);
    expectParity(both(d), "40 textured, modulated, overlapping triangles");
}

TEST(GlPrimitives, SpritesWithMasksAndModulation)
{
    DrawList d = frame(160, 120, {0.8f, 0.78f, 0.72f});
    std::vector<int> masks;
    for (const auto& b : builtinBrushes()) masks.push_back(d.addTexture(b));
    const int mod = d.addTexture(builtinTexture("edges"));
    SpriteLayer l;
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0, 1);
    for (int k = 0; k < 600; ++k) {
        Sprite s;
        s.cx = -10 + 180 * u(rng);
        s.cy = -10 + 140 * u(rng);
        const float a = 6.2832f * u(rng), len = 2 + 14 * u(rng), wid = 1 + 5 * u(rng);
        s.ux = len * std::cos(a);
        s.uy = len * std::sin(a);
        s.vx = -wid * std::sin(a);
        s.vy = wid * std::cos(a);
        s.mask = k % 7 == 0 ? -1 : masks[std::size_t(k) % masks.size()];
        if (k % 3) s.modulate = {mod, 0.3f};
        s.colour = {u(rng), u(rng), u(rng)};
        s.opacity = 0.2f + 0.8f * u(rng);
        s.id = std::uint32_t(k + 1);
        l.sprites.push_back(s);
    }
    d.layers.emplace_back(l);
    expectParity(both(d), "600 sprites");
}

TEST(GlPrimitives, LinesWithSquareCaps)
{
    DrawList d = frame(100, 80);
    LineLayer l;
    std::mt19937 rng(6);
    std::uniform_real_distribution<float> u(0, 1);
    for (int k = 0; k < 60; ++k)
        l.lines.push_back({-5 + 110 * u(rng), -5 + 90 * u(rng), -5 + 110 * u(rng), -5 + 90 * u(rng), 0.5f + 4 * u(rng),
                           {u(rng), u(rng), u(rng)}, 0.3f + 0.7f * u(rng)});
    l.lines.push_back({20, 20, 20, 20, 3, {1, 1, 1}, 1}); // a point: a square
    l.lines.push_back({10, 40.5f, 90, 40.5f, 1, {1, 0, 0}, 1}); // along pixel centres
    d.layers.emplace_back(l);
    expectParity(both(d), "62 lines");
}

TEST(GlPrimitives, CellLayersBoundedUnboundedAndModulated)
{
    for (double radius : {0.0, 9.5}) {
        DrawList d = frame(200, 150);
        CellLayer l;
        l.radius = radius;
        std::mt19937 rng(7);
        std::uniform_real_distribution<float> u(0, 1);
        for (int k = 0; k < 300; ++k) {
            Cell c;
            c.ax = -20 + 240 * u(rng);
            c.ay = -20 + 190 * u(rng);
            const bool point = k % 4 == 0;
            c.bx = point ? c.ax : c.ax + 12 * (u(rng) - 0.5f);
            c.by = point ? c.ay : c.ay + 12 * (u(rng) - 0.5f);
            c.colour = {u(rng), u(rng), u(rng)};
            c.id = std::uint32_t(k + 1);
            l.cells.push_back(c);
        }
        // two coincident sites: the lower index wins every pixel
        l.cells.push_back(l.cells[5]);
        l.cells.back().id = 9999;
        if (radius > 0) {
            l.modulate = {d.addTexture(builtinTexture("stipple")), 0.4f};
            l.modScale = 1.3;
        }
        d.layers.emplace_back(l);
        const auto b = both(d);
        int last = 0;
        for (std::size_t i = 0; i < std::size_t(200) * 150; ++i) last += b.gl.data[i * 5 + 4] == 9999.0f;
        EXPECT_EQ(last, 0);
        // exact against the brute-force nearest site
        const auto near = render::nearestCellsBruteForce(l, 200, 150);
        std::size_t wrong = 0;
        for (std::size_t i = 0; i < near.size(); ++i) {
            const float want = near[i] < 0 ? 0.0f : float(l.cells[std::size_t(near[i])].id);
            wrong += b.gl.data[i * 5 + 4] != want;
        }
        EXPECT_EQ(wrong, 0u) << "radius " << radius;
        expectParity(b, radius > 0 ? "300 cells, radius 9.5, modulated" : "300 cells, unbounded");
    }
}

TEST(GlPrimitives, PixelAndImageLayers)
{
    const int W = 64, H = 40;
    DrawList d = frame(W, H);
    ImageLayer im;
    im.texture = d.addTexture(noiseTexture(23, 17, 3, 8, "image")); // scaled to the frame
    im.opacity = 0.6f;
    d.layers.emplace_back(im);
    PixelLayer px;
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> u(0, 1);
    for (int i = 0; i < W * H; ++i) {
        px.colour.push_back({u(rng), u(rng), u(rng)});
        px.opacity.push_back(i % 5 == 0 ? 0.0f : u(rng));
        px.id.push_back(std::uint32_t(i % 7 == 0 ? 0 : 1 + i));
    }
    d.layers.emplace_back(px);
    PixelLayer opaque; // no opacities, no ids
    for (int i = 0; i < W * H; ++i) opaque.colour.push_back(i % 3 ? Rgb{u(rng), 0, 0} : Rgb{0, u(rng), 1});
    DrawList d2 = d;
    d2.layers.emplace_back(opaque);
    expectParity(both(d), "image layer under a pixel layer");
    expectParity(both(d2), "and an opaque pixel layer over both");
}

TEST(GlPrimitives, BadListsGiveTheCpuErrors)
{
    DrawList d = frame(8, 8);
    PolygonLayer l;
    Polygon p;
    p.vertices = {{0, 0}, {4, 0}, {4, 4}};
    p.texture = 3;
    l.polygons.push_back(p);
    d.layers.emplace_back(l);
    try {
        glRenderer().draw(d);
        FAIL() << "no error";
    } catch (const ValueError& e) {
        EXPECT_STREQ(e.what(), "polygon names texture 3 but the draw list has 0");
    }
    DrawList e = frame(8, 8);
    PixelLayer px;
    px.colour.resize(10);
    e.layers.emplace_back(px);
    EXPECT_THROW(glRenderer().draw(e), ValueError);
    DrawList z = frame(0, 8);
    EXPECT_THROW(glRenderer().draw(z), ValueError);
    // and the renderer still draws afterwards
    const Image ok = glRenderer().draw(frame(4, 4, {1, 0, 0}));
    EXPECT_EQ(ok.data[0], 1.0f);
}

TEST(GlPrimitives, ExtremeCoordinatesAreSafe)
{
    DrawList d = frame(16, 16);
    SpriteLayer s;
    Sprite sp;
    sp.cx = 1e30f;
    sp.ux = 1e30f;
    s.sprites.push_back(sp);
    sp.cx = std::nanf("");
    s.sprites.push_back(sp);
    d.layers.emplace_back(s);
    LineLayer l;
    l.lines.push_back({-1e30f, 0, 1e30f, 16, 2, {1, 1, 1}, 1});
    d.layers.emplace_back(l);
    CellLayer c;
    c.cells.push_back({1e30f, 1e30f, -1e30f, 5, {1, 0, 0}, 1});
    c.cells.push_back({8, 8, 8, 8, {0, 1, 0}, 2});
    d.layers.emplace_back(c);
    const auto b = both(d);
    EXPECT_EQ(b.p.idDiffer, 0u) << b.p.text();
}

TEST(GlPrimitives, PolygonsWithManyPlanesReadThePlanesPastEightFromTheBuffer)
{
    DrawList d = frame(160, 120, {0, 0, 0});
    PolygonLayer l;
    std::mt19937 rng(12);
    std::uniform_real_distribution<double> u(0, 1);
    for (int n = 3; n <= 20; ++n) {
        // a regular n-gon, rotated, one plane per edge, strictness alternating
        Polygon p;
        const double cx = 160 * u(rng), cy = 120 * u(rng), r = 8 + 25 * u(rng), a0 = 2 * M_PI * u(rng);
        for (int k = 0; k < n; ++k)
            p.vertices.push_back({cx + r * std::cos(a0 + 2 * M_PI * k / n), cy + r * std::sin(a0 + 2 * M_PI * k / n)});
        for (int k = 0; k < n; ++k) {
            const auto& A = p.vertices[std::size_t(k)];
            const auto& B = p.vertices[std::size_t((k + 1) % n)];
            HalfPlane h{-(B[1] - A[1]), B[0] - A[0], 0, k % 2 == 0};
            h.c = -(h.a * A[0] + h.b * A[1]);
            if (h.a * cx + h.b * cy + h.c < 0) h = {-h.a, -h.b, -h.c, h.inclusive};
            p.planes.push_back(h);
        }
        p.colour = {float(u(rng)), float(u(rng)), float(u(rng))};
        p.opacity = 0.7f;
        p.id = std::uint32_t(n);
        l.polygons.push_back(p);
    }
    d.layers.emplace_back(l);
    const auto b = both(d);
    expectParity(b, "n-gons of 3 to 20 planes");
    // the 20-gon is drawn at all (its planes past the eighth decide its edge)
    std::size_t covered = 0;
    for (std::size_t i = 0; i < std::size_t(160) * 120; ++i) covered += b.gl.data[i * 5 + 4] == 20.0f;
    EXPECT_GT(covered, 100u);
}

TEST(GlPrimitives, TexturesComeAndGoAcrossDraws)
{
    // more textures of one size than a pool starts with, some kept from draw to draw and some
    // new: the pool grows, reuses layers of textures no longer drawn, and never shows a stale one
    std::vector<TexturePtr> all;
    for (int k = 0; k < 30; ++k) all.push_back(noiseTexture(24, 16, 3, std::uint32_t(100 + k), "t" + std::to_string(k)));
    for (int draw = 0; draw < 6; ++draw) {
        DrawList d = frame(96, 64);
        PolygonLayer l;
        for (int k = 0; k < 12; ++k) {
            Polygon p;
            const double x0 = (k % 4) * 24, y0 = (k / 4) * 21;
            p.vertices = {{x0, y0}, {x0 + 24, y0}, {x0 + 24, y0 + 21}, {x0, y0 + 21}};
            p.planes = {{1, 0, -x0, true}, {-1, 0, x0 + 24, false}, {0, 1, -y0, true}, {0, -1, y0 + 21, false}};
            p.texture = d.addTexture(all[std::size_t((draw * 5 + k) % 30)]);
            p.texel = {0.25, 0, 0, 0, 0.25, 0};
            p.id = std::uint32_t(k + 1);
            l.polygons.push_back(p);
        }
        d.layers.emplace_back(l);
        expectParity(both(d), ("draw " + std::to_string(draw) + " of 12 textures").c_str());
    }
}
