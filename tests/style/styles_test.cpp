#include "style_fixtures.h"

#include <cubist/core/error.h>
#include <cubist/draw/brushes.h>
#include <cubist/pipeline/assets.h>
#include <cubist/pipeline/frame_sources.h>
#include <cubist/style/ring.h>
#include <cubist/style/styles.h>
#include <cubist/volume/io.h>

#include <gtest/gtest.h>
#include <openvdb/openvdb.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>

using namespace cubist;
using namespace cubist::style;
using namespace cubist::draw;
using namespace cubist::pipeline;
using cubist::test::sceneOf;
using cubist::test::worm;

namespace {

/// Frames whose every texel holds the frame number: which frame a texture came from is visible.
class CountingSource final : public FrameSource {
public:
    explicit CountingSource(int n, int w = 8, int h = 6, std::string name = "counting") : mN(n), mW(w), mH(h), mName(std::move(name)) {}
    int width() const override { return mW; }
    int height() const override { return mH; }
    int frameCount() const override { return mN; }
    std::string name() const override { return mName; }
    TexturePtr read(int t) override
    {
        if (t < 0 || t >= mN) throw ValueError("frame out of range");
        auto x = std::make_shared<Texture>();
        x->width = mW;
        x->height = mH;
        x->channels = 3;
        x->data.assign(std::size_t(mW) * mH * 3, float(t));
        x->name = mName;
        ++reads;
        return x;
    }
    int reads = 0;

private:
    int mN, mW, mH;
    std::string mName;
};

/// A shards scene over a video's frames: `lines` cutting lines, the first vertical through the
/// centre, the others fanned out across the frame.
Scene shardScene(FrameSource& video, int lines = 1)
{
    Scene sc;
    sc.width = video.width();
    sc.height = video.height();
    sc.depth = video.frameCount();
    sc.video = &video;
    for (int i = 0; i < lines; ++i) {
        solids::CuttingSurface l;
        if (lines == 1)
            l.keys.push_back({0, {sc.width / 2.0, sc.height / 2.0}, {0, 1}});
        else
            l.keys.push_back({0, {5.0 + 9 * i, 24}, {0.2 * (i - 2.5), 1}});
        sc.lines.push_back(l);
    }
    return sc;
}

const SpriteLayer& spritesOf(const DrawList& d) { return std::get<SpriteLayer>(d.layers.at(0)); }

} // namespace

TEST(FrameRing, NeverHoldsMoreThanTwoNPlusOne)
{
    CountingSource src(40);
    FrameRing ring(src, 3);
    for (int c : {0, 1, 2, 10, 11, 30, 39, 20, 5, 5, 6}) {
        ring.centre(c);
        for (int dt = -5; dt <= 5; ++dt) {
            const auto t = ring.at(c + dt);
            const int expect = std::clamp(std::clamp(c + dt, c - 3, c + 3), 0, 39);
            EXPECT_EQ(t->data[0], float(expect)) << c << " " << dt;
            EXPECT_LE(ring.held(), 7);
        }
    }
    EXPECT_LE(ring.peakHeld(), 7);
    EXPECT_EQ(ring.peakHeld(), 7);
    // advancing by one frame loads one new frame
    ring.centre(20);
    for (int dt = -3; dt <= 3; ++dt) ring.at(20 + dt);
    const auto before = ring.loads();
    ring.centre(21);
    for (int dt = -3; dt <= 3; ++dt) ring.at(21 + dt);
    EXPECT_EQ(ring.loads() - before, 1);
}

TEST(FrameRing, RejectsARingLargerThanTheVideo)
{
    CountingSource src(6);
    EXPECT_THROW(FrameRing(src, 3), ValueError); // 7 frames > 6
    EXPECT_NO_THROW(FrameRing(src, 2));
    EXPECT_THROW(FrameRing(src, -1), ValueError);
}

TEST(Paint, StrokesFollowTheirSolids)
{
    std::vector<solids::Solid> s = {worm(1, 0, 19, [](double t) { return std::array<double, 2>{10 + t, 20}; })};
    StyleParams p;
    p.paint.importanceScale = 1;
    p.paint.sizeJitter = 0;
    auto st = makeStyle(p, sceneOf(s));
    const auto d = st->frame(5);
    ASSERT_EQ(spritesOf(d).sprites.size(), 1u);
    const Sprite& sp = spritesOf(d).sprites[0];
    EXPECT_NEAR(sp.cx, 15, 1e-4);
    EXPECT_NEAR(sp.cy, 20, 1e-4);
    EXPECT_NEAR(std::hypot(sp.ux, sp.uy), p.paint.length / 2, 1e-4);
    EXPECT_NEAR(std::hypot(sp.vx, sp.vy), p.paint.width / 2, 1e-4);
    EXPECT_EQ(sp.id, 1u); // 1 + the solid's index
    EXPECT_FLOAT_EQ(sp.colour[0], 0.5f);
    // absent outside its interval
    EXPECT_TRUE(spritesOf(st->frame(25)).sprites.empty());
}

TEST(Paint, TimeRemappingAndShiftsMoveWhatTheyShould)
{
    std::vector<solids::Solid> s = {worm(1, 0, 19, [](double t) { return std::array<double, 2>{10 + t, 20}; })};
    StyleParams p;
    p.paint.importanceScale = 1;
    p.paint.sizeJitter = 0;
    p.time.keys = {{0, 0}, {4, 8}, {8, 8}, {12, 4}}; // double speed, hold, reverse
    auto st = makeStyle(p, sceneOf(s));
    EXPECT_NEAR(spritesOf(st->frame(2)).sprites[0].cx, 14, 1e-4);
    EXPECT_NEAR(spritesOf(st->frame(6)).sprites[0].cx, 18, 1e-4);
    EXPECT_NEAR(spritesOf(st->frame(10)).sprites[0].cx, 16, 1e-4);

    StyleParams q;
    q.paint.importanceScale = 1;
    q.paint.sizeJitter = 0;
    q.transform.timeShift = 3;
    q.transform.translate = {5, -2};
    auto sh = makeStyle(q, sceneOf(s));
    const Sprite a = spritesOf(sh->frame(4)).sprites[0];
    EXPECT_NEAR(a.cx, 10 + 7 + 5, 1e-4); // sampled at t = 7, moved by (5, -2)
    EXPECT_NEAR(a.cy, 18, 1e-4);

    // rotation by 90 degrees about the frame centre (32, 24) turns the stroke with it
    StyleParams r;
    r.paint.importanceScale = 1;
    r.paint.sizeJitter = 0;
    r.transform.rotate = 90;
    auto ro = makeStyle(r, sceneOf(s));
    const Sprite b = spritesOf(ro->frame(0)).sprites[0];
    EXPECT_NEAR(b.cx, 32 + 4, 1e-3); // (10, 20) - (32, 24) = (-22, -4) -> (4, -22)
    EXPECT_NEAR(b.cy, 24 - 22, 1e-3);
    EXPECT_NEAR(b.ux, 0, 1e-3);
    EXPECT_NEAR(std::abs(b.uy), p.paint.length / 2, 1e-3);
}

TEST(Paint, StrokesBornInsideTheVideoFadeIn)
{
    std::vector<solids::Solid> s = {worm(1, 5, 15, [](double) { return std::array<double, 2>{30, 20}; })};
    StyleParams p;
    p.paint.importanceScale = 1;
    p.paint.fadeFrames = 4;
    auto st = makeStyle(p, sceneOf(s));
    EXPECT_TRUE(spritesOf(st->frame(5)).sprites.empty()); // opacity 0 at birth
    EXPECT_NEAR(spritesOf(st->frame(6)).sprites[0].opacity, 0.25, 1e-6);
    EXPECT_NEAR(spritesOf(st->frame(9)).sprites[0].opacity, 1.0, 1e-6);
    EXPECT_NEAR(spritesOf(st->frame(13)).sprites[0].opacity, 0.5, 1e-6);
    // a worm that spans the whole video does not fade
    std::vector<solids::Solid> all = {worm(1, 0, 19, [](double) { return std::array<double, 2>{30, 20}; })};
    auto st2 = makeStyle(p, sceneOf(all));
    EXPECT_NEAR(spritesOf(st2->frame(0)).sprites[0].opacity, 1.0, 1e-6);
}

TEST(Paint, AnticipationStretchesAlongTheMotion)
{
    std::vector<solids::Solid> s = {worm(1, 0, 19, [](double t) { return std::array<double, 2>{10 + 2 * t, 20}; }, {0.5, 0.5, 0.5}, M_PI / 2)};
    StyleParams p;
    p.paint.importanceScale = 1;
    p.paint.sizeJitter = 0;
    p.paint.stretch = 3; // 3 px per px/frame: 6 px ahead
    auto st = makeStyle(p, sceneOf(s));
    const Sprite a = spritesOf(st->frame(5)).sprites[0];
    EXPECT_NEAR(a.cx, 20 + 3, 1e-3); // centre moves half the stretch forward
    // the stroke (vertical) grows across x by 6 px: its x-extent is |ux| + |vx|
    EXPECT_NEAR(std::abs(a.ux) + std::abs(a.vx), p.paint.width / 2 + 3, 1e-3);
}

TEST(Paint, SmallStrokesWhereImportanceIsHigh)
{
    std::vector<solids::Solid> s = {
        worm(1, 0, 19, [](double) { return std::array<double, 2>{10, 10}; }, {1, 1, 1}, 0, 0.0),
        worm(2, 0, 19, [](double) { return std::array<double, 2>{40, 10}; }, {1, 1, 1}, 0, 1.0)};
    StyleParams p;
    p.paint.importanceScale = 0.5;
    p.paint.sizeJitter = 0;
    auto st = makeStyle(p, sceneOf(s));
    const auto d = st->frame(3);
    ASSERT_EQ(spritesOf(d).sprites.size(), 2u);
    for (const auto& sp : spritesOf(d).sprites) {
        const double len = 2 * std::hypot(sp.ux, sp.uy);
        EXPECT_NEAR(len, sp.id == 1 ? p.paint.length : p.paint.length / 2, 1e-3);
    }
}

TEST(Paint, FractionDrawsAStableSubset)
{
    std::vector<solids::Solid> s;
    for (int i = 0; i < 400; ++i) s.push_back(worm(i, 0, 19, [i](double) { return std::array<double, 2>{double(i % 60), double(i / 60 * 6)}; }));
    StyleParams p;
    p.paint.importanceScale = 1;
    p.paint.fraction = 0.25;
    auto st = makeStyle(p, sceneOf(s));
    const auto a = spritesOf(st->frame(2)).sprites, b = spritesOf(st->frame(9)).sprites;
    EXPECT_GT(a.size(), 60u);
    EXPECT_LT(a.size(), 140u);
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].id, b[i].id); // the same strokes every frame
}

TEST(Styles, NeedWhatTheInputLacks)
{
    std::vector<solids::Solid> none;
    StyleParams p;
    p.paint.importanceScale = 1;
    EXPECT_THROW(makeStyle(p, sceneOf(none)), ValueError); // zero solids
    std::vector<solids::Solid> cells(1);
    cells[0].kind = solids::SolidKind::KdCell;
    cells[0].id = 2;
    try {
        makeStyle(p, sceneOf(cells));
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("worm"), std::string::npos) << e.what();
    }
    // orientation "track" on worms without one, importance scaling without an importance track
    auto w = worm(1, 0, 5, [](double) { return std::array<double, 2>{1, 1}; });
    w.tracks.erase(w.tracks.begin() + 5); // orientation
    std::vector<solids::Solid> ws = {w};
    EXPECT_THROW(makeStyle(p, sceneOf(ws)), ValueError);
    StyleParams q;
    q.paint.orientation = StrokeOrientation::Motion;
    EXPECT_THROW(makeStyle(q, sceneOf(ws)), ValueError); // importance_scale 0.5 needs importance
    q.paint.importanceScale = 1;
    EXPECT_NO_THROW(makeStyle(q, sceneOf(ws)));
    // A missing atlas image: the pipeline, which reads it, says the file is missing; a style
    // (which opens no file, issue 11) says it was not handed over.
    q.paint.atlas = {"/nonexistent/brush.png"};
    try {
        loadStyleTextures(q);
        FAIL();
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("/nonexistent/brush.png"), std::string::npos);
    }
    try {
        makeStyle(q, sceneOf(ws));
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("paint.atlas \"/nonexistent/brush.png\": the image was not loaded"),
                  std::string::npos) << e.what();
    }
    // tiles deeper than the kd-tree, shards without lines or video
    StyleParams t;
    t.style = style::StyleKind::Tiles;
    EXPECT_THROW(makeStyle(t, sceneOf(ws)), ValueError);
    StyleParams sh;
    sh.style = style::StyleKind::Shards;
    EXPECT_THROW(makeStyle(sh, sceneOf(ws)), ValueError);
    StyleParams sl;
    sl.style = style::StyleKind::Slice;
    EXPECT_THROW(makeStyle(sl, sceneOf(ws)), ValueError);
}

TEST(Shards, TimeOffsetsComeFromTheRing)
{
    CountingSource src(30, 64, 48);
    Scene sc = shardScene(src);
    StyleParams p;
    p.style = style::StyleKind::Shards;
    p.shards.ring = 2;
    p.shards.timeJitter = 0;
    p.shards.zoomJitter = 0;
    p.shards.timeOffset = 1;
    p.shards.outline = 0;
    auto st = makeStyle(p, sc);
    const auto d = st->frame(10);
    const auto& polys = std::get<PolygonLayer>(d.layers[0]).polygons;
    ASSERT_EQ(polys.size(), 2u);
    for (const auto& q : polys) EXPECT_EQ(d.textures[q.texture]->data[0], 11.0f);
    p.shards.timeOffset = 5; // beyond the ring: held at its edge
    auto st2 = makeStyle(p, sc);
    const auto d2 = st2->frame(10);
    for (const auto& q : std::get<PolygonLayer>(d2.layers[0]).polygons) EXPECT_EQ(d2.textures[q.texture]->data[0], 12.0f);
    p.shards.ring = 20; // 41 frames > 30
    EXPECT_THROW(makeStyle(p, sc), ValueError);
}

TEST(Brushes, BuiltinMasksAreDeterministicCoverage)
{
    const auto a = builtinBrushes(), b = builtinBrushes();
    ASSERT_EQ(a.size(), 4u);
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i]->data, b[i]->data);
        float lo = 1, hi = 0;
        for (float v : a[i]->data) {
            lo = std::min(lo, v);
            hi = std::max(hi, v);
        }
        EXPECT_GE(lo, 0.0f);
        EXPECT_LE(hi, 1.0f);
        EXPECT_GT(hi, 0.5f) << a[i]->name;                           // something is painted
        EXPECT_LT(a[i]->data[0], 0.05f) << a[i]->name;                // corners are clear
    }
    EXPECT_THROW(builtinTexture("marble"), ValueError);
    EXPECT_EQ(textureByName("none"), nullptr);
    EXPECT_THROW(loadMask("/nonexistent.png"), IoError);
    const std::string junk = testing::TempDir() + "/cubist_junk_brush.png";
    { std::ofstream(junk) << "not a png at all"; }
    try {
        loadMask(junk);
        FAIL();
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find(junk), std::string::npos) << e.what();
    }
}

TEST(Brushes, ShippedMasksMatchTheGenerator)
{
    const auto b = builtinBrushes();
    for (const auto& m : b) {
        const auto f = loadMask(std::string(CUBIST_SOURCE_DIR) + "/data-samples/brushes/" + m->name + ".png");
        ASSERT_EQ(f->width, m->width);
        ASSERT_EQ(f->height, m->height);
        for (std::size_t i = 0; i < f->data.size(); ++i) ASSERT_NEAR(f->data[i], m->data[i], 0.5 / 255 + 1e-6) << m->name;
    }
}

TEST(Shards, TwoVideosFillDifferentShards)
{
    CountingSource a(30, 64, 48, "a"), b(30, 64, 48, "b");
    Scene sc = shardScene(a, 6);
    sc.videoB = &b;
    StyleParams p;
    p.style = style::StyleKind::Shards;
    p.shards.ring = 2;
    p.shards.timeJitter = 0;
    for (double share : {0.0, 0.5, 1.0}) {
        p.shards.fractionB = share;
        auto st = makeStyle(p, sc);
        const auto d = st->frame(10);
        int fromB = 0, total = 0;
        for (const auto& q : std::get<PolygonLayer>(d.layers[0]).polygons) {
            fromB += d.textures[q.texture]->name == "b";
            ++total;
        }
        EXPECT_EQ(total, 7);
        if (share == 0) {
            EXPECT_EQ(fromB, 0);
        }
        if (share == 1) {
            EXPECT_EQ(fromB, total);
        }
        if (share == 0.5) {
            EXPECT_GT(fromB, 0);
            EXPECT_LT(fromB, total);
        }
    }
    CountingSource small(30, 32, 24); // a second video of another size
    sc.videoB = &small;
    EXPECT_THROW(makeStyle(p, sc), ValueError);
}

TEST(Paint, BrushesChosenByOrientationAndSize)
{
    std::vector<solids::Solid> s;
    for (int i = 0; i < 8; ++i)
        s.push_back(worm(i + 1, 0, 19, [i](double) { return std::array<double, 2>{8.0 * i, 20}; }, {1, 1, 1},
                         (i + 0.5) * M_PI / 8 - M_PI / 2));
    StyleParams p;
    p.paint.importanceScale = 1;
    p.paint.brushSelect = BrushSelect::Orientation;
    auto st = makeStyle(p, sceneOf(s));
    const auto d = st->frame(4);
    std::map<std::uint32_t, int> maskOf;
    for (const auto& sp : spritesOf(d).sprites) maskOf[sp.id] = sp.mask;
    // orientations spread over pi pick every one of the four masks, in order of the angle mod pi
    std::set<int> used;
    for (const auto& [id, m] : maskOf) used.insert(m);
    EXPECT_EQ(used.size(), 4u);
    p.paint.brushSelect = BrushSelect::Size;
    p.paint.sizeJitter = 0.5;
    auto bySize = makeStyle(p, sceneOf(s));
    const DrawList sized = bySize->frame(4);
    ASSERT_EQ(spritesOf(sized).sprites.size(), 8u);
    for (const auto& sp : spritesOf(sized).sprites) {
        const double len = 2 * std::hypot(sp.ux, sp.uy) / p.paint.length; // the size factor
        EXPECT_EQ(sp.mask, std::clamp(int(len / 1.5 * 4), 0, 3)) << len;
    }
}

TEST(Saturation, ScalesChromaKeepsLuma)
{
    const Rgb c{0.8f, 0.2f, 0.1f};
    const float L = 0.2126f * 0.8f + 0.7152f * 0.2f + 0.0722f * 0.1f;
    const Rgb g = saturate(c, 0);
    for (float v : g) EXPECT_NEAR(v, L, 1e-6);
    EXPECT_EQ(saturate(c, 1), c);
    const Rgb m{0.5f, 0.3f, 0.25f}; // s = 2 keeps every channel positive: nothing clamps
    const float Lm = 0.2126f * 0.5f + 0.7152f * 0.3f + 0.0722f * 0.25f;
    const Rgb s2 = saturate(m, 2);
    EXPECT_NEAR(0.2126f * s2[0] + 0.7152f * s2[1] + 0.0722f * s2[2], Lm, 1e-6);
    EXPECT_GT(s2[0], m[0]);
    EXPECT_LT(s2[2], m[2]);
    const Rgb big = saturate(c, 10); // clamped at 0, never negative
    for (float v : big) EXPECT_GE(v, 0.0f);
}

TEST(FrameSources, StreamedVideoFramesEqualTheLoadedCube)
{
    const std::string clip = std::string(CUBIST_SOURCE_DIR) + "/data-samples/box_320x240_150f.mp4";
    volume::LoadOptions lo;
    lo.frames = {0, 11};
    const volume::Cube cube = volume::loadCube(clip, lo);
    auto whole = cubeFrames(cube);
    auto streamed = fileFrames(clip);
    EXPECT_EQ(streamed->width(), 320);
    EXPECT_EQ(streamed->height(), 240);
    EXPECT_EQ(streamed->frameCount(), 150);
    for (int t : {0, 1, 5, 3, 11, 11, 2}) // forwards, backwards (the stream reopens), repeated
        EXPECT_EQ(streamed->read(t)->data, whole->read(t)->data) << t;
    EXPECT_THROW(streamed->read(150), ValueError);
    EXPECT_THROW(fileFrames("/no/such/clip.mp4"), IoError);
    // image sequences come a few frames at a time, equal to the cube too
    const std::string seq = std::string(CUBIST_SOURCE_DIR) + "/data-samples/moving_square";
    const volume::Cube sq = volume::loadCube(seq);
    auto sqStream = fileFrames(seq);
    EXPECT_EQ(sqStream->frameCount(), 16);
    for (int t : {0, 9, 15, 4}) EXPECT_EQ(sqStream->read(t)->data, cubeFrames(sq)->read(t)->data) << t;
    // a .vdb of part of a video has its own frame count, not the video's
    const std::string vdb = testing::TempDir() + "/cubist_part_of_clip.vdb";
    volume::saveVdb(cube, vdb);
    auto part = fileFrames(vdb);
    EXPECT_EQ(part->frameCount(), 12);
    for (int t : {0, 8, 11, 3}) EXPECT_EQ(part->read(t)->data, whole->read(t)->data) << t;
    EXPECT_THROW(part->read(12), ValueError);
}

TEST(FrameSources, FramesReadAgainComeFromTheCacheWithinItsBudget)
{
    // Planes that cut the same frames again (a viewer's sweep) decode them once: once frames
    // are revisited, the files gone, the frames read come back, equal to the cube. Read only
    // forwards (a render along time), or with a budget of 0, a source holds only the last
    // chunk (a video: frame), so an earlier one must be read again and fails.
    namespace fs = std::filesystem;
    const fs::path dir = fs::path(testing::TempDir()) / "cubist_frame_cache";
    fs::remove_all(dir);
    fs::create_directories(dir);
    const fs::path seq = dir / "seq", clip = dir / "clip.mp4";
    fs::copy(std::string(CUBIST_SOURCE_DIR) + "/data-samples/moving_square", seq);
    fs::copy_file(std::string(CUBIST_SOURCE_DIR) + "/data-samples/box_320x240_150f.mp4", clip);
    const volume::Cube sq = volume::loadCube(seq.string());
    volume::LoadOptions lo;
    lo.frames = {0, 11};
    const volume::Cube box = volume::loadCube(clip.string(), lo);
    auto sqForwards = fileFrames(seq.string()), sqTwice = fileFrames(seq.string()), sqNone = fileFrames(seq.string(), 1.0, 0);
    auto boxForwards = fileFrames(clip.string()), boxTwice = fileFrames(clip.string()),
         boxNone = fileFrames(clip.string(), 1.0, 0);
    for (int pass = 0; pass < 2; ++pass) {
        for (int t = 0; t < 16; ++t) {
            if (pass == 0) sqForwards->read(t);
            sqTwice->read(t);
            sqNone->read(t);
        }
        for (int t = 0; t < 12; ++t) {
            if (pass == 0) boxForwards->read(t);
            boxTwice->read(t);
            boxNone->read(t);
        }
    }
    fs::remove_all(seq);
    fs::remove(clip);
    for (int t : {3, 12, 0, 15, 7}) EXPECT_EQ(sqTwice->read(t)->data, cubeFrames(sq)->read(t)->data) << t;
    for (int t : {2, 11, 0, 5}) EXPECT_EQ(boxTwice->read(t)->data, cubeFrames(box)->read(t)->data) << t;
    for (auto* s : {sqForwards.get(), sqNone.get()}) {
        EXPECT_EQ(s->read(15)->data, cubeFrames(sq)->read(15)->data); // the chunk held
        EXPECT_THROW(s->read(3), Error);
    }
    for (auto* s : {boxForwards.get(), boxNone.get()}) {
        EXPECT_EQ(s->read(11)->data, cubeFrames(box)->read(11)->data); // the frame held
        EXPECT_THROW(s->read(2), Error);
    }
    EXPECT_THROW(fileFrames(std::string(CUBIST_SOURCE_DIR) + "/data-samples/moving_square", 1.0, -1), ValueError);
    fs::remove_all(dir);
}

TEST(FrameSources, StreamedVdbRefusesNaNFrames)
{
    // loadCube checks a whole cube for NaN; a delayed-loading stream checks each frame it reads
    openvdb::initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    g->tree().setValue(openvdb::Coord(3, 4, 5), std::numeric_limits<float>::quiet_NaN());
    g->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
    const std::string file = testing::TempDir() + "/cubist_nan_stream.vdb";
    openvdb::io::File(file).write({g});
    auto src = fileFrames(file);
    EXPECT_EQ(src->frameCount(), 6);
    EXPECT_EQ(src->read(0)->data[0], 1.0f);
    try {
        src->read(5);
        FAIL();
    } catch (const ValueError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find(file), std::string::npos) << m;
        EXPECT_NE(m.find("frame 5"), std::string::npos) << m;
        EXPECT_NE(m.find("NaN"), std::string::npos) << m;
    }
}

TEST(Shards, FractionalTimesBlendTheTwoFramesAround)
{
    CountingSource src(30, 64, 48);
    Scene sc = shardScene(src);
    StyleParams p;
    p.style = style::StyleKind::Shards;
    p.shards.ring = 3;
    p.shards.timeJitter = 0;
    p.shards.zoomJitter = 0;
    p.time.keys = {{0, 0}, {20, 10}}; // half speed
    auto st = makeStyle(p, sc);
    const auto d = st->frame(5); // t = 2.5
    for (const auto& q : std::get<PolygonLayer>(d.layers[0]).polygons) {
        EXPECT_EQ(d.textures.at(q.texture)->data[0], 2.0f);
        EXPECT_EQ(d.textures.at(q.texture2)->data[0], 3.0f);
        EXPECT_FLOAT_EQ(q.mix, 0.5f);
    }
    const auto e = st->frame(6); // t = 3: one frame, no blend
    for (const auto& q : std::get<PolygonLayer>(e.layers[0]).polygons) {
        EXPECT_EQ(e.textures.at(q.texture)->data[0], 3.0f);
        EXPECT_EQ(q.texture2, -1);
    }
}
