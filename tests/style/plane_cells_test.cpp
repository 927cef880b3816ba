// Shards, mosaics and kd-tree tiles cut by planes that are not time planes (issue 11, item 3):
// every pixel takes exactly the id of the brute-force cell at its 3D point, none is left to
// the background; an x-t plane reads only the frames of its time span, each once; a time
// plane draws what frame(T) draws.
#include "style_fixtures.h"

#include <cubist/core/error.h>
#include <cubist/pipeline/frame_sources.h>
#include <cubist/solids/shards.h>
#include <cubist/style/ring.h>
#include <cubist/style/styles.h>
#include <cubist/volume/io.h>
#include <cubist/volume/plane.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

using namespace cubist;
using namespace cubist::style;
using namespace cubist::draw;

namespace {

constexpr int kW = 64, kH = 48, kD = 40;

/// Frames whose every texel holds the frame number; counts reads per frame.
class CountingFrames final : public FrameSource {
public:
    int width() const override { return kW; }
    int height() const override { return kH; }
    int frameCount() const override { return kD; }
    std::string name() const override { return "counting"; }
    TexturePtr read(int t) override
    {
        if (t < 0 || t >= kD) throw ValueError("frame out of range");
        auto x = std::make_shared<Texture>();
        x->width = kW;
        x->height = kH;
        x->channels = 3;
        x->data.assign(std::size_t(kW) * kH * 3, float(t));
        ++reads[t];
        return x;
    }
    std::map<int, int> reads;
    int total() const
    {
        int n = 0;
        for (const auto& r : reads) n += r.second;
        return n;
    }
};


Vec3 unitVec(Vec3 a)
{
    const double l = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    return {a[0] / l, a[1] / l, a[2] / l};
}

/// A 40 x 30 lattice of half-voxel pixels about `centre` on the plane with normal `n`: inside
/// the frame in x and y, inside the video in t.
volume::SliceGeometry planeThrough(Vec3 centre, Vec3 n, int PW = 40, int PH = 30, double spacing = 0.5)
{
    n = unitVec(n);
    const Vec3 a = std::abs(n[1]) < 0.9 ? Vec3{0, 1, 0} : Vec3{1, 0, 0};
    const Vec3 u = unitVec(cross(a, n)), v = unitVec(cross(n, u));
    volume::SliceGeometry g;
    g.width = PW;
    g.height = PH;
    g.du = {u[0] * spacing, u[1] * spacing, u[2] * spacing};
    g.dv = {v[0] * spacing, v[1] * spacing, v[2] * spacing};
    g.origin = {centre[0] - PW / 2.0 * g.du[0] - PH / 2.0 * g.dv[0], centre[1] - PW / 2.0 * g.du[1] - PH / 2.0 * g.dv[1],
                centre[2] - PW / 2.0 * g.du[2] - PH / 2.0 * g.dv[2]};
    return g;
}

volume::SliceGeometry timePlane(double t)
{
    volume::SliceGeometry g;
    g.width = kW;
    g.height = kH;
    g.origin = {-0.5, -0.5, t};
    g.du = {1, 0, 0};
    g.dv = {0, 1, 0};
    return g;
}

/// Three key-framed cutting lines; line 0 keeps its direction and moves at constant speed, so
/// its swept surface is a plane: -dy x + dx y + (dy vx - dx vy) t = const.
std::vector<solids::CuttingSurface> movingLines()
{
    std::vector<solids::CuttingSurface> ls(3);
    ls[0].keys = {{0, {20, 24}, {0.6, 0.8}}, {double(kD - 1), {20 + 0.5 * (kD - 1), 24 + 0.25 * (kD - 1)}, {0.6, 0.8}}};
    ls[1].keys = {{0, {32, 10}, {1, 0.1}}, {double(kD - 1), {30, 30}, {1, -0.3}}};
    ls[2].keys = {{5, {45, 24}, {-0.2, 1}}, {30, {40, 20}, {0.4, 1}}};
    return ls;
}

const PixelLayer& pixelsOf(const DrawList& d)
{
    EXPECT_EQ(d.layers.size(), 1u);
    return std::get<PixelLayer>(d.layers.at(0));
}

/// The oblique planes of the issue and one within 1e-6 of line 0's swept surface.
std::vector<volume::SliceGeometry> obliquePlanes()
{
    std::vector<volume::SliceGeometry> planes = {planeThrough({32, 24, 20}, {1, 0, 1}),
                                                 planeThrough({32, 24, 20}, {0.3, 1, 0.2})};
    const double dx = 0.6, dy = 0.8, vx = 0.5, vy = 0.25;
    const Vec3 n{-dy, dx, dy * vx - dx * vy};
    const double t = 20; // a point of the surface at t: the line's centre then
    planes.push_back(planeThrough({20 + vx * t, 24 + vy * t, t}, {n[0] + 1e-6, n[1], n[2] - 1e-6}));
    return planes;
}

void expectSameList(const DrawList& a, const DrawList& b)
{
    ASSERT_EQ(a.width, b.width);
    ASSERT_EQ(a.height, b.height);
    EXPECT_EQ(a.background, b.background);
    ASSERT_EQ(a.textures.size(), b.textures.size());
    for (std::size_t i = 0; i < a.textures.size(); ++i) EXPECT_EQ(a.textures[i]->data, b.textures[i]->data);
    ASSERT_EQ(a.layers.size(), b.layers.size());
    for (std::size_t k = 0; k < a.layers.size(); ++k) {
        ASSERT_EQ(a.layers[k].index(), b.layers[k].index());
        if (const auto* pa = std::get_if<PolygonLayer>(&a.layers[k])) {
            const auto& pb = std::get<PolygonLayer>(b.layers[k]);
            ASSERT_EQ(pa->polygons.size(), pb.polygons.size());
            for (std::size_t i = 0; i < pa->polygons.size(); ++i) {
                const Polygon &x = pa->polygons[i], &y = pb.polygons[i];
                EXPECT_EQ(x.id, y.id);
                EXPECT_EQ(x.vertices, y.vertices);
                EXPECT_EQ(x.texel, y.texel);
                EXPECT_EQ(x.colour, y.colour);
                EXPECT_EQ(x.opacity, y.opacity);
                EXPECT_EQ(x.texture, y.texture);
                EXPECT_EQ(x.texture2, y.texture2);
                EXPECT_EQ(x.mix, y.mix);
            }
        } else if (const auto* la = std::get_if<LineLayer>(&a.layers[k])) {
            const auto& lb = std::get<LineLayer>(b.layers[k]);
            ASSERT_EQ(la->lines.size(), lb.lines.size());
            for (std::size_t i = 0; i < la->lines.size(); ++i) {
                EXPECT_EQ(la->lines[i].x0, lb.lines[i].x0);
                EXPECT_EQ(la->lines[i].y1, lb.lines[i].y1);
                EXPECT_EQ(la->lines[i].opacity, lb.lines[i].opacity);
            }
        }
    }
}

Scene shardScene(FrameSource& video, const std::vector<solids::CuttingSurface>& lines)
{
    Scene sc;
    sc.width = kW;
    sc.height = kH;
    sc.depth = kD;
    sc.video = &video;
    sc.lines = lines;
    return sc;
}

/// Shards that read the video at the point itself: no zoom, no time offsets, no outline.
StyleParams plainShards()
{
    StyleParams p;
    p.style = style::StyleKind::Shards;
    p.shards.zoomJitter = 0;
    p.shards.timeJitter = 0;
    p.shards.outline = 0;
    return p;
}

} // namespace

TEST(PlaneShards, EveryPixelTakesTheShardAtItsPoint)
{
    CountingFrames video;
    const auto lines = movingLines();
    auto st = makeStyle(plainShards(), shardScene(video, lines));
    int plane = 0;
    for (const auto& g : obliquePlanes()) {
        DrawList d;
        st->frame(g, 0, d);
        const PixelLayer& l = pixelsOf(d);
        ASSERT_EQ(l.id.size(), std::size_t(g.width) * g.height);
        EXPECT_TRUE(l.opacity.empty()) << "a pixel left to the background, plane " << plane;
        std::map<std::uint32_t, int> seen;
        for (int j = 0; j < g.height; ++j)
            for (int i = 0; i < g.width; ++i) {
                const Vec3 P = g.pixelCenter(i, j);
                const std::size_t p = std::size_t(j) * g.width + i;
                const std::uint64_t id = solids::shardIdAt(lines, P[2], {P[0], P[1]});
                ASSERT_EQ(l.id[p], std::uint32_t(id & 0xffffff) + 1) << "plane " << plane << " pixel " << i << "," << j;
                ++seen[l.id[p]];
                // the video at the point: frame value t, linear between the frames around t
                EXPECT_NEAR(l.colour[p][0], P[2], 2e-5 * P[2]) << plane << " " << i << "," << j;
            }
        EXPECT_GE(seen.size(), 2u) << "plane " << plane << " meets one shard only: a weak test";
        ++plane;
    }
}

TEST(PlaneShards, NearlyParallelPlaneStraddlesTheSurface)
{
    // the plane within 1e-6 of line 0's surface: its pixels lie on both sides, and each takes
    // the side shardIdAt gives (checked above); here, both sides occur
    CountingFrames video;
    const auto lines = movingLines();
    auto st = makeStyle(plainShards(), shardScene(video, lines));
    const auto g = obliquePlanes()[2];
    DrawList d;
    st->frame(g, 0, d);
    const PixelLayer& l = pixelsOf(d);
    int left = 0, right = 0;
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) {
            const Vec3 P = g.pixelCenter(i, j);
            const bool bit = solids::shardIdAt(lines, P[2], {P[0], P[1]}) & 1;
            (bit ? left : right)++;
            EXPECT_EQ((l.id[std::size_t(j) * g.width + i] - 1) & 1, std::uint32_t(bit));
        }
    EXPECT_GT(left, 0);
    EXPECT_GT(right, 0);
}

TEST(PlaneShards, XtPlaneReadsOnlyTheFramesOfItsSpan)
{
    CountingFrames video;
    auto st = makeStyle(plainShards(), shardScene(video, movingLines()));
    volume::SliceGeometry g; // x across, t down: rows at t = 10.25 .. 19.25
    g.width = kW;
    g.height = 10;
    g.origin = {-0.5, 20, 9.75};
    g.du = {1, 0, 0};
    g.dv = {0, 0, 1};
    DrawList d;
    st->frame(g, 0, d);
    EXPECT_EQ(video.total(), 11); // frames 10 .. 20, each once
    for (const auto& r : video.reads) {
        EXPECT_GE(r.first, 10);
        EXPECT_LE(r.first, 20);
        EXPECT_EQ(r.second, 1) << r.first;
    }
    const PixelLayer& l = pixelsOf(d);
    for (int j = 0; j < g.height; ++j) EXPECT_NEAR(l.colour[std::size_t(j) * kW + 7][0], 10.25 + j, 1e-4);
    // with the default time jitter (4 frames, ring 8): only frames within the ring of the span
    CountingFrames video2;
    StyleParams p = plainShards();
    p.shards.timeJitter = 4;
    auto st2 = makeStyle(p, shardScene(video2, movingLines()));
    st2->frame(g, 0, d);
    for (const auto& r : video2.reads) {
        EXPECT_GE(r.first, 10 - 4 - 1);
        EXPECT_LE(r.first, 20 + 4 + 1);
        EXPECT_EQ(r.second, 1) << r.first;
    }
}

TEST(PlaneShards, TimePlaneDrawsWhatFrameDraws)
{
    CountingFrames video;
    StyleParams p; // defaults: jitter, outline
    p.style = style::StyleKind::Shards;
    auto st = makeStyle(p, shardScene(video, movingLines()));
    for (double t : {3.0, 12.5, 30.25}) {
        DrawList a;
        st->frame(timePlane(t), t, a);
        expectSameList(a, st->frame(t));
    }
}

TEST(PlaneShards, OutlineFollowsTheCuttingLines)
{
    CountingFrames video;
    const auto lines = movingLines();
    StyleParams p = plainShards();
    p.shards.outline = 1;
    p.shards.outlineColour = {-1, -1, -1}; // unmistakable
    auto st = makeStyle(p, shardScene(video, lines));
    const auto g = obliquePlanes()[0];
    DrawList d;
    st->frame(g, 0, d);
    const PixelLayer& l = pixelsOf(d);
    int on = 0;
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) {
            const Vec3 P = g.pixelCenter(i, j);
            double nearest = 1e9;
            for (const auto& line : lines) {
                solids::Point2 c, dir;
                line.at(P[2], c, dir);
                nearest = std::min(nearest, std::abs(dir[0] * (P[1] - c[1]) - dir[1] * (P[0] - c[0])));
            }
            const bool isLine = l.colour[std::size_t(j) * g.width + i][0] == -1;
            if (nearest > 0.5) {
                EXPECT_FALSE(isLine) << i << "," << j;
            }
            if (nearest < 0.49) {
                EXPECT_TRUE(isLine) << i << "," << j;
            }
            on += isLine;
        }
    EXPECT_GT(on, 0);
}

TEST(PlaneMosaic, EveryPixelTakesTheTileAtItsPoint)
{
    CountingFrames video;
    StyleParams p;
    p.style = style::StyleKind::Mosaic;
    p.mosaic.border = 0;
    Scene sc;
    sc.width = kW;
    sc.height = kH;
    sc.depth = kD;
    sc.video = &video;
    auto st = makeStyle(p, sc);
    std::vector<solids::CuttingSurface> grid; // the mosaic's lines, as the style makes them
    for (int i = 1; i < p.mosaic.cols; ++i) {
        solids::CuttingSurface l;
        l.keys.push_back({0, {kW * double(i) / p.mosaic.cols, kH / 2.0}, {0, 1}});
        grid.push_back(l);
    }
    for (int j = 1; j < p.mosaic.rows; ++j) {
        solids::CuttingSurface l;
        l.keys.push_back({0, {kW / 2.0, kH * double(j) / p.mosaic.rows}, {1, 0}});
        grid.push_back(l);
    }
    for (const auto& g : obliquePlanes()) {
        DrawList d;
        st->frame(g, 0, d);
        const PixelLayer& l = pixelsOf(d);
        EXPECT_TRUE(l.opacity.empty());
        std::map<std::uint32_t, int> seen;
        for (int j = 0; j < g.height; ++j)
            for (int i = 0; i < g.width; ++i) {
                const Vec3 P = g.pixelCenter(i, j);
                const std::uint64_t id = solids::shardIdAt(grid, P[2], {P[0], P[1]});
                ASSERT_EQ(l.id[std::size_t(j) * g.width + i], std::uint32_t(id) + 1) << i << "," << j;
                ++seen[l.id[std::size_t(j) * g.width + i]];
            }
        EXPECT_GE(seen.size(), 2u);
    }
    for (double t : {4.0, 17.5}) {
        DrawList a;
        st->frame(timePlane(t), t, a);
        expectSameList(a, st->frame(t));
    }
}

TEST(PlaneMosaic, BorderOnTheGridLines)
{
    CountingFrames video;
    StyleParams p;
    p.style = style::StyleKind::Mosaic;
    p.mosaic.border = 2;
    p.mosaic.borderColour = {-1, -1, -1};
    Scene sc;
    sc.width = kW;
    sc.height = kH;
    sc.depth = kD;
    sc.video = &video;
    auto st = makeStyle(p, sc);
    const auto g = obliquePlanes()[1];
    DrawList d;
    st->frame(g, 0, d);
    const PixelLayer& l = pixelsOf(d);
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) {
            const Vec3 P = g.pixelCenter(i, j);
            double nearest = 1e9;
            for (int c = 1; c < p.mosaic.cols; ++c) nearest = std::min(nearest, std::abs(P[0] - kW * double(c) / p.mosaic.cols));
            for (int r = 1; r < p.mosaic.rows; ++r) nearest = std::min(nearest, std::abs(P[1] - kH * double(r) / p.mosaic.rows));
            const bool isLine = l.colour[std::size_t(j) * g.width + i][0] == -1;
            if (nearest > 1.01) {
                EXPECT_FALSE(isLine) << i << "," << j;
            }
            if (nearest < 0.99) {
                EXPECT_TRUE(isLine) << i << "," << j;
            }
        }
}

namespace {

/// A depth-3 kd-tree over 64 x 48 x 40 whose cuts move with t (the root's linearly:
/// x = 30 + 0.3 t), each leaf its own colour.
std::vector<solids::Solid> kdTree()
{
    auto cut = [](std::size_t n, double t) {
        switch (n) {
        case 1: return 30 + 0.3 * t;
        case 2: return 20 + 0.2 * t;
        case 3: return 26 - 0.1 * t;
        case 4: return 15 + 0.1 * t;
        case 5: return 40 + 0.05 * t * t / 10;
        case 6: return 12.0;
        default: return 50 - 0.2 * t;
        }
    };
    std::vector<solids::Solid> cells;
    for (std::size_t n = 2; n < 16; ++n) {
        solids::Solid s;
        s.kind = solids::SolidKind::KdCell;
        s.id = n;
        s.t0 = 0;
        s.t1 = kD - 1;
        auto track = [&](const char* name, const std::function<double(double)>& f) {
            std::vector<double> v;
            for (int t = 0; t < kD; ++t) v.push_back(f(t));
            s.tracks.emplace_back(name, solids::fitFrames(0, v));
        };
        track("r", [n](double) { return 0.05 * double(n); });
        track("g", [n](double t) { return 0.01 * double(n) + 0.001 * t; });
        track("b", [](double) { return 0.5; });
        if (n == 2) track("x1", [&](double t) { return cut(1, t); });
        if (n < 8) track("cut", [&, n](double t) { return cut(n, t); });
        cells.push_back(std::move(s));
    }
    return cells;
}

/// The brute-force descent: the leaf at depth `depth` holding (x, y) at t.
std::size_t leafAt(const std::vector<solids::Solid>& cells, int depth, double x, double y, double t)
{
    std::array<double, 4> r{0, 0, double(kW), double(kH)};
    std::size_t n = 1;
    for (int level = 0; level < depth; ++level) {
        const int axis = level % 2;
        const double raw = n == 1 ? cells[0].track("x1").at(t) : cells[n - 2].track("cut").at(t);
        const double c = std::clamp(raw, r[axis], r[axis + 2]);
        const bool low = (axis == 0 ? x : y) < c;
        (low ? r[axis + 2] : r[axis]) = c;
        n = low ? 2 * n : 2 * n + 1;
    }
    return n;
}

} // namespace

TEST(PlaneTiles, EveryPixelTakesTheLeafAtItsPoint)
{
    const auto cells = kdTree();
    StyleParams p;
    p.style = style::StyleKind::Tiles;
    p.tiles.depth = 3;
    p.tiles.lineWidth = 0;
    auto st = makeStyle(p, test::sceneOf(cells, kW, kH, kD));
    auto planes = obliquePlanes();
    // and one within 1e-6 of the root's cut surface x - 0.3 t = 30
    planes.push_back(planeThrough({36, 24, 20}, {1 + 1e-6, 1e-6, -0.3}));
    int plane = 0;
    for (const auto& g : planes) {
        DrawList d;
        st->frame(g, 0, d);
        const PixelLayer& l = pixelsOf(d);
        EXPECT_TRUE(l.opacity.empty()) << plane;
        std::map<std::uint32_t, int> seen;
        for (int j = 0; j < g.height; ++j)
            for (int i = 0; i < g.width; ++i) {
                const Vec3 P = g.pixelCenter(i, j);
                const std::size_t n = leafAt(cells, 3, P[0], P[1], P[2]);
                const std::size_t p = std::size_t(j) * g.width + i;
                ASSERT_EQ(l.id[p], std::uint32_t(n - 2) + 1) << plane << " " << i << "," << j; // 1 + index of cell n
                EXPECT_EQ(l.colour[p][0], float(cells[n - 2].track("r").at(P[2])));
                EXPECT_EQ(l.colour[p][1], float(cells[n - 2].track("g").at(P[2])));
                ++seen[l.id[p]];
            }
        EXPECT_GE(seen.size(), 2u) << plane;
        ++plane;
    }
}

TEST(PlaneTiles, TimePlaneDrawsWhatFrameDraws)
{
    const auto cells = kdTree();
    StyleParams p;
    p.style = style::StyleKind::Tiles;
    p.tiles.depth = 2.4; // a blended level and fading lines
    auto st = makeStyle(p, test::sceneOf(cells, kW, kH, kD));
    for (double t : {0.0, 9.5, 33.0}) {
        DrawList a;
        st->frame(timePlane(t), t, a);
        expectSameList(a, st->frame(t));
    }
}

TEST(PlaneTiles, LinesOnTheCutsOfTheAncestors)
{
    const auto cells = kdTree();
    StyleParams p;
    p.style = style::StyleKind::Tiles;
    p.tiles.depth = 1;
    p.tiles.lineWidth = 2;
    p.tiles.lineColour = {-1, -1, -1};
    auto st = makeStyle(p, test::sceneOf(cells, kW, kH, kD));
    const auto g = obliquePlanes()[0];
    DrawList d;
    st->frame(g, 0, d);
    const PixelLayer& l = pixelsOf(d);
    int on = 0;
    for (int j = 0; j < g.height; ++j)
        for (int i = 0; i < g.width; ++i) {
            const Vec3 P = g.pixelCenter(i, j);
            const double dist = std::abs(P[0] - (30 + 0.3 * P[2])); // depth 1: the root's cut only
            const bool isLine = l.colour[std::size_t(j) * g.width + i][0] == -1;
            if (dist > 1.01) {
                EXPECT_FALSE(isLine) << i << "," << j;
            }
            if (dist < 0.99) {
                EXPECT_TRUE(isLine) << i << "," << j;
            }
            on += isLine;
        }
    EXPECT_GT(on, 0);
}

namespace {

/// A source that can only read whole frames: readRegion is FrameSource's default.
class WholeFrames final : public FrameSource {
public:
    explicit WholeFrames(FrameSource& s) : mS(s) {}
    int width() const override { return mS.width(); }
    int height() const override { return mS.height(); }
    int frameCount() const override { return mS.frameCount(); }
    std::string name() const override { return mS.name(); }
    TexturePtr read(int t) override { return mS.read(t); }

private:
    FrameSource& mS;
};

void expectRegionOfFrame(FrameSource& s, int t, int x0, int y0, int x1, int y1)
{
    std::vector<float> r;
    s.readRegion(t, x0, y0, x1, y1, r);
    const TexturePtr f = s.read(t);
    ASSERT_EQ(r.size(), std::size_t(x1 - x0) * (y1 - y0) * 3);
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x)
            for (int c = 0; c < 3; ++c)
                ASSERT_EQ(r[(std::size_t(y - y0) * (x1 - x0) + (x - x0)) * 3 + c], f->data[(std::size_t(y) * f->width + x) * 3 + c])
                    << s.name() << " frame " << t << " texel " << x << "," << y;
}

const volume::Cube& clipCube()
{
    static const volume::Cube cube = [] {
        volume::LoadOptions lo;
        lo.frames = {0, 23};
        return volume::loadCube(std::string(CUBIST_SOURCE_DIR) + "/data-samples/box_320x240_150f.mp4", lo);
    }();
    return cube;
}

} // namespace

TEST(PlaneShardsFrames, RegionsAreTheTexelsOfTheFrame)
{
    const volume::Cube& cube = clipCube();
    auto fromCube = pipeline::cubeFrames(cube);
    WholeFrames whole(*fromCube);
    const std::string vdb = testing::TempDir() + "/cubist_plane_regions.vdb";
    volume::saveVdb(cube, vdb);
    auto fromVdb = pipeline::fileFrames(vdb);
    const std::string seq = std::string(CUBIST_SOURCE_DIR) + "/data-samples/moving_square";
    auto fromSeq = pipeline::fileFrames(seq);
    for (FrameSource* s : {static_cast<FrameSource*>(fromCube.get()), static_cast<FrameSource*>(&whole), fromVdb.get()})
        for (int t : {0, 7, 8, 23, 3}) {
            expectRegionOfFrame(*s, t, 0, 0, 320, 240);
            expectRegionOfFrame(*s, t, 5, 3, 6, 4);       // one texel inside a leaf
            expectRegionOfFrame(*s, t, 7, 230, 170, 240); // across leaves, to the bottom edge
            expectRegionOfFrame(*s, t, 313, 0, 320, 17);
        }
    for (int t : {0, 9, 15, 4}) expectRegionOfFrame(*fromSeq, t, 1, 2, fromSeq->width() - 3, fromSeq->height() - 1);
    std::vector<float> r;
    EXPECT_THROW(fromCube->readRegion(24, 0, 0, 1, 1, r), ValueError);
    EXPECT_THROW(fromCube->readRegion(0, 3, 0, 3, 1, r), ValueError);   // empty
    EXPECT_THROW(fromCube->readRegion(0, 0, 0, 321, 1, r), ValueError); // outside
    EXPECT_THROW(fromVdb->readRegion(0, -1, 0, 1, 1, r), ValueError);
    EXPECT_THROW(whole.readRegion(0, 0, 239, 1, 241, r), ValueError);
}

TEST(PlaneShardsFrames, CutsReadingRegionsEqualCutsReadingWholeFrames)
{
    // default shards (zoom and time jitter, outline) and a mosaic (rotation, zoom): the texels a
    // cut reads through regions are those of whole frames, so every pixel is bit-identical
    const volume::Cube& cube = clipCube();
    auto fromCube = pipeline::cubeFrames(cube);
    WholeFrames whole(*fromCube);
    std::vector<solids::CuttingSurface> lines(3);
    lines[0].keys = {{0, {100, 120}, {0.6, 0.8}}, {23, {200, 140}, {0.6, 0.8}}};
    lines[1].keys = {{0, {160, 40}, {1, 0.1}}, {23, {150, 200}, {1, -0.3}}};
    lines[2].keys = {{2, {250, 120}, {-0.2, 1}}, {20, {220, 100}, {0.4, 1}}};
    std::vector<StyleParams> params(2);
    params[0].style = style::StyleKind::Shards;
    params[0].shards.ring = 4;
    params[0].shards.zoomJitter = 0.3;
    params[1].style = style::StyleKind::Mosaic;
    params[1].mosaic.ring = 4;
    params[1].mosaic.rotateJitter = 20;
    params[1].mosaic.zoomJitter = 0.3;
    params[1].mosaic.timeJitter = 2;
    std::vector<volume::SliceGeometry> planes = {planeThrough({160, 120, 11}, {1, 0, 1}, 200, 150, 1.3),
                                                 planeThrough({160, 120, 11}, {0.3, 1, 0.2}, 200, 150, 1.3)};
    volume::SliceGeometry xt; // x across, t down
    xt.width = 320;
    xt.height = 20;
    xt.origin = {-0.5, 117.3, 1.6};
    xt.du = {1, 0, 0};
    xt.dv = {0, 0, 1};
    planes.push_back(xt);
    for (const StyleParams& p : params) {
        Scene a, b;
        a.width = b.width = 320;
        a.height = b.height = 240;
        a.depth = b.depth = 24;
        a.lines = b.lines = lines;
        a.video = fromCube.get();
        b.video = &whole;
        auto sa = makeStyle(p, a), sb = makeStyle(p, b);
        int k = 0;
        for (const auto& g : planes) {
            DrawList da, db;
            sa->frame(g, 0, da);
            sb->frame(g, 0, db);
            const PixelLayer &la = pixelsOf(da), &lb = pixelsOf(db);
            EXPECT_EQ(la.id, lb.id) << toString(p.style) << " plane " << k;
            EXPECT_EQ(la.opacity, lb.opacity) << toString(p.style) << " plane " << k;
            ASSERT_EQ(la.colour.size(), lb.colour.size());
            int differ = 0;
            for (std::size_t i = 0; i < la.colour.size(); ++i) differ += la.colour[i] != lb.colour[i];
            EXPECT_EQ(differ, 0) << toString(p.style) << " plane " << k;
            ++k;
        }
    }
}

namespace {

/// Frames whose texel (x, y) of frame t is (x, y, t): bilinear sampling gives back the point.
class RampFrames final : public FrameSource {
public:
    int width() const override { return kW; }
    int height() const override { return kH; }
    int frameCount() const override { return kD; }
    std::string name() const override { return "ramp"; }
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
                p[0] = float(i);
                p[1] = float(j);
                p[2] = float(t);
            }
        return x;
    }
};

} // namespace

TEST(PlaneShardsFrames, CutReadsTheVideoAtThePoint)
{
    // each frame is read only in the box its pixels touch: every pixel still finds its texels
    RampFrames video;
    auto st = makeStyle(plainShards(), shardScene(video, movingLines()));
    auto planes = obliquePlanes();
    volume::SliceGeometry xt; // x across, t down
    xt.width = kW;
    xt.height = 12;
    xt.origin = {-0.5, 20.3, 9.75};
    xt.du = {1, 0, 0};
    xt.dv = {0, 0, 1.5};
    planes.push_back(xt);
    planes.push_back(planeThrough({32, 24, 20}, {0.3, 1, 0.2}, 120, 90, 0.4)); // reaches the frame's edges
    int k = 0;
    for (const auto& g : planes) {
        DrawList d;
        st->frame(g, 0, d);
        const PixelLayer& l = pixelsOf(d);
        for (int j = 0; j < g.height; ++j)
            for (int i = 0; i < g.width; ++i) {
                const Vec3 P = g.pixelCenter(i, j);
                if (P[0] < 0 || P[0] > kW || P[1] < 0 || P[1] > kH) continue;
                const Rgb& c = l.colour[std::size_t(j) * g.width + i];
                EXPECT_NEAR(c[0], std::clamp(P[0] - 0.5, 0.0, kW - 1.0), 1e-4) << "plane " << k << " " << i << "," << j;
                EXPECT_NEAR(c[1], std::clamp(P[1] - 0.5, 0.0, kH - 1.0), 1e-4) << "plane " << k << " " << i << "," << j;
                EXPECT_NEAR(c[2], std::clamp(P[2], 0.0, kD - 1.0), 1e-4) << "plane " << k << " " << i << "," << j;
            }
        ++k;
    }
}

TEST(PlaneShardsFrames, OneShardIsTheFaceOfTheArrangement)
{
    // solids::shardAt (what a cut computes for the shards its pixels show) gives shardsAt's faces
    // bit for bit, and nothing for a code shardsAt has no face of
    const auto lines = movingLines();
    for (double t : {0.0, 7.25, 19.5, 33.0}) {
        const auto all = solids::shardsAt(lines, kW, kH, t);
        ASSERT_GE(all.size(), 4u);
        for (const auto& f : all) {
            solids::ShardPolygon one;
            ASSERT_TRUE(solids::shardAt(lines, kW, kH, t, f.id, one)) << t << " " << f.id;
            EXPECT_EQ(one.id, f.id);
            EXPECT_EQ(one.vertices, f.vertices);
            EXPECT_EQ(one.edgeLine, f.edgeLine);
            EXPECT_EQ(one.area, f.area);
        }
        for (std::uint64_t id = 0; id < 8; ++id) {
            const bool present = std::any_of(all.begin(), all.end(), [&](const auto& f) { return f.id == id; });
            solids::ShardPolygon one;
            EXPECT_EQ(solids::shardAt(lines, kW, kH, t, id, one), present) << t << " " << id;
        }
        solids::ShardPolygon one;
        EXPECT_FALSE(solids::shardAt(lines, kW, kH, t, 8, one)); // a bit beyond the three lines
    }
}
