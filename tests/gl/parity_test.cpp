// Parity of the OpenGL back end with the CPU rasteriser on whole styles (issue 13): the same
// draw lists of every style at 640x480, from a synthetic scene (worms, cutting lines, a
// kd-tree, a procedural video and a cube), on time planes and on an oblique plane.
// Thresholds of the issue: pixels differing by more than 2/255 in 8-bit sRGB at most 1%,
// Voronoi cell ids agreeing on at least 99.5% of pixels, shards and tiles polygons covering
// every pixel exactly once. The README's stronger contract (bit-identical on llvmpipe) is
// checked too where the renderer is llvmpipe.
#include "gl_support.h"
#include "static_clip.h"
#include "style_fixtures.h"

#include <cubist/pipeline/frame_sources.h>
#include <cubist/render/rasteriser.h>
#include <cubist/solids/shards.h>
#include <cubist/style/styles.h>
#include <cubist/volume/plane.h>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace cubist;
using namespace cubist::draw;
using namespace cubist::style;

namespace {

constexpr int kW = 640, kH = 480, kD = 12;

/// A procedural video: smooth colour fields with fine detail, moving with t.
class Procedural final : public FrameSource {
public:
    int width() const override { return kW; }
    int height() const override { return kH; }
    int frameCount() const override { return kD; }
    std::string name() const override { return "procedural"; }
    TexturePtr read(int t) override
    {
        auto x = std::make_shared<Texture>();
        x->width = kW;
        x->height = kH;
        x->channels = 3;
        x->data.resize(std::size_t(kW) * kH * 3);
        for (int j = 0; j < kH; ++j)
            for (int i = 0; i < kW; ++i) {
                float* p = &x->data[(std::size_t(j) * kW + i) * 3];
                p[0] = float(0.5 + 0.4 * std::sin(0.021 * i + 0.3 * t) * std::cos(0.017 * j));
                p[1] = float(0.5 + 0.4 * std::sin(0.05 * (i + j) - 0.2 * t));
                p[2] = float(0.5 + 0.3 * std::cos(0.013 * j + 0.1 * t) + 0.1 * std::sin(0.9 * i) * std::sin(1.1 * j));
            }
        return x;
    }
};

/// Worms over the frame: drifting, turning, coloured by position.
const std::vector<solids::Solid>& worms()
{
    static const std::vector<solids::Solid> w = [] {
        std::vector<solids::Solid> out;
        std::mt19937 rng(11);
        std::uniform_real_distribution<double> u(0, 1);
        for (int k = 0; k < 6000; ++k) {
            const double x0 = kW * u(rng), y0 = kH * u(rng), vx = u(rng) - 0.5, vy = u(rng) - 0.5;
            const std::array<double, 3> c = {x0 / kW, y0 / kH, u(rng)};
            out.push_back(test::worm(std::uint64_t(k + 1), 0, kD - 1,
                                     [=](double t) { return std::array<double, 2>{x0 + vx * t, y0 + vy * t}; }, c,
                                     M_PI * u(rng)));
        }
        return out;
    }();
    return w;
}
const std::vector<solids::Solid>& fewWorms()
{
    static const std::vector<solids::Solid> w(worms().begin(), worms().begin() + 2000);
    return w;
}

std::vector<solids::CuttingSurface> lines(int n)
{
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<solids::CuttingSurface> out(static_cast<std::size_t>(n));
    for (auto& l : out) {
        const double cx = kW * (0.05 + 0.9 * u(rng)), cy = kH * (0.05 + 0.9 * u(rng)), a = M_PI * u(rng);
        l.keys.push_back({0, {cx, cy}, {std::cos(a), std::sin(a)}});
        l.keys.push_back({double(kD - 1), {cx + 40 * (u(rng) - 0.5), cy + 40 * (u(rng) - 0.5)},
                          {std::cos(a + 0.3), std::sin(a + 0.3)}});
    }
    return out;
}

/// A kd-tree of `depth` over the frame, its cuts moving with time (as tests/render's).
const std::vector<solids::Solid>& kdTree()
{
    static const std::vector<solids::Solid> out = [] {
        const int depth = 6;
        std::vector<solids::Solid> cells;
        for (int n = 2; n < (1 << (depth + 1)); ++n) {
            solids::Solid s;
            s.kind = solids::SolidKind::KdCell;
            s.id = std::uint64_t(n);
            s.t0 = 0;
            s.t1 = kD - 1;
            const int level = int(std::log2(double(n)));
            std::vector<double> cut(kD), r(kD), g(kD), b(kD), x1(kD);
            for (int t = 0; t < kD; ++t) {
                cut[t] = (level % 2 ? kH : kW) * (0.3 + 0.4 * std::fmod(n * 0.618 + t * 0.05, 1.0));
                if (n % 2 == 0) cut[t] = std::floor(cut[t]) + 0.5; // through pixel centres
                r[t] = std::fmod(n * 0.37, 1.0);
                g[t] = std::fmod(n * 0.61, 1.0);
                b[t] = std::fmod(n * 0.13 + 0.01 * t, 1.0);
                x1[t] = kW * (0.4 + 0.02 * t);
            }
            s.tracks.emplace_back("x1", solids::fitFrames(0, x1));
            s.tracks.emplace_back("cut", solids::fitFrames(0, cut));
            s.tracks.emplace_back("r", solids::fitFrames(0, r));
            s.tracks.emplace_back("g", solids::fitFrames(0, g));
            s.tracks.emplace_back("b", solids::fitFrames(0, b));
            cells.push_back(s);
        }
        return cells;
    }();
    return out;
}

const volume::Cube& cube()
{
    static const volume::Cube c = [] {
        test::StaticClipOptions o;
        o.frames = kD;
        return test::staticClipCube(o);
    }();
    return c;
}

struct Case {
    std::unique_ptr<Procedural> video;
    std::vector<solids::CuttingSurface> cuts;
    std::unique_ptr<Style> style;
};

Case make(StyleKind kind)
{
    Case c;
    c.video = std::make_unique<Procedural>();
    Scene sc;
    sc.width = kW;
    sc.height = kH;
    sc.depth = kD;
    StyleParams p;
    p.style = kind;
    switch (kind) {
    case StyleKind::Paint:
        sc.solids = &worms();
        p.paint.importanceScale = 1; // no importance track
        break;
    case StyleKind::Voronoi: sc.solids = &fewWorms(); break;
    case StyleKind::Shards:
        c.cuts = lines(32);
        sc.lines = c.cuts;
        sc.video = c.video.get();
        p.shards.ring = 3;
        p.shards.timeJitter = 3;
        break;
    case StyleKind::Mosaic:
        sc.video = c.video.get();
        p.mosaic.ring = 3;
        break;
    case StyleKind::Tiles:
        sc.solids = &kdTree();
        p.tiles.depth = 4.5; // two levels blended, and the lines of both
        break;
    case StyleKind::Slice: sc.cube = &cube(); break;
    }
    c.style = makeStyle(p, sc);
    return c;
}

/// Draws the list with both back ends (ids on) and checks the thresholds, and
/// bit-identity on llvmpipe; returns the comparison.
test::Parity check(const DrawList& d, const std::string& what)
{
    render::RasterOptions ro;
    ro.idChannel = true;
    const Image cpu = render::Rasteriser().draw(d, ro);
    gl::DrawOptions go;
    go.idChannel = true;
    const Image gl = test::glRenderer().draw(d, go);
    const test::Parity p = test::compare(cpu, gl);
    EXPECT_EQ(p.pixels, std::size_t(kW) * kH) << what;
    EXPECT_LE(p.shareOver2(), 0.01) << what << ": " << p.text();
    EXPECT_GE(p.shareIdAgree(), 0.995) << what << ": " << p.text();
    if (test::isLlvmpipe()) {
        EXPECT_EQ(p.identical, p.pixels) << what << ": " << p.text();
    }
    std::cout << "[ parity ] " << what << ": " << p.text() << "\n";
    return p;
}

/// How many of a polygon layer's polygons cover each pixel, each drawn alone by the GL back
/// end (white over black).
std::vector<int> glCoverage(const PolygonLayer& layer)
{
    std::vector<int> count(std::size_t(kW) * kH, 0);
    for (const auto& p : layer.polygons) {
        DrawList d;
        d.width = kW;
        d.height = kH;
        d.background = {0, 0, 0};
        PolygonLayer one;
        one.polygons.push_back(p);
        Polygon& q = one.polygons.back();
        q.texture = q.texture2 = q.modulate.texture = -1;
        q.colour = {1, 1, 1};
        q.opacity = 1;
        d.layers.emplace_back(one);
        const Image img = test::glRenderer().draw(d);
        for (std::size_t i = 0; i < count.size(); ++i) count[i] += img.data[i * 4] > 0.5f;
    }
    return count;
}

volume::SliceGeometry oblique(double t)
{
    volume::CubeInfo dims;
    dims.width = kW;
    dims.height = kH;
    dims.depth = kD;
    return volume::resolvePlane(volume::PlaneSpec::pointNormal({kW / 2.0, kH / 2.0, t}, {0.02, 0.015, 1}), dims, kW, kH);
}

} // namespace

TEST(GlParity, PaintTimePlanes)
{
    auto c = make(StyleKind::Paint);
    for (double T : {2.0, 6.5}) check(c.style->frame(T), "paint, 6000 strokes, T " + std::to_string(T));
}

TEST(GlParity, VoronoiTimePlanesIdsAgree)
{
    auto c = make(StyleKind::Voronoi);
    for (double T : {3.0, 8.25}) {
        const DrawList d = c.style->frame(T);
        const auto p = check(d, "voronoi, 2000 cells, T " + std::to_string(T));
        EXPECT_GE(p.shareIdAgree(), 0.995);
    }
}

TEST(GlParity, ShardsTimePlanesCoverEveryPixelOnce)
{
    auto c = make(StyleKind::Shards);
    for (double T : {1.0, 7.5}) {
        const DrawList d = c.style->frame(T);
        check(d, "shards, 32 lines, T " + std::to_string(T));
        if (T != 7.5) continue; // coverage on one frame (each polygon is a draw)
        const auto cov = glCoverage(std::get<PolygonLayer>(d.layers.at(0)));
        std::size_t bad = 0;
        for (int n : cov) bad += n != 1;
        EXPECT_EQ(bad, 0u) << "T " << T << ": pixels covered other than once";
    }
}

TEST(GlParity, MosaicTimePlanes)
{
    auto c = make(StyleKind::Mosaic);
    for (double T : {0.0, 5.0}) check(c.style->frame(T), "mosaic, T " + std::to_string(T));
}

TEST(GlParity, TilesTimePlanesCoverEveryPixelOnce)
{
    auto c = make(StyleKind::Tiles);
    for (double T : {2.0, 9.0}) {
        const DrawList d = c.style->frame(T);
        check(d, "tiles, depth 4.5, T " + std::to_string(T));
        int layers = 0;
        for (const auto& l : d.layers)
            if (const auto* pl = std::get_if<PolygonLayer>(&l)) {
                ++layers;
                const auto cov = glCoverage(*pl);
                std::size_t bad = 0;
                for (int n : cov) bad += n != 1;
                EXPECT_EQ(bad, 0u) << "T " << T << " layer " << layers << ": pixels covered other than once";
            }
        EXPECT_EQ(layers, 2);
    }
}

TEST(GlParity, SliceTimePlanes)
{
    auto c = make(StyleKind::Slice);
    check(c.style->frame(4.0), "slice, T 4");
}

TEST(GlParity, EveryStyleOnAnObliquePlane)
{
    for (StyleKind k : {StyleKind::Paint, StyleKind::Voronoi, StyleKind::Shards, StyleKind::Mosaic, StyleKind::Tiles}) {
        auto c = make(k);
        DrawList d;
        c.style->frame(oblique(5.5), 5.5, d);
        check(d, std::string(toString(k)) + ", oblique plane");
    }
}
