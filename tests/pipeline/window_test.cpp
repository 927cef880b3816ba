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
