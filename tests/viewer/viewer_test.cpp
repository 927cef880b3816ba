// cubist view (apps/viewer), through the real window: interaction logs played back through
// vtkInteractorEventRecorder into the window's interactor (the callbacks a user's events
// reach), then the model's state and the files it saved checked. The logs are generated here
// from the window's own geometry (where the plane, a pixel or a slider value is on screen), in
// the recorder's text format, and written beside the test's outputs. Runs under xvfb-run.
#include "test_support.h"

#include <cubist/core/error.h>
#include <cubist/solids/shards.h>
#include <cubist/style/params.h>
#include <cubist/viewer/model.h>
#include <cubist/viewer/window.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <vtkIdList.h>
#include <vtkNew.h>
#include <vtkPolyData.h>
#include <vtkXMLPolyDataReader.h>

#include <cubist/output/solids_vtp.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <future>
#include <thread>
#include <fstream>
#include <filesystem>
#include <sstream>

using namespace cubist;
using namespace cubist::test;

namespace {

/// A vtkInteractorEventRecorder log (VTK 9.1: "EventName X Y modifiers keyCode repeatCount
/// keySym", modifiers 1 shift, 2 control).
class Log {
public:
    Log() { mS << "# StreamVersion 1.1\n"; }
    Log& move(double x, double y) { return ev("MouseMoveEvent", x, y); }
    Log& press(double x, double y) { return ev("LeftButtonPressEvent", x, y); }
    Log& release(double x, double y) { return ev("LeftButtonReleaseEvent", x, y); }
    Log& click(std::array<double, 2> p)
    {
        return move(p[0], p[1]).press(p[0], p[1]).release(p[0], p[1]);
    }
    /// A drag in `steps` moves.
    Log& drag(std::array<double, 2> a, std::array<double, 2> b, int steps = 8)
    {
        move(a[0], a[1]).press(a[0], a[1]);
        for (int k = 1; k <= steps; ++k) move(a[0] + (b[0] - a[0]) * k / steps, a[1] + (b[1] - a[1]) * k / steps);
        return release(b[0], b[1]);
    }
    /// A click with shift (1) or control (2) held.
    Log& clickWith(std::array<double, 2> p, int modifiers)
    {
        mS << "MouseMoveEvent " << std::lround(p[0]) << " " << std::lround(p[1]) << " " << modifiers << " 0 0 0\n";
        mS << "LeftButtonPressEvent " << std::lround(p[0]) << " " << std::lround(p[1]) << " " << modifiers << " 0 0 0\n";
        mS << "LeftButtonReleaseEvent " << std::lround(p[0]) << " " << std::lround(p[1]) << " " << modifiers << " 0 0 0\n";
        return *this;
    }
    Log& key(char c)
    {
        const bool shift = c >= 'A' && c <= 'Z';
        std::string sym(1, c);
        if (c == '.') sym = "period";
        if (c == ',') sym = "comma";
        if (c == ' ') sym = "space";
        mS << "KeyPressEvent 5 5 " << (shift ? 1 : 0) << " " << int(c) << " 1 " << sym << "\n";
        mS << "CharEvent 5 5 " << (shift ? 1 : 0) << " " << int(c) << " 1 " << sym << "\n";
        mS << "KeyReleaseEvent 5 5 " << (shift ? 1 : 0) << " " << int(c) << " 1 " << sym << "\n";
        return *this;
    }
    std::string str() const { return mS.str(); }

private:
    Log& ev(const char* name, double x, double y)
    {
        mS << name << " " << std::lround(x) << " " << std::lround(y) << " 0 0 0 0\n";
        return *this;
    }
    std::ostringstream mS;
};

struct Viewer {
    TempDir dir;
    viewer::ViewerOptions opt;
    std::unique_ptr<viewer::ViewerModel> model;
    std::unique_ptr<viewer::ViewerWindow> window;
    explicit Viewer(const std::string& style, const std::string& lines = "", bool background = false,
                    double showEveryMs = 100)
    {
        opt.input = dir / "clip";
        // a copy of the embedded clip: its cache goes into the temporary folder
        std::filesystem::copy(sourcePath("data-samples/moving_square"), opt.input);
        opt.style = style;
        opt.lines = lines;
        opt.saveKeys = dir / "keys.json";
        opt.saveLines = dir / "lines.json";
        opt.saveParams = dir / "style.json";
        opt.showEveryMs = showEveryMs;
        model = std::make_unique<viewer::ViewerModel>(opt);
        viewer::WindowOptions w;
        w.width = 1000;
        w.height = 500;
        w.screenshot = dir / "shot_%04d.png";
        w.background = background;
        window = std::make_unique<viewer::ViewerWindow>(*model, w);
    }
    void play(const Log& log, const std::string& name)
    {
        spit(dir / (name + ".log"), log.str());
        window->playEvents(log.str());
    }
};

double maxRgbDifference(const Image& a, const Image& b)
{
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    if (a.width != b.width || a.height != b.height) return 1e9;
    double m = 0;
    for (int y = 0; y < a.height; ++y)
        for (int x = 0; x < a.width; ++x)
            for (int c = 0; c < 3; ++c) m = std::max(m, double(std::fabs(a.at(x, y, c) - b.at(x, y, c))));
    return m;
}

bool haveDisplay() { return std::getenv("DISPLAY") && *std::getenv("DISPLAY"); }

#define NEED_DISPLAY()                                                                       \
    if (!haveDisplay()) GTEST_SKIP() << "no $DISPLAY: ctest runs this under xvfb-run"

} // namespace

TEST(ViewerWindow, DragPushesThePlaneAlongItsNormal)
{
    NEED_DISPLAY();
    Viewer v("slice");
    const auto& d = v.model->dims();
    ASSERT_EQ(d.width, 64);
    ASSERT_EQ(d.depth, 16);
    EXPECT_EQ(v.model->plane().center.z, 0);
    // grab the plane away from its origin handle, and drag along the normal's screen direction
    const Vec3 p{8, 40, 0};
    const auto a = v.window->displayOf3d(p), b = v.window->displayOf3d({p.x, p.y, 6});
    v.play(Log().drag(a, b), "drag");
    const auto& pl = v.model->plane();
    EXPECT_GT(pl.center.z, 2.0) << "the plane moved along t";
    EXPECT_LT(pl.center.z, 12.0);
    EXPECT_NEAR(pl.normal.x, 0, 1e-9);
    EXPECT_NEAR(pl.normal.y, 0, 1e-9);
    EXPECT_NEAR(pl.normal.z, 1, 1e-9);
    // the shown image is the full-resolution lattice of the plane where the drag ended
    const auto g = v.model->shownGeometry(), want = v.model->geometry(1);
    EXPECT_EQ(g.width, 64);
    EXPECT_EQ(g.height, 48);
    EXPECT_NEAR(g.origin.z, pl.center.z, 1e-9);
    EXPECT_NEAR(g.origin.z, want.origin.z, 1e-12);
}

// A drag event is drawn once: the widget renders the window after its InteractionEvent, so
// the viewer's callback does not render it too (issue 13: each present is 15-30 ms on
// llvmpipe). A press, 20 moves and a release: at most one window render each, and the image
// shown still follows the plane (the last frame is the full-resolution one where it ended).
TEST(ViewerWindow, EachDragEventDrawsTheWindowOnce)
{
    NEED_DISPLAY();
    for (const bool background : {false, true}) {
        Viewer v("slice", "", background);
        const Vec3 p{8, 40, 0};
        const auto a = v.window->displayOf3d(p), b = v.window->displayOf3d({p.x, p.y, 6});
        const auto before = v.window->windowRenders();
        v.play(Log().drag(a, b, 20), background ? "drag-once-async" : "drag-once");
        const auto drawn = v.window->windowRenders() - before;
        EXPECT_GE(drawn, 20) << "every move drawn (background " << background << ")";
        EXPECT_LE(drawn, 23) << "a press, 20 moves and a release (background " << background << ")";
        v.window->settle();
        EXPECT_GT(v.model->plane().center.z, 2.0);
        EXPECT_NEAR(v.model->shownGeometry().origin.z, v.model->geometry(1).origin.z, 1e-12);
        EXPECT_EQ(v.model->image().width, 64);
    }
}

TEST(ViewerWindow, DragTheArrowTiltsTheNormal)
{
    NEED_DISPLAY();
    Viewer v("slice");
    const auto tip = v.window->normalTip();
    const auto a = v.window->displayOf3d(tip);
    v.play(Log().drag(a, {a[0] + 60, a[1] + 40}), "tilt");
    const auto& n = v.model->plane().normal;
    EXPECT_NEAR(std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z), 1, 1e-9);
    EXPECT_LT(n.z, 0.999) << "normal (" << n.x << ", " << n.y << ", " << n.z << ") did not tilt";
    // an oblique plane: the lattice is the fitted one, through the model's centre
    const auto g = v.model->shownGeometry();
    const Vec3 c = g.origin + (0.5 * g.width) * g.du + (0.5 * g.height) * g.dv;
    const Vec3 nn = cross(g.du, g.dv);
    EXPECT_NEAR(dot(c - v.model->plane().center, (1 / length(nn)) * nn), 0, 1e-6);
}

TEST(ViewerWindow, KeysSwitchStylesAndSliders)
{
    NEED_DISPLAY();
    Viewer v("mosaic");
    EXPECT_EQ(v.model->style(), style::StyleKind::Mosaic);
    EXPECT_EQ(v.window->sliderKeys().front(), "mosaic.time_jitter");
    v.play(Log().key('c'), "style1");
    EXPECT_EQ(v.model->style(), style::StyleKind::Tiles);
    EXPECT_EQ(v.window->sliderKeys().front(), "tiles.depth");
    v.play(Log().key('c'), "style2");
    EXPECT_EQ(v.model->style(), style::StyleKind::Slice);
    EXPECT_EQ(v.window->sliderKeys().front(), "slice.saturation");
    EXPECT_EQ(v.window->sliderKeys().back(), "transform.jitter_time");
    EXPECT_FALSE(v.window->helpShown());
    v.play(Log().key('h'), "help");
    EXPECT_TRUE(v.window->helpShown());
}

TEST(ViewerWindow, CheckedInLogSwitchesStyles)
{
    NEED_DISPLAY();
    Viewer v("mosaic");
    const std::string log = slurp(sourcePath("tests/viewer/switch_styles.log"));
    ASSERT_FALSE(log.empty());
    v.window->playEvents(log);
    EXPECT_EQ(v.model->style(), style::StyleKind::Slice);
    EXPECT_EQ(v.window->sliderKeys().front(), "slice.saturation");
    EXPECT_TRUE(v.window->helpShown());
}

TEST(ViewerWindow, TwoClicksPlaceCuttingLinesOnKeyFrames)
{
    NEED_DISPLAY();
    Viewer v("slice");
    Log log;
    log.key('l');
    log.click(v.window->displayOf2d(10.5, 20.5)).click(v.window->displayOf2d(40.5, 30.5)); // line 0, frame 0
    for (int k = 0; k < 5; ++k) log.key('.');
    log.click(v.window->displayOf2d(20.5, 10.5)).click(v.window->displayOf2d(20.5, 40.5)); // line 0, frame 5
    log.key('n');
    log.click(v.window->displayOf2d(32.5, 24.5)).click(v.window->displayOf2d(50.5, 4.5)); // line 1, frame 5
    log.key('L');
    v.play(log, "lines");
    ASSERT_EQ(v.model->frame(), 5);
    const std::string saved = v.dir / "lines.json";
    const auto got = nlohmann::json::parse(slurp(saved));
    const auto want = nlohmann::json::parse(slurp(sourcePath("tests/viewer/expected_lines.json")));
    ASSERT_EQ(got["lines"].size(), want["lines"].size()) << got.dump();
    for (std::size_t l = 0; l < want["lines"].size(); ++l) {
        const auto& gk = got["lines"][l]["keys"];
        const auto& wk = want["lines"][l]["keys"];
        ASSERT_EQ(gk.size(), wk.size()) << got.dump();
        for (std::size_t k = 0; k < wk.size(); ++k) {
            EXPECT_EQ(gk[k]["frame"], wk[k]["frame"]);
            // clicks land on whole screen pixels, about 7 to an image pixel here: a centre within
            // half a screen pixel (0.08 image pixels), a direction (two clicks) within twice that
            for (int c = 0; c < 2; ++c) {
                EXPECT_NEAR(gk[k]["center"][c].get<double>(), wk[k]["center"][c].get<double>(), 0.08) << got.dump();
                EXPECT_NEAR(gk[k]["direction"][c].get<double>(), wk[k]["direction"][c].get<double>(), 0.16) << got.dump();
            }
        }
    }
    // what grow --kind shards reads
    const auto lines = solids::readCuttingLines(saved, 64, 48);
    EXPECT_EQ(lines.size(), 2u);
    const auto r = runCubist({"grow", v.opt.input, "--kind", "shards", "--lines", saved, "-o", v.dir / "shards.cbs"});
    EXPECT_EQ(r.status, 0) << r.err;
    // and the shards style draws from them now
    v.model->setStyle(style::StyleKind::Shards);
    v.window->refresh();
    EXPECT_EQ(v.model->style(), style::StyleKind::Shards);
    EXPECT_EQ(v.model->image().width, 64);
}

TEST(ViewerWindow, ShiftAndControlClicksMoveOnePointOfALine)
{
    NEED_DISPLAY();
    Viewer v("slice");
    Log log;
    log.key('l');
    log.click(v.window->displayOf2d(10.5, 20.5)).click(v.window->displayOf2d(40.5, 20.5)); // frame 0: horizontal
    for (int k = 0; k < 4; ++k) log.key('.');
    log.clickWith(v.window->displayOf2d(30.5, 30.5), 1); // frame 4: the centre moves, the direction stays
    for (int k = 0; k < 4; ++k) log.key('.');
    log.clickWith(v.window->displayOf2d(30.5, 0.5), 2); // frame 8: the direction turns up from (30.5, 30.5)
    v.play(log, "move-line");
    ASSERT_EQ(v.model->lines().size(), 1u);
    const auto& keys = v.model->lines()[0].keys;
    ASSERT_EQ(keys.size(), 3u);
    EXPECT_EQ(keys[1].frame, 4);
    EXPECT_NEAR(keys[1].center[0], 30.5, 0.08);
    EXPECT_NEAR(keys[1].center[1], 30.5, 0.08);
    EXPECT_NEAR(keys[1].direction[1] / keys[1].direction[0], 0, 1e-3); // still horizontal
    EXPECT_EQ(keys[2].frame, 8);
    EXPECT_NEAR(keys[2].center[0], 30.5, 0.08); // held from frame 4
    EXPECT_NEAR(keys[2].direction[0], 0, 0.1);
    EXPECT_NEAR(keys[2].direction[1], -30, 0.16);
}

TEST(ViewerWindow, PlaneKeysReproduceTheFramesShown)
{
    NEED_DISPLAY();
    Viewer v("slice");
    // key 0 at frame 0, key 1 at frame 3, key 2 at frame 7 after a drag along t
    Log log;
    log.key('k');
    for (int k = 0; k < 3; ++k) log.key('.');
    log.key('k');
    for (int k = 0; k < 4; ++k) log.key('.');
    v.play(log, "keys1");
    const Vec3 p{8, 40, v.model->plane().center.z};
    v.play(Log().drag(v.window->displayOf3d(p), v.window->displayOf3d({p.x, p.y, p.z + 3})).key('k').key('K'), "keys2");
    ASSERT_EQ(v.model->keyCount(), 3u);
    const auto shown = v.model->keyImages();
    const std::string keys = v.dir / "keys.json";
    const auto j = nlohmann::json::parse(slurp(keys));
    ASSERT_EQ(j["keys"].size(), 3u);
    EXPECT_EQ(j["keys"][0]["frame"], 0);
    EXPECT_EQ(j["keys"][1]["frame"], 3);
    EXPECT_EQ(j["keys"][2]["frame"], 7);
    EXPECT_GT(j["keys"][2]["center"][2].get<double>(), 7.5) << "the drag moved the third key's plane";
    const auto r = runCubist({"slice", v.opt.input, "--keys", keys, "--float", "-o", v.dir / "out.####.exr"});
    ASSERT_EQ(r.status, 0) << r.err;
    const int frames[3] = {0, 3, 7};
    for (int k = 0; k < 3; ++k) {
        char name[64];
        std::snprintf(name, sizeof name, "out.%04d.exr", frames[k] + 1);
        int w = 0, h = 0;
        Image img(0, 0, {});
        img.channels = {"R", "G", "B"};
        std::vector<float> ch[3];
        for (int c = 0; c < 3; ++c) ch[c] = readExrChannel(v.dir / name, img.channels[c], w, h);
        img.width = w;
        img.height = h;
        img.data.resize(std::size_t(w) * h * 3);
        for (std::size_t i = 0; i < std::size_t(w) * h; ++i)
            for (int c = 0; c < 3; ++c) img.data[i * 3 + c] = ch[c][i];
        // the same lattice sampled the same way: equal to float rounding of the plane's corners
        EXPECT_LT(maxRgbDifference(shown[k], img), 1e-4) << "key " << k;
    }
}

TEST(ViewerWindow, SliderChangesTheSavedStyleFile)
{
    NEED_DISPLAY();
    Viewer v("slice");
    ASSERT_EQ(v.window->sliderKeys().front(), "slice.saturation");
    const double before = v.model->param("slice.saturation");
    EXPECT_EQ(before, 1);
    v.play(Log().drag(v.window->sliderDisplay(0, before), v.window->sliderDisplay(0, 2.4)).key('S'), "slider");
    const auto p = style::readStyleParams(v.dir / "style.json");
    EXPECT_NEAR(p.slice.saturation, 2.4, 0.05);
    EXPECT_EQ(p.style, style::StyleKind::Slice);
}

TEST(ViewerWindow, ScreenshotMatchesTheBaseline)
{
    NEED_DISPLAY();
    Viewer v("slice");
    v.play(Log().key('.').key('.').key('p'), "shot");
    const cv::Mat got = cv::imread(v.dir / "shot_0000.png", cv::IMREAD_COLOR);
    const cv::Mat want = cv::imread(sourcePath("tests/viewer/baseline_slice.png"), cv::IMREAD_COLOR);
    ASSERT_FALSE(got.empty());
    ASSERT_FALSE(want.empty()) << "tests/viewer/baseline_slice.png";
    cv::Mat small;
    cv::resize(got, small, want.size(), 0, 0, cv::INTER_AREA);
    // Tolerance: at most 0.1% of the half-size pixels (125) differ by more than 24/255 in a
    // channel: text and line edges may move by a pixel between Mesa versions, while the
    // square one frame off (2 px right, 1 down) changes about 570 of them.
    int bad = 0;
    for (int y = 0; y < want.rows; ++y)
        for (int x = 0; x < want.cols; ++x)
            for (int c = 0; c < 3; ++c)
                if (std::abs(int(small.at<cv::Vec3b>(y, x)[c]) - int(want.at<cv::Vec3b>(y, x)[c])) > 24) {
                    ++bad;
                    break;
                }
    EXPECT_LE(bad, want.rows * want.cols / 1000) << bad << " pixels differ";
}

TEST(ViewerWindow, DragAtReducedResolutionRefinesWhenItEnds)
{
    NEED_DISPLAY();
    Viewer v("slice");
    // a tilted plane (a time plane stays at full resolution: its fast path is there)
    v.model->setPlane({31.5, 23.5, 6}, {0, 0.3, 1});
    v.window->refresh();
    const int full = v.model->image().width;
    ASSERT_GT(full, 32);
    // grab it 20 voxels along x from its centre (x lies in the plane), push along the normal
    const Vec3 p{11.5, 23.5, 6}, n = v.model->plane().normal;
    const auto a = v.window->displayOf3d(p), b = v.window->displayOf3d(p + 4.0 * n);
    Log log;
    log.move(a[0], a[1]).press(a[0], a[1]).move((a[0] + b[0]) / 2, (a[1] + b[1]) / 2);
    v.play(log, "half-drag");
    EXPECT_EQ(v.model->image().width, (full + 1) / 2) << "while dragging: half resolution";
    v.play(Log().release(b[0], b[1]), "drop");
    EXPECT_EQ(v.model->image().width, v.model->geometry(1).width) << "after the drag: full resolution";
    EXPECT_GT(v.model->plane().center.z, 6.5) << "the drag pushed the plane";
}

TEST(ViewerWindow, BackgroundRenderingShowsTheLastPlaneAsked)
{
    NEED_DISPLAY();
    Viewer v("slice", "", true);
    const Vec3 p{8, 40, 0};
    const auto a = v.window->displayOf3d(p), b = v.window->displayOf3d({p.x, p.y, 6});
    v.play(Log().drag(a, b, 20).key('.'), "drag-async");
    v.window->settle();
    const auto s = v.model->asyncStats();
    EXPECT_GE(s.requested, 21); // a frame per drag event, the end of the drag, the step
    EXPECT_EQ(s.requested, s.drawn + s.dropped + s.cancelled + s.failed) << "every request drawn, dropped or cancelled";
    EXPECT_EQ(s.failed, 0);
    // what is shown is the last plane asked for, at full resolution, as drawn in the foreground
    const Image shown = v.model->image();
    const auto g = v.model->shownGeometry(), want = v.model->geometry(1);
    EXPECT_EQ(shown.width, 64);
    EXPECT_EQ(g.origin.z, want.origin.z);
    EXPECT_GT(g.origin.z, 3.0);
    const Image& again = v.model->render(1);
    EXPECT_EQ(again.data, shown.data);
}

namespace {

/// Holds the render thread at the start of its requests (ViewerModel::setRenderHook) until
/// release(); a watchdog releases it after `limit` if the test has not, and says so: a window
/// event that waited for the frame in flight would otherwise hang the test. The limit is a
/// liveness bound, not a timing: the events under test do no rendering of their own.
class Latch {
public:
    explicit Latch(viewer::ViewerModel& m, std::chrono::seconds limit = std::chrono::seconds(120))
        : mReleased(mPromise.get_future().share())
    {
        m.setRenderHook([this] {
            ++mEntered;
            mReleased.wait();
        });
        mWatchdog = std::thread([this, limit] {
            std::unique_lock<std::mutex> l(mMutex);
            if (!mCv.wait_for(l, limit, [&] { return mDone; })) {
                mFired = true;
                releaseLocked();
            }
        });
    }
    ~Latch()
    {
        release();
        mWatchdog.join();
    }
    /// Waits (bounded) until the render thread holds a request here.
    bool waitHeld(int n = 1)
    {
        for (int i = 0; i < 120000 && mEntered < n; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        return mEntered >= n;
    }
    void release()
    {
        std::lock_guard<std::mutex> l(mMutex);
        mDone = true;
        releaseLocked();
        mCv.notify_all();
    }
    bool fired() const { return mFired; }
    int entered() const { return mEntered; }

private:
    void releaseLocked()
    {
        if (!mSet) mPromise.set_value();
        mSet = true;
    }
    std::promise<void> mPromise;
    std::shared_future<void> mReleased;
    std::atomic<int> mEntered{0};
    std::atomic<bool> mFired{false};
    std::mutex mMutex;
    std::condition_variable mCv;
    bool mDone = false, mSet = false;
    std::thread mWatchdog;
};

} // namespace

TEST(ViewerWindow, SliderAnswersWhileAFrameIsInFlightAndCancelsIt)
{
    NEED_DISPLAY();
    // showEveryMs huge: a frame in flight that a newer request makes stale is always abandoned
    Viewer v("slice", "", true, 1e12);
    v.window->settle();
    ASSERT_EQ(v.window->sliderKeys().at(1), "transform.time_shift"); // the clip is grey: saturation shows nothing
    ASSERT_EQ(v.model->param("transform.time_shift"), 0);
    const Image before = v.model->image();
    const auto s0 = v.model->asyncStats();
    Latch latch(*v.model);
    v.window->refresh(); // a frame the render thread starts and the latch holds
    ASSERT_TRUE(latch.waitHeld()) << "the render thread did not start the frame";
    // the slider dragged while that frame is in flight: the events change the model and ask
    // for frames, and return without waiting for the frame held
    v.play(Log().drag(v.window->sliderDisplay(1, 0.0), v.window->sliderDisplay(1, 3.0)), "slider-held");
    EXPECT_FALSE(latch.fired()) << "the slider's events waited for the frame in flight";
    EXPECT_NEAR(v.model->param("transform.time_shift"), 3, 0.2);
    const auto s1 = v.model->asyncStats();
    EXPECT_EQ(s1.drawn, s0.drawn) << "the held frame is not finished yet";
    EXPECT_GT(s1.requested, s0.requested + 1);
    latch.release();
    v.window->settle();
    const auto s = v.model->asyncStats();
    EXPECT_EQ(s.cancelled, 1) << "the frame held was stale when released: abandoned";
    EXPECT_EQ(s.requested, s.drawn + s.dropped + s.cancelled + s.failed);
    EXPECT_EQ(s.drawn, s0.drawn + 1) << "then only the newest request drawn";
    // what is shown is the shifted time's frame, as drawn in the foreground
    const Image shown = v.model->image();
    EXPECT_GT(maxRgbDifference(shown, before), 0.1) << "the time shift moved the square";
    EXPECT_EQ(v.model->render(1).data, shown.data);
}

TEST(ViewerWindow, FrameInFlightIsFinishedWhenNoneWasShownForLong)
{
    NEED_DISPLAY();
    // showEveryMs 0: a frame in flight is never abandoned, only requests not started
    Viewer v("slice", "", true, 0);
    v.window->settle();
    const auto s0 = v.model->asyncStats();
    Latch latch(*v.model);
    v.window->refresh();
    ASSERT_TRUE(latch.waitHeld());
    v.play(Log().key('.').key('.'), "steps-held"); // two requests: the first replaced unstarted
    latch.release();
    v.window->settle();
    const auto s = v.model->asyncStats();
    EXPECT_EQ(s.cancelled, 0);
    EXPECT_EQ(s.dropped, s0.dropped + 1);
    EXPECT_EQ(s.drawn, s0.drawn + 2) << "the held frame and the newest";
    EXPECT_EQ(v.model->shownGeometry().origin.z, 2);
}

TEST(ViewerWindow, FirstSwitchToAStyleBuildsItsSceneOffTheWindowThread)
{
    NEED_DISPLAY();
    Viewer v("mosaic", "", true);
    v.window->settle();
    ASSERT_FALSE(v.model->sceneReady(style::StyleKind::Tiles));
    Latch latch(*v.model);
    v.window->refresh();
    ASSERT_TRUE(latch.waitHeld());
    v.play(Log().key('c'), "switch-held"); // mosaic -> tiles, whose kd-tree is not built yet
    EXPECT_FALSE(latch.fired()) << "the switch waited for the render thread";
    EXPECT_EQ(v.model->style(), style::StyleKind::Tiles);
    EXPECT_EQ(v.window->sliderKeys().front(), "tiles.depth");
    EXPECT_FALSE(v.model->sceneReady(style::StyleKind::Tiles)) << "built on the window's thread";
    latch.release();
    v.window->settle();
    EXPECT_TRUE(v.model->sceneReady(style::StyleKind::Tiles));
    EXPECT_EQ(v.model->style(), style::StyleKind::Tiles);
    const Image shown = v.model->image();
    EXPECT_EQ(v.model->render(1).data, shown.data) << "the tiles frame shown";
}

TEST(ViewerWindow, StyleThatCannotBeMadeOnTheRenderThreadComesBack)
{
    NEED_DISPLAY();
    Viewer v("voronoi", "", true); // shards, next, has no cutting lines
    v.window->settle();
    v.play(Log().key('c'), "to-shards");
    EXPECT_EQ(v.model->style(), style::StyleKind::Shards) << "asked for; made on the render thread";
    v.window->settle();
    EXPECT_EQ(v.model->style(), style::StyleKind::Voronoi) << "shards could not be made: the style before";
    EXPECT_NE(v.model->message().find("cutting lines"), std::string::npos) << v.model->message();
    EXPECT_EQ(v.window->sliderKeys().front(), "voronoi.radius");
    EXPECT_EQ(v.model->asyncStats().failed, 1);
    v.play(Log().key('c'), "skip-shards");
    EXPECT_EQ(v.model->style(), style::StyleKind::Mosaic) << "shards skipped from then on";
    v.window->settle();
    EXPECT_EQ(v.model->style(), style::StyleKind::Mosaic);
}

TEST(ViewerWindow, KdSurfacesAreWhatGrowVtpWrites)
{
    NEED_DISPLAY();
    Viewer v("tiles");
    EXPECT_TRUE(v.window->kdSurfaceQuads().empty()) << "hidden until v";
    v.play(Log().key('v'), "kd");
    const auto quads = v.window->kdSurfaceQuads();
    ASSERT_FALSE(quads.empty());
    // the same solids through output::writeSolidsVtp, what grow --vtp calls, read back
    const auto solids = v.model->solids();
    ASSERT_TRUE(solids);
    const std::string vtp = v.dir / "kd.vtp";
    output::writeSolidsVtp(*solids, vtp);
    vtkNew<vtkXMLPolyDataReader> reader;
    reader->SetFileName(vtp.c_str());
    reader->Update();
    vtkPolyData* pd = reader->GetOutput();
    ASSERT_EQ(pd->GetNumberOfPolys(), vtkIdType(quads.size()));
    vtkNew<vtkIdList> ids;
    auto* polys = pd->GetPolys();
    polys->InitTraversal();
    double worst = 0;
    for (std::size_t q = 0; polys->GetNextCell(ids); ++q) {
        ASSERT_EQ(ids->GetNumberOfIds(), 4);
        for (int k = 0; k < 4; ++k) {
            double p[3];
            pd->GetPoint(ids->GetId(k), p);
            worst = std::max({worst, std::fabs(p[0] - quads[q][k].x), std::fabs(p[1] - quads[q][k].y),
                              std::fabs(p[2] - quads[q][k].z)});
        }
    }
    EXPECT_LT(worst, 1e-9);
    v.play(Log().key('v'), "kd-off");
    EXPECT_TRUE(v.window->kdSurfaceQuads().empty());
}

TEST(ViewerModel, RecipeSetsTheFirstStylesSolids)
{
    // paint's worms with a smaller separation than its default (6): more strokes on the plane
    TempDir dir;
    viewer::ViewerOptions o;
    o.input = dir / "clip";
    std::filesystem::copy(sourcePath("data-samples/moving_square"), o.input);
    o.style = "paint";
    viewer::ViewerModel plain(o);
    plain.render();
    spit(dir / "recipe.json", "{\"separation\": 3, \"min_separation\": 2}");
    o.recipe = dir / "recipe.json";
    viewer::ViewerModel dense(o);
    dense.render();
    EXPECT_GT(dense.primitives(), plain.primitives() + plain.primitives() / 2)
        << dense.primitives() << " strokes against " << plain.primitives();
    EXPECT_GT(dense.solids()->size(), plain.solids()->size());
}

TEST(ViewerModel, GlBackendShowsWhatTheCpuShows)
{
    // modules/gl on its own thread (its EGL context never current where VTK's is): the same
    // image as the CPU rasteriser, on a time plane and a tilted one
    TempDir dir;
    viewer::ViewerOptions o;
    o.input = dir / "clip";
    std::filesystem::copy(sourcePath("data-samples/moving_square"), o.input);
    o.style = "mosaic";
    viewer::ViewerModel cpu(o);
    o.backend = "gl";
    std::unique_ptr<viewer::ViewerModel> gl;
    try {
        gl = std::make_unique<viewer::ViewerModel>(o);
    } catch (const Error& e) {
        GTEST_SKIP() << "no OpenGL here: " << e.what();
    }
    for (const Vec3 n : {Vec3{0, 0, 1}, Vec3{0, 0.3, 1}}) {
        cpu.setPlane({31.5, 23.5, 7}, n);
        gl->setPlane({31.5, 23.5, 7}, n);
        EXPECT_LE(maxRgbDifference(cpu.render(), gl->render()), 1e-6) << n.y;
    }
}

// --- bad input: no window, one line naming the file, exit 1 (DISPLAY unset: the files are
// checked before any display is asked for) ---------------------------------------------------

namespace {
RunResult viewWithoutDisplay(std::vector<std::string> args)
{
    const char* d = std::getenv("DISPLAY");
    const std::string saved = d ? d : "";
    unsetenv("DISPLAY");
    args.insert(args.begin(), "view");
    auto r = runCubistFor(60, args);
    if (d) setenv("DISPLAY", saved.c_str(), 1);
    return r;
}
} // namespace

TEST(ViewerCli, Help)
{
    const auto r = viewWithoutDisplay({"--help"});
    EXPECT_EQ(r.status, 0) << r.err;
    for (const char* w : {"Usage:", "input", "--style", "--lines", "--recipe", "--backend", "--benchmark", "--events", "--drag-scale", "--with", "--with-params", "--compose"})
        EXPECT_NE(r.out.find(w), std::string::npos) << w << "\n" << r.out;
}

TEST(ViewerCli, BadInputOpensNoWindow)
{
    TempDir dir;
    const std::string clip = sourcePath("data-samples/moving_square");
    expectErrorLine(viewWithoutDisplay({dir / "missing.mp4"}), {"missing.mp4"});
    expectErrorLine(viewWithoutDisplay({clip, "--params", dir / "nostyle.json"}), {"nostyle.json"});
    spit(dir / "bad_style.json", "{\"paint\": {\"fraction\": 7}}");
    expectErrorLine(viewWithoutDisplay({clip, "--params", dir / "bad_style.json"}), {"bad_style.json", "fraction"});
    expectErrorLine(viewWithoutDisplay({clip, "--lines", dir / "nolines.json"}), {"nolines.json"});
    spit(dir / "bad_lines.json", "{\"lines\": [{\"keys\": []}]}");
    expectErrorLine(viewWithoutDisplay({clip, "--lines", dir / "bad_lines.json"}), {"bad_lines.json"});
    std::filesystem::create_directory(dir / "a_folder.json");
    expectErrorLine(viewWithoutDisplay({clip, "--lines", dir / "a_folder.json"}), {"a_folder.json"});
    expectErrorLine(viewWithoutDisplay({clip, "--style", "cubes"}), {"--style", "cubes"});
    expectErrorLine(viewWithoutDisplay({clip, "--style", "paint", "--recipe", dir / "norecipe.json"}), {"norecipe.json"});
    spit(dir / "bad_recipe.json", "{\"separation\": -1}");
    expectErrorLine(viewWithoutDisplay({clip, "--style", "paint", "--recipe", dir / "bad_recipe.json"}),
                    {"bad_recipe.json", "separation"});
    spit(dir / "recipe.json", "{\"separation\": 4}");
    expectErrorLine(viewWithoutDisplay({clip, "--style", "mosaic", "--recipe", dir / "recipe.json"}),
                    {"recipe.json", "mosaic", "no solids"});
    // good files and no display: the display named, still one line
    expectErrorLine(viewWithoutDisplay({clip, "--style", "slice"}), {"display"});
}

TEST(ViewerCli, GlContextThatCannotBeMadeIsOneLine)
{
    NEED_DISPLAY();
    TempDir dir;
    std::filesystem::copy(sourcePath("data-samples/moving_square"), dir / "clip");
    setenv("CUBIST_GL_PLATFORM", "device:99", 1);
    const auto r = runCubistFor(120, {"view", dir / "clip", "--style", "slice", "--backend", "gl", "--benchmark", "2"});
    unsetenv("CUBIST_GL_PLATFORM");
    expectErrorLine(r, {"--backend gl", "device:99", "--backend cpu"});
    const auto ok = runCubistFor(120, {"view", dir / "clip", "--style", "slice", "--backend", "cpu", "--benchmark", "2"});
    EXPECT_EQ(ok.status, 0) << ok.err;
    EXPECT_NE(ok.out.find("frames/s"), std::string::npos) << ok.out;
}
