// Issue 15, item 1: a window of frames computed alone against the same frames of the whole
// clip. Fields: bit-identical inside the window with the margins of analysis/margins.h, and
// not with one frame less (so the margins are tight). Solids and styles: see the tests below.
#include <cubist/analysis/fields.h>
#include <cubist/analysis/flow.h>
#include <cubist/analysis/margins.h>
#include <cubist/core/error.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

using namespace cubist;
using namespace cubist::analysis;

namespace {

const std::string kClip = std::string(CUBIST_SOURCE_DIR) + "/data-samples/box_320x240_150f.mp4";

volume::Cube load(int first, int last)
{
    volume::LoadOptions lo;
    lo.frames.first = first;
    lo.frames.last = last;
    return volume::loadCube(kClip, lo);
}

/// Whether `field` of `win` (whose frame 0 is source frame win.info.firstFrame) equals that
/// of `whole` bit for bit at source frames span.first..span.last; `firstDiff` the first
/// source frame that differs.
bool sameFrames(const volume::Cube& whole, const volume::Cube& win, const std::string& field, FrameSpan span,
                int* firstDiff = nullptr)
{
    std::vector<float> a, b;
    for (int t = span.first; t <= span.last; ++t) {
        volume::readFrame(whole, field, t - whole.info.firstFrame, a);
        volume::readFrame(win, field, t - win.info.firstFrame, b);
        if (a.size() != b.size() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) != 0) {
            if (firstDiff) *firstDiff = t;
            return false;
        }
    }
    return true;
}

/// The source frames 0..kWhole-1 stand for the whole clip.
constexpr int kWhole = 48;

} // namespace

TEST(Margins, FromTheOptions)
{
    EXPECT_EQ(temporalRadius(1.0), 3);
    EXPECT_EQ(temporalRadius(0.0), 0);
    EXPECT_EQ(temporalRadius(1.5), 5);
    EXPECT_EQ(importanceMargin(), (FrameMargin{4, 4}));
    EXPECT_EQ(orientationMargin(), (FrameMargin{3, 3}));
    FieldOptions none;
    none.temporalSigma = 0;
    EXPECT_EQ(importanceMargin(none), (FrameMargin{1, 1}));
    EXPECT_EQ(orientationMargin(none), (FrameMargin{0, 0}));
    EXPECT_EQ(flowMargin(), (FrameMargin{0, 1}));
    FlowOptions iso;
    iso.method = FlowMethod::IsoDensity;
    EXPECT_EQ(flowMargin(iso), (FrameMargin{1, 1}));
    EXPECT_EQ(chain(FrameMargin{2, 3}, importanceMargin()), (FrameMargin{6, 7}));
    EXPECT_EQ(widest(importanceMargin(), flowMargin()), (FrameMargin{4, 4}));
    EXPECT_EQ(framesToLoad({10, 12}, {4, 4}, 100), (FrameSpan{6, 16}));
    EXPECT_EQ(framesToLoad({1, 2}, {4, 4}, 100), (FrameSpan{0, 6}));
    EXPECT_EQ(framesToLoad({99, 99}, {0, 1}, 100), (FrameSpan{99, 99}));
    EXPECT_EQ(framesToLoad({99, 99}, {0, 1}, 100, true), (FrameSpan{98, 99}));
    EXPECT_THROW(framesToLoad({5, 4}, {}, 100), ValueError);
    EXPECT_THROW(framesToLoad({90, 100}, {}, 100), ValueError);
}

namespace {

using Compute = std::function<void(volume::Cube&)>;

/// Computes on the whole and on windows of `out` loaded with margin m, m less one frame
/// before, and m less one frame after; the first must equal the whole, the others not.
void expectTight(const Compute& compute, const std::vector<std::string>& fields, FrameMargin m, FrameSpan out)
{
    volume::Cube whole = load(0, kWhole - 1);
    compute(whole);
    const FrameSpan span = framesToLoad(out, m, kWhole);
    volume::Cube win = load(span.first, span.last);
    ASSERT_EQ(win.info.firstFrame, span.first);
    ASSERT_EQ(win.info.depth, span.count());
    compute(win);
    for (const auto& f : fields) {
        int at = -1;
        EXPECT_TRUE(sameFrames(whole, win, f, out, &at)) << f << " differs at source frame " << at;
    }
    // One frame less either side: some frame of the window differs (for some field).
    for (int side = 0; side < 2; ++side) {
        FrameMargin less = m;
        (side == 0 ? less.before : less.after) -= 1;
        if ((side == 0 ? less.before : less.after) < 0) continue;
        const FrameSpan s = framesToLoad(out, less, kWhole);
        volume::Cube w = load(s.first, s.last);
        compute(w);
        bool all = true;
        for (const auto& f : fields) all = all && sameFrames(whole, w, f, out);
        EXPECT_FALSE(all) << "one frame less " << (side == 0 ? "before" : "after") << " still gave the whole's fields";
    }
}

} // namespace

TEST(WindowEqualsWhole, Importance)
{
    expectTight([](volume::Cube& c) { computeImportance(c); }, {kImportanceField}, importanceMargin(), {20, 27});
}

TEST(WindowEqualsWhole, OrientationAndCoherence)
{
    expectTight([](volume::Cube& c) { computeOrientation(c); }, {kOrientationField, kCoherenceField}, orientationMargin(),
                {20, 27});
}

TEST(WindowEqualsWhole, BothInOneSweep)
{
    expectTight([](volume::Cube& c) { computeImportanceAndOrientation(c); },
                {kImportanceField, kOrientationField, kCoherenceField}, importanceMargin(), {13, 21});
}

TEST(WindowEqualsWhole, ImportanceWithAWiderGaussian)
{
    FieldOptions o;
    o.temporalSigma = 1.5;
    expectTight([o](volume::Cube& c) { computeImportance(c, o); }, {kImportanceField}, importanceMargin(o), {20, 24});
}

TEST(WindowEqualsWhole, FarnebackFlow)
{
    FlowOptions o;
    o.method = FlowMethod::Farneback;
    ASSERT_TRUE(flowIsLocal(o));
    expectTight([o](volume::Cube& c) { computeFlow(c, o); }, {kFlowField}, flowMargin(o), {20, 27});
}

TEST(WindowEqualsWhole, FlowOfTheLastFrame)
{
    // The last frame's flow repeats the pair before: a window of the last frame alone
    // reaches one frame back (framesToLoad's flowPair).
    FlowOptions o;
    o.method = FlowMethod::Farneback;
    volume::Cube whole = load(0, kWhole - 1);
    computeFlow(whole, o);
    const FrameSpan s = framesToLoad({kWhole - 1, kWhole - 1}, flowMargin(o), kWhole, true);
    EXPECT_EQ(s, (FrameSpan{kWhole - 2, kWhole - 1}));
    volume::Cube win = load(s.first, s.last);
    computeFlow(win, o);
    EXPECT_TRUE(sameFrames(whole, win, kFlowField, {kWhole - 1, kWhole - 1}));
}

namespace {
/// The largest |difference| of the flow at source frames `out` between the whole and a window
/// with `lookBack` more frames before it.
double disDifference(const volume::Cube& whole, FrameSpan out, int lookBack)
{
    const FrameSpan s = framesToLoad(out, chain({lookBack, 0}, flowMargin()), kWhole);
    volume::Cube win = load(s.first, s.last);
    computeFlow(win);
    std::vector<float> a, b;
    double most = 0;
    for (int t = out.first; t <= out.last; ++t) {
        volume::readFrame(whole, kFlowField, t, a);
        volume::readFrame(win, kFlowField, t - win.info.firstFrame, b);
        for (std::size_t i = 0; i < a.size(); ++i) most = std::max(most, double(std::fabs(a[i] - b[i])));
    }
    return most;
}
} // namespace

TEST(WindowEqualsWhole, DisFlowWithinABoundAfterALookBack)
{
    // DIS starts each pair from the flow of the pair before (flowIsLocal false), so a window's
    // flow differs from the whole's however far back it starts. Measured on frames 30..37 of
    // the clip: at most 0.019 px with no look-back, 0.0028-0.0035 px with 4 to 16 frames
    // (mean 2e-6 px, README). Bound: 0.01 px from a look-back of 8 frames (the scene builder
    // grows worms over 24).
    FlowOptions o;
    ASSERT_FALSE(flowIsLocal(o));
    volume::Cube whole = load(0, kWhole - 1);
    computeFlow(whole);
    const FrameSpan out{30, 37};
    EXPECT_LE(disDifference(whole, out, 8), 0.01);
    EXPECT_GT(disDifference(whole, out, 0), 0.01); // the look-back is what brings it down
}

// ---- Styles: render --frames A:B against the whole clip --------------------------------

#include <cubist/pipeline/player.h>
#include <cubist/pipeline/scene_builder.h>
#include <cubist/style/styles.h>

#include <cstdio>
#include <filesystem>
#include <memory>

namespace {

namespace fs = std::filesystem;

/// A folder of its own holding a copy of the clip (caches land beside it), removed after.
struct ClipCopy {
    fs::path dir, clip;
    explicit ClipCopy(const std::string& name)
    {
        dir = fs::temp_directory_path() / ("cubist-window-" + name + "-" + std::to_string(::getpid()));
        fs::remove_all(dir);
        fs::create_directories(dir);
        clip = dir / "box.mp4";
        fs::copy_file(kClip, clip);
    }
    ~ClipCopy() { std::error_code ec; fs::remove_all(dir, ec); }
};

struct Frames {
    std::vector<Image> images;
    pipeline::FrameWindow window;
    std::vector<solids::Solid> solids;
    int depth = 0;
};

/// Output frames T0..T1 of the style, from the whole clip (window false) or from the window
/// that render --frames T0:T1 loads.
Frames renderFrames(const style::StyleParams& p, const std::string& input, int T0, int T1, bool window)
{
    pipeline::SceneRequest req;
    req.input = input;
    if (window) req.sourceTimes = pipeline::sourceTimesOf(p, T0, T1);
    auto d = pipeline::buildScene(p, req);
    auto st = style::makeStyle(d->params, d->scene);
    auto backend = pipeline::cpuBackend(false);
    pipeline::Player player(*st, *backend);
    Frames f;
    pipeline::play(player, T0, T1 - T0 + 1, {}, [&](int, const Image& img) { f.images.push_back(img); });
    f.window = d->window;
    f.solids = d->solids;
    f.depth = d->scene.depth;
    return f;
}

struct Difference {
    double pixels = 0; ///< share of pixels where a channel differs
    double mean = 0;   ///< mean |difference| over pixels and channels (linear light)
    double tone = 0;   ///< the largest |difference| of a frame's mean of a channel
};

Difference compare(const std::vector<Image>& a, const std::vector<Image>& b)
{
    EXPECT_EQ(a.size(), b.size());
    double differ = 0, sum = 0, n = 0, values = 0, tone = 0;
    for (std::size_t k = 0; k < std::min(a.size(), b.size()); ++k) {
        EXPECT_EQ(a[k].data.size(), b[k].data.size());
        const int C = a[k].numChannels();
        std::vector<double> ma(std::size_t(C), 0), mb(std::size_t(C), 0);
        for (std::size_t i = 0; i + C <= std::min(a[k].data.size(), b[k].data.size()); i += C) {
            bool any = false;
            for (int c = 0; c < C; ++c) {
                ma[std::size_t(c)] += a[k].data[i + c];
                mb[std::size_t(c)] += b[k].data[i + c];
                const double d = std::fabs(double(a[k].data[i + c]) - b[k].data[i + c]);
                any = any || d > 0;
                sum += d;
                ++values;
            }
            differ += any;
            ++n;
        }
        const double px = double(a[k].width) * a[k].height;
        for (int c = 0; c < C; ++c) tone = std::max(tone, std::fabs(ma[std::size_t(c)] - mb[std::size_t(c)]) / px);
    }
    return {n > 0 ? differ / n : 0, values > 0 ? sum / values : 0, tone};
}

style::StyleParams styleOf(style::StyleKind k)
{
    style::StyleParams p;
    p.style = k;
    return p;
}

constexpr int kT0 = 100, kT1 = 104; // of the clip's 150 frames

} // namespace

// The bounds below are the measured differences (README, "render --frames: the window and
// its margins") with about a third of slack; the reasons are those the README gives: worm
// ids are their birth order in the sweep, so a sweep that starts at the window numbers every
// worm apart, and ids pick each stroke's size jitter, brush and drawing order; importance is
// scaled by the window's maximum, not the clip's; a track's B-spline knots span its life.

TEST(WindowRender, PaintWithinTheStatedBound)
{
    ClipCopy c("paint"), cw("paint-window"); // the whole's cached solids would serve the window
    const auto p = styleOf(style::StyleKind::Paint);
    const Frames whole = renderFrames(p, c.clip, kT0, kT1, false);
    const Frames win = renderFrames(p, cw.clip, kT0, kT1, true);
    EXPECT_TRUE(whole.window.empty());
    // 24 frames of look-back and look-ahead, 4 more for importance: frames 72..132.
    EXPECT_EQ(win.window.first, 72);
    EXPECT_EQ(win.window.last, 132);
    EXPECT_EQ(win.depth, 150); // the clip's frame numbers
    ASSERT_FALSE(win.solids.empty());
    for (const auto& s : win.solids) {
        EXPECT_GE(s.t0, win.window.first);
        EXPECT_LE(s.t1, win.window.last);
    }
    const Difference d = compare(whole.images, win.images);
    std::printf("paint %d:%d: %.4f of pixels differ, mean |difference| %.5f, tone %.5f\n", kT0, kT1, d.pixels, d.mean, d.tone);
    EXPECT_LE(d.mean, 0.15);  // measured 0.118
    EXPECT_LE(d.tone, 0.012); // measured 0.0080
}

TEST(WindowRender, VoronoiWithinTheStatedBound)
{
    ClipCopy c("voronoi"), cw("voronoi-window"); // the whole's cached solids would serve the window
    const auto p = styleOf(style::StyleKind::Voronoi);
    const Frames whole = renderFrames(p, c.clip, kT0, kT1, false);
    const Frames win = renderFrames(p, cw.clip, kT0, kT1, true);
    EXPECT_EQ(win.window.first, 76); // 24 frames of look-back, flow's pair after
    EXPECT_EQ(win.window.last, 129);
    const Difference d = compare(whole.images, win.images);
    std::printf("voronoi %d:%d: %.4f of pixels differ, mean |difference| %.5f, tone %.5f\n", kT0, kT1, d.pixels, d.mean, d.tone);
    EXPECT_LE(d.mean, 0.045); // measured 0.032
    EXPECT_LE(d.tone, 0.008); // measured 0.0050
}

TEST(WindowRender, TilesCoverEveryPixelAndStayClose)
{
    // Nothing of a kd-tree can be made equal: its cuts balance importance over the slab of the
    // cube they are given and its tracks are fitted over the cells' whole life. What holds:
    // every pixel is covered (opaque), the cells are built only from the window's frames, the
    // frames are those of T (closer to the whole's T than the whole's T + 1 is), and close.
    ClipCopy c("tiles"), cw("tiles-window"); // the whole's cached solids would serve the window
    const auto p = styleOf(style::StyleKind::Tiles);
    const Frames whole = renderFrames(p, c.clip, kT0, kT1 + 1, false);
    const Frames win = renderFrames(p, cw.clip, kT0, kT1, true);
    EXPECT_EQ(win.window.first, 65); // slab 8 (a quarter second at 30 fps) + 24 + importance's 4
    EXPECT_EQ(win.window.last, 139);
    ASSERT_FALSE(win.solids.empty());
    for (const auto& s : win.solids) {
        EXPECT_GE(s.t0, win.window.first);
        EXPECT_LE(s.t1, win.window.last);
    }
    for (const auto& img : win.images) {
        const int C = img.numChannels();
        ASSERT_EQ(img.channels.at(3), "A");
        long open = 0;
        for (std::size_t i = 3; i < img.data.size(); i += std::size_t(C)) open += img.data[i] != 1.0f;
        EXPECT_EQ(open, 0) << "pixels not covered";
    }
    const std::vector<Image> at(whole.images.begin(), whole.images.end() - 1), next(whole.images.begin() + 1, whole.images.end());
    const Difference d = compare(at, win.images), shifted = compare(next, win.images);
    std::printf("tiles %d:%d: %.4f of pixels differ, mean |difference| %.5f, tone %.5f (against T + 1: %.5f)\n", kT0, kT1,
                d.pixels, d.mean, d.tone, shifted.mean);
    EXPECT_LE(d.mean, 0.003);  // measured 0.0018
    EXPECT_LE(d.tone, 0.001);  // measured 0.00048
    EXPECT_LT(d.mean, shifted.mean / 2);
}

TEST(WindowRender, DISABLED_MeasureLookBack)
{
    ClipCopy c("measure");
    for (auto k : {style::StyleKind::Paint, style::StyleKind::Voronoi, style::StyleKind::Tiles}) {
        const auto p = styleOf(k);
        const Frames whole = renderFrames(p, c.clip, kT0 - 10, kT1 + 10, false);
        const std::vector<Image> at(whole.images.begin() + 10, whole.images.begin() + 15);
        const std::vector<Image> later(whole.images.begin() + 11, whole.images.begin() + 16);
        const std::vector<Image> later10(whole.images.begin() + 20, whole.images.begin() + 25);
        auto d1 = compare(at, later), d10 = compare(at, later10);
        std::printf("%s whole T vs T+1: %.4f %.5f tone %.5f; T vs T+10: %.4f %.5f tone %.5f\n", style::toString(k), d1.pixels, d1.mean, d1.tone, d10.pixels, d10.mean, d10.tone);
        for (int L : {0, 8, 24, 48}) {
            ClipCopy cw("measure-" + std::to_string(L)); // the whole's cached solids would serve the window
            pipeline::SceneRequest req;
            req.input = cw.clip;
            req.sourceTimes = pipeline::sourceTimesOf(p, kT0, kT1);
            req.wormLookBack = req.kdLookBack = L;
            auto d = pipeline::buildScene(p, req);
            auto st = style::makeStyle(d->params, d->scene);
            auto backend = pipeline::cpuBackend(false);
            pipeline::Player player(*st, *backend);
            std::vector<Image> imgs;
            pipeline::play(player, kT0, kT1 - kT0 + 1, {}, [&](int, const Image& img) { imgs.push_back(img); });
            const auto dd = compare(at, imgs);
            std::printf("%s L=%d window %d..%d: %.4f %.5f tone %.5f\n", style::toString(k), L, d->window.first, d->window.last, dd.pixels, dd.mean, dd.tone);
        }
    }
}

// ---- Caches: a window's fields and solids are keyed apart from the whole's ---------------

namespace {

bool sameSolids(const std::vector<solids::Solid>& a, const std::vector<solids::Solid>& b)
{
    if (a.size() != b.size()) return false;
    for (std::size_t i = 0; i < a.size(); ++i) {
        const auto &x = a[i], &y = b[i];
        if (x.id != y.id || x.t0 != y.t0 || x.t1 != y.t1 || x.tracks.size() != y.tracks.size()) return false;
        for (std::size_t k = 0; k < x.tracks.size(); ++k) {
            const auto &s = x.tracks[k], &t = y.tracks[k];
            if (s.first != t.first || !(s.second.layout == t.second.layout) || s.second.control != t.second.control) return false;
        }
    }
    return true;
}

struct Built {
    std::vector<solids::Solid> solids;
    bool loaded = false; ///< the cube was loaded (no hit from headers)
    pipeline::FrameWindow window;
};

Built build(const style::StyleParams& p, const fs::path& clip, bool window)
{
    pipeline::SceneRequest req;
    req.input = clip.string();
    if (window) req.sourceTimes = pipeline::sourceTimesOf(p, kT0, kT1);
    auto d = pipeline::buildScene(p, req);
    return {d->solids, d->cube != nullptr, d->window};
}

int solidsFiles(const fs::path& dir)
{
    int n = 0;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.path().extension() == ".cbs") ++n;
    return n;
}

} // namespace

TEST(WindowCache, AWindowAfterTheWholeAndTheReverseReuseNothingOfTheOther)
{
    const auto p = styleOf(style::StyleKind::Voronoi);
    // Each alone, in folders of their own.
    ClipCopy fresh("cache-fresh"), freshWindow("cache-fresh-window");
    const Built wholeAlone = build(p, fresh.clip, false);
    const Built winAlone = build(p, freshWindow.clip, true);
    ASSERT_FALSE(winAlone.window.empty());
    ASSERT_FALSE(sameSolids(wholeAlone.solids, winAlone.solids)); // the test can tell them apart
    // The window, then the whole, in one cache folder: the whole computes its own.
    ClipCopy windowFirst("cache-window-first");
    build(p, windowFirst.clip, true);
    const Built h2 = build(p, windowFirst.clip, false);
    EXPECT_TRUE(h2.loaded); // the window's cache is no hit for the whole
    EXPECT_TRUE(sameSolids(h2.solids, wholeAlone.solids));
    // Both are held, each under its key.
    EXPECT_EQ(solidsFiles(windowFirst.dir), 2);
    // The whole's solids, once cached, serve a window too (so that frame-range chunks after a
    // whole render, or after render --whole, give that render's frames): a hit from headers
    // that reads no cube.
    const Built w3 = build(p, windowFirst.clip, true);
    EXPECT_FALSE(w3.loaded);
    EXPECT_TRUE(w3.window.empty());
    EXPECT_TRUE(sameSolids(w3.solids, wholeAlone.solids));
    // The window's own, cached, are a hit from headers too.
    ClipCopy again("cache-window-again");
    build(p, again.clip, true);
    const Built w4 = build(p, again.clip, true);
    EXPECT_FALSE(w4.loaded);
    EXPECT_EQ(w4.window.first, winAlone.window.first);
    EXPECT_TRUE(sameSolids(w4.solids, winAlone.solids));
}

TEST(WindowRender, APlanesTimeSpanIsTheWindow)
{
    // A cutting plane at t = 100 (render's plane options): the window is the plane's time
    // span with the margins, and the tiles it cuts stay as close as on time planes.
    ClipCopy c("plane"), cw("plane-window");
    const auto p = styleOf(style::StyleKind::Tiles);
    volume::SliceGeometry g;
    g.origin = {0, 0, 100};
    g.du = {1, 0, 0};
    g.dv = {0, 1, 0};
    g.width = 320;
    g.height = 240;
    const auto times = pipeline::sourceTimesOf(p, std::vector<volume::SliceGeometry>{g});
    EXPECT_EQ(times[0], 100);
    EXPECT_EQ(times[1], 100);
    auto cut = [&](const fs::path& clip, bool window, pipeline::FrameWindow* w) {
        pipeline::SceneRequest req;
        req.input = clip.string();
        if (window) req.sourceTimes = times;
        auto d = pipeline::buildScene(p, req);
        auto st = style::makeStyle(d->params, d->scene);
        auto backend = pipeline::cpuBackend(false);
        pipeline::Player player(*st, *backend);
        Image img;
        player.frame(0, g, img);
        *w = d->window;
        return std::vector<Image>{img};
    };
    pipeline::FrameWindow ww, wh;
    const auto whole = cut(c.clip, false, &wh), win = cut(cw.clip, true, &ww);
    EXPECT_TRUE(wh.empty());
    EXPECT_EQ(ww.first, 65);
    EXPECT_EQ(ww.last, 135);
    const Difference d = compare(whole, win);
    std::printf("tiles on the plane t = 100: %.4f of pixels differ, mean |difference| %.5f\n", d.pixels, d.mean);
    EXPECT_LE(d.mean, 0.003);
}

TEST(WindowRender, DISABLED_MeasureOnALongClip)
{
    // CUBIST_WINDOW_CLIP=/work/shared/data/videos/vtest_first12s_streamcopy.avi (README's
    // second table row); output frames 100..104.
    const char* clip = std::getenv("CUBIST_WINDOW_CLIP");
    if (!clip) GTEST_SKIP() << "set CUBIST_WINDOW_CLIP";
    for (auto k : {style::StyleKind::Paint, style::StyleKind::Voronoi, style::StyleKind::Tiles}) {
        const auto p = styleOf(k);
        const fs::path base = fs::temp_directory_path() / ("cubist-window-long-" + std::to_string(::getpid()));
        fs::remove_all(base);
        fs::create_directories(base / "a");
        fs::create_directories(base / "b");
        const fs::path ext = fs::path(clip).extension();
        fs::copy_file(clip, base / "a" / ("clip" + ext.string()));
        fs::copy_file(clip, base / "b" / ("clip" + ext.string()));
        const Frames whole = renderFrames(p, (base / "a" / ("clip" + ext.string())).string(), kT0, kT1, false);
        const Frames win = renderFrames(p, (base / "b" / ("clip" + ext.string())).string(), kT0, kT1, true);
        const auto d = compare(whole.images, win.images);
        std::printf("%s window %d..%d of %d: %.4f of pixels differ, mean %.5f, tone %.5f\n", style::toString(k),
                    win.window.first, win.window.last, win.depth, d.pixels, d.mean, d.tone);
        fs::remove_all(base);
    }
}
