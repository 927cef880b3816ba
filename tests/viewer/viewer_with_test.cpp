// cubist view --with (issue 14, item 5): several cubes at once in the viewer. The frame shown
// is the two inputs drawn by one style on one plane and composed as `cubist render --with`
// composes them (checked against what render writes for the same planes), the sliders act on
// the first input only, and refusals are one line before any window.
#include "test_support.h"

#include <cubist/core/error.h>
#include <cubist/style/params.h>
#include <cubist/viewer/model.h>
#include <cubist/viewer/window.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>

using namespace cubist;
using namespace cubist::test;

namespace {

bool haveDisplay() { return std::getenv("DISPLAY") && *std::getenv("DISPLAY"); }

#define NEED_DISPLAY()                                                                       \
    if (!haveDisplay()) GTEST_SKIP() << "no $DISPLAY: ctest runs this under xvfb-run"

/// A frame render wrote (--float: RGB exactly as composed), row 0 at the top.
Image readFrame(const std::string& path)
{
    Image img(0, 0, {});
    img.channels = {"R", "G", "B"};
    std::vector<float> ch[3];
    int w = 0, h = 0;
    for (int c = 0; c < 3; ++c) ch[c] = readExrChannel(path, img.channels[c], w, h);
    img.width = w;
    img.height = h;
    img.data.resize(std::size_t(w) * h * 3);
    for (std::size_t i = 0; i < std::size_t(w) * h; ++i)
        for (int c = 0; c < 3; ++c) img.data[i * 3 + c] = ch[c][i];
    return img;
}

/// The largest |a - b| over R, G, B (a may have more channels); 1e9 for different sizes.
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

/// Two inputs of the same size (64 x 48 x 16): a copy of the embedded clip and a synthetic
/// sequence, each with its own cache in a temporary folder.
struct Inputs {
    TempDir dir;
    std::string a, b;
    Inputs()
    {
        a = dir / "clip";
        std::filesystem::copy(sourcePath("data-samples/moving_square"), a);
        b = dir / "seq";
        writePngSequence(b, 64, 48, 16);
    }
};

/// A rectangle of an image: columns x0..x0+w-1, all rows, RGB.
std::vector<float> columns(const Image& img, int x0, int w)
{
    std::vector<float> out;
    for (int y = 0; y < img.height; ++y)
        for (int x = x0; x < x0 + w; ++x)
            for (int c = 0; c < 3; ++c) out.push_back(img.at(x, y, c));
    return out;
}

} // namespace

// The window's picture is the composed frame, and it is what `render A --with B` writes for
// the same planes: a time plane (pixel-exact) and an oblique one recorded as a plane key
// (render --keys; both with --whole, the solids grown over the whole clip as the viewer grows
// them; within 1e-4, float rounding of the key's corners, as PlaneKeysReproduceTheFramesShown).
TEST(ViewerWith, ComposedFrameIsWhatRenderWithWrites)
{
    NEED_DISPLAY();
    Inputs in;
    spit(in.dir / "b.json", "{\"style\": \"paint\", \"paint\": {\"width\": 9, \"saturation\": 0.2}}");
    viewer::ViewerOptions o;
    o.input = in.a;
    o.style = "paint";
    o.with = in.b;
    o.withParams = in.dir / "b.json";
    o.saveKeys = in.dir / "keys.json";
    viewer::ViewerModel model(o);
    ASSERT_TRUE(model.composed());
    EXPECT_EQ(model.tilesAcross(), 2);
    EXPECT_EQ(model.tilesDown(), 1);
    viewer::WindowOptions w;
    w.width = 1000;
    w.height = 500;
    viewer::ViewerWindow window(model, w);
    model.step(3);
    window.refresh();
    const Image shown = model.image();
    ASSERT_EQ(shown.width, 128);
    ASSERT_EQ(shown.height, 48);
    EXPECT_EQ(window.pictureSize()[0], 128) << "the 2D view shows the composed frame";
    EXPECT_EQ(window.pictureSize()[1], 48);
    // the two halves differ (different inputs, different style files)
    EXPECT_NE(columns(shown, 0, 64), columns(shown, 64, 64));
    auto r = runCubist({"render", in.a, "--style", "paint", "--with", in.b, "--with-params", in.dir / "b.json", "--time",
                        "0:3", "--whole", "--float", "-o", in.dir / "out"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(maxRgbDifference(shown, readFrame(in.dir / "out/paint.0004.exr")), 0) << "time plane at frame 3";

    model.setPlane({31.5, 23.5, 3}, {0, 0.3, 1});
    window.refresh();
    const Image oblique = model.image();
    EXPECT_EQ(oblique.width, 2 * model.shownGeometry().width);
    model.addKey();
    model.saveKeys(o.saveKeys);
    r = runCubist({"render", in.a, "--style", "paint", "--with", in.b, "--with-params", in.dir / "b.json", "--keys",
                   o.saveKeys, "--whole", "--float", "-o", in.dir / "outk"});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_LT(maxRgbDifference(oblique, readFrame(in.dir / "outk/paint.0004.exr")), 1e-4) << "oblique plane, key at frame 3";
}

// On the render thread (what `cubist view` uses) the composed frame shown is the one drawn in
// the foreground for the same plane.
TEST(ViewerWith, BackgroundFrameIsTheForegroundOne)
{
    NEED_DISPLAY();
    Inputs in;
    viewer::ViewerOptions o;
    o.input = in.a;
    o.style = "paint";
    o.with = in.b;
    o.compose = "above";
    viewer::ViewerModel model(o);
    viewer::WindowOptions w;
    w.width = 1000;
    w.height = 500;
    w.background = true;
    viewer::ViewerWindow window(model, w);
    model.step(2);
    model.setPlane({31.5, 23.5, 2}, {0, 0.2, 1});
    window.refresh();
    window.settle();
    const Image shown = model.image();
    EXPECT_EQ(shown.height, 2 * model.shownGeometry().height);
    EXPECT_EQ(window.pictureSize()[1], shown.height);
    EXPECT_EQ(model.asyncStats().failed, 0);
    EXPECT_EQ(model.render(1).data, shown.data);
}

// A style the second input cannot make (shards: only the first's style file has cutting
// lines) comes back to the style before, on the render thread as for one input.
TEST(ViewerWith, StyleTheSecondCannotMakeComesBack)
{
    NEED_DISPLAY();
    Inputs in;
    spit(in.dir / "a.json", "{\"style\": \"slice\", \"shards\": {\"lines\": \"" +
                                sourcePath("tests/viewer/expected_lines.json") + "\"}}");
    spit(in.dir / "b.json", "{\"style\": \"slice\"}");
    viewer::ViewerOptions o;
    o.input = in.a;
    o.params = in.dir / "a.json";
    o.with = in.b;
    o.withParams = in.dir / "b.json";
    viewer::ViewerModel model(o);
    viewer::WindowOptions w;
    w.width = 1000;
    w.height = 500;
    w.background = true;
    viewer::ViewerWindow window(model, w);
    const Image before = model.image();
    model.setStyle(style::StyleKind::Shards);
    window.refresh();
    window.settle();
    EXPECT_EQ(model.style(), style::StyleKind::Slice) << "shards could not be made for the second input: the style before";
    EXPECT_NE(model.message().find("cutting lines"), std::string::npos) << model.message();
    EXPECT_EQ(model.asyncStats().failed, 1);
    window.refresh();
    window.settle();
    EXPECT_EQ(model.image().data, before.data) << "the slice frames again";
}

// Blend and above, the model alone (no window): what render --with writes.
TEST(ViewerWith, BlendAndAboveAreWhatRenderWithWrites)
{
    Inputs in;
    for (const std::string mode : {"blend:0.3", "above"}) {
        viewer::ViewerOptions o;
        o.input = in.a;
        o.style = "slice";
        o.with = in.b;
        o.compose = mode;
        viewer::ViewerModel model(o);
        model.step(5);
        const Image shown = model.render();
        EXPECT_EQ(shown.width, 64) << mode;
        EXPECT_EQ(shown.height, mode == "above" ? 96 : 48) << mode;
        const std::string out = in.dir / ("out_" + mode.substr(0, 5));
        const auto r = runCubist({"render", in.a, "--style", "slice", "--with", in.b, "--compose", mode, "--time", "0:5",
                                  "--float", "-o", out});
        ASSERT_EQ(r.status, 0) << r.err;
        EXPECT_EQ(maxRgbDifference(shown, readFrame(out + "/slice.0006.exr")), 0) << mode;
    }
}

// The sliders act on the first input only: a slider dragged changes the left half of the
// frame shown, and leaves the second input's half bit for bit as it was.
TEST(ViewerWith, SliderChangesTheFirstInputOnly)
{
    NEED_DISPLAY();
    Inputs in;
    viewer::ViewerOptions o;
    o.input = in.b; // the synthetic sequence first: its colours show the saturation
    o.style = "slice";
    o.with = in.a;
    o.saveParams = in.dir / "style.json";
    viewer::ViewerModel model(o);
    viewer::WindowOptions w;
    w.width = 1000;
    w.height = 500;
    viewer::ViewerWindow window(model, w);
    ASSERT_EQ(window.sliderKeys().front(), "slice.saturation");
    const Image before = model.image();
    ASSERT_EQ(before.width, 128);
    const auto a = window.sliderDisplay(0, 1.0), b = window.sliderDisplay(0, 2.4);
    std::ostringstream log;
    log << "# StreamVersion 1.1\n";
    const auto ev = [&](const char* name, double x, double y) {
        log << name << " " << std::lround(x) << " " << std::lround(y) << " 0 0 0 0\n";
    };
    ev("MouseMoveEvent", a[0], a[1]);
    ev("LeftButtonPressEvent", a[0], a[1]);
    for (int k = 1; k <= 8; ++k) ev("MouseMoveEvent", a[0] + (b[0] - a[0]) * k / 8, a[1] + (b[1] - a[1]) * k / 8);
    ev("LeftButtonReleaseEvent", b[0], b[1]);
    window.playEvents(log.str());
    EXPECT_NEAR(model.param("slice.saturation"), 2.4, 0.1);
    const Image after = model.image();
    ASSERT_EQ(after.width, 128);
    EXPECT_NE(columns(after, 0, 64), columns(before, 0, 64)) << "the first input's half follows the slider";
    EXPECT_EQ(columns(after, 64, 64), columns(before, 64, 64)) << "the second input's half is unchanged";
}

// --- refusals: one line, exit 1, no window ---------------------------------------------------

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

TEST(ViewerWith, BadSecondInputIsOneLineBeforeAnyWindow)
{
    Inputs in;
    expectErrorLine(viewWithoutDisplay({in.a, "--style", "slice", "--with", in.dir / "missing"}), {"missing", "--with"});
    expectErrorLine(viewWithoutDisplay({in.a, "--style", "slice", "--with", in.b, "--compose", "sideways"}),
                    {"--compose", "sideways"});
    expectErrorLine(viewWithoutDisplay({in.a, "--style", "slice", "--with", in.b, "--compose", "blend:2"}),
                    {"--compose", "blend:2"});
    expectErrorLine(viewWithoutDisplay({in.a, "--style", "slice", "--compose", "above"}), {"--compose", "without --with"});
    expectErrorLine(viewWithoutDisplay({in.a, "--style", "slice", "--with-params", in.dir / "x.json"}),
                    {"--with-params", "without --with"});
    spit(in.dir / "voronoi.json", "{\"style\": \"voronoi\"}");
    spit(in.dir / "paint.json", "{\"style\": \"paint\"}");
    expectErrorLine(viewWithoutDisplay({in.a, "--params", in.dir / "voronoi.json", "--with", in.b, "--with-params",
                                        in.dir / "paint.json"}),
                    {"--with-params", "style"});
    spit(in.dir / "bad.json", "{\"paint\": {\"fraction\": 7}}");
    expectErrorLine(viewWithoutDisplay({in.a, "--style", "paint", "--with", in.b, "--with-params", in.dir / "bad.json"}),
                    {"bad.json", "fraction"});
    expectErrorLine(viewWithoutDisplay({in.a, "--style", "paint", "--with", in.b, "--solids", in.dir / "s.cbs"}),
                    {"--with", "--solids"});
}

TEST(ViewerWith, SecondInputOfAnotherSizeIsRefusedBeforeAnyWindow)
{
    NEED_DISPLAY(); // the sizes are known once the scenes are read, after the display is checked
    Inputs in;
    writePngSequence(in.dir / "small", 32, 48, 16);
    const auto r = runCubistFor(120, {"view", in.a, "--style", "slice", "--with", in.dir / "small", "--events",
                                      sourcePath("tests/viewer/switch_styles.log")});
    const std::string line = expectErrorLine(r, {"--with", "small", "32x48x16", "64x48x16", "same size"});
    EXPECT_EQ(r.out, "") << "nothing shown or written";
}
