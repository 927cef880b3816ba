// Issue 12: flow that holds still where nothing observable moves. The flow confidence, the
// noise estimate, the generated clip with known flow (tests/support/static_clip.h), the
// grid the flow is stored in, and the extremes.
#include <cubist/analysis/cache.h>
#include <cubist/analysis/flow.h>
#include <cubist/core/srgb.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "cube_fixtures.h"
#include "static_clip.h"

#include <algorithm>
#include <cmath>
#include <gtest/gtest.h>
#include <opencv2/video/tracking.hpp>

using namespace cubist;
using namespace cubist::analysis;

namespace {

double mean(const std::vector<float>& v)
{
    double s = 0;
    for (float x : v) s += x;
    return v.empty() ? 0 : s / double(v.size());
}

/// A clip small enough for the tests: 320x240, the disc (radius 40) at its default velocity.
test::StaticClipOptions smallClip(int frames)
{
    test::StaticClipOptions o;
    o.width = 320;
    o.height = 240;
    o.frames = frames;
    return o;
}

struct ClipFlowError {
    double staticIssue = 0; ///< mean |flow| where the issue's static-background mask holds
    double staticTrue = 0;  ///< mean |flow| on the truly static background
    double object = 0;      ///< mean |flow - v| on the disc, 3 px inside its edge
    std::int64_t nIssue = 0, nTrue = 0, nObject = 0;
};

ClipFlowError clipFlowError(const test::StaticClipOptions& o, const FlowOptions& fo)
{
    auto cube = test::staticClipCube(o);
    computeFlow(cube, fo);
    const auto frames = test::staticClipFrames(o);
    ClipFlowError e;
    const double r = test::staticClipRadius(o) - 3;
    for (int t = 0; t + 1 < o.frames; ++t) {
        std::vector<float> f;
        volume::readFrame(cube, kFlowField, t, f);
        const auto issue = test::staticBackgroundMask(frames[t], frames[t + 1]);
        const auto truth = test::staticClipTrueStatic(o, t);
        double cx, cy;
        test::staticClipCentre(o, t, cx, cy);
        for (int y = 0; y < o.height; ++y)
            for (int x = 0; x < o.width; ++x) {
                const std::size_t i = std::size_t(y) * o.width + x;
                const double m = std::hypot(f[i * 3], f[i * 3 + 1]);
                if (issue[i]) e.staticIssue += m, ++e.nIssue;
                if (truth[i]) e.staticTrue += m, ++e.nTrue;
                if (std::hypot(x + 0.5 - cx, y + 0.5 - cy) < r)
                    e.object += std::hypot(f[i * 3] - o.vx, f[i * 3 + 1] - o.vy), ++e.nObject;
            }
    }
    e.staticIssue /= double(std::max<std::int64_t>(1, e.nIssue));
    e.staticTrue /= double(std::max<std::int64_t>(1, e.nTrue));
    e.object /= double(std::max<std::int64_t>(1, e.nObject));
    return e;
}

} // namespace

TEST(FlowConfidence, ParsesItsNamesAndRefusesOthers)
{
    for (auto c : {FlowConfidence::None, FlowConfidence::Change, FlowConfidence::ChangeAndStructure})
        EXPECT_EQ(parseFlowConfidence(toString(c)), c);
    EXPECT_EQ(FlowOptions{}.confidence, FlowConfidence::Change);
    try {
        parseFlowConfidence("fb");
        FAIL() << "no throw";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("FlowOptions::confidence 'fb'"), std::string::npos) << e.what();
    }
    auto c = test::greyVideo(16, 16, 2, [](double, double, double) { return 0.5; });
    FlowOptions o;
    o.changeLow = 2;
    o.changeHigh = 1;
    EXPECT_THROW(computeFlow(c, o), ValueError);
    o = FlowOptions{};
    o.noiseLevel = -1;
    EXPECT_THROW(computeFlow(c, o), ValueError);
}

TEST(FlowConfidence, IsZeroOnAFlatImageAndItsFlowIsZero)
{
    for (double v : {0.0, 0.18, 1.0}) {
        auto c = test::greyVideo(64, 48, 3, [&](double, double, double) { return v; });
        for (auto conf : {FlowConfidence::Change, FlowConfidence::ChangeAndStructure}) {
            FlowOptions o;
            o.confidence = conf;
            for (int t = 0; t < 2; ++t) {
                const auto k = flowConfidence(c, t, o);
                ASSERT_EQ(k.size(), std::size_t(64 * 48));
                EXPECT_EQ(*std::max_element(k.begin(), k.end()), 0.0f) << v << " " << toString(conf);
            }
            computeFlow(c, o);
            for (int t = 0; t < 3; ++t) {
                std::vector<float> f;
                volume::readFrame(c, kFlowField, t, f);
                for (std::size_t i = 0; i < f.size(); i += 3) {
                    ASSERT_EQ(f[i], 0.0f);
                    ASSERT_EQ(f[i + 1], 0.0f);
                    ASSERT_EQ(f[i + 2], 1.0f);
                }
            }
        }
        FlowOptions none;
        none.confidence = FlowConfidence::None;
        const auto k = flowConfidence(c, 0, none);
        EXPECT_EQ(*std::min_element(k.begin(), k.end()), 1.0f);
    }
}

TEST(FlowConfidence, IsZeroOnTheNoisyStaticBackground)
{
    // The clip without its disc: flat grey, block noise and sensor noise, nothing moves.
    auto o = smallClip(3);
    o.radius = 0;
    auto c = test::staticClipCube(o);
    for (int t = 0; t < 2; ++t) {
        const auto k = flowConfidence(c, t);
        EXPECT_LT(mean(k), 0.001) << t;
    }
    FlowOptions none;
    none.confidence = FlowConfidence::None;
    EXPECT_EQ(mean(flowConfidence(c, 0, none)), 1.0);
}

TEST(FlowConfidence, IsNearOneOnATexturedTranslation)
{
    // The disc's texture filling the frame, moving at (1.37, 0.61) px per frame, with the
    // clip's sensor noise.
    auto o = smallClip(3);
    o.radius = 1000;
    o.x0 = 160;
    o.y0 = 120;
    auto c = test::staticClipCube(o);
    for (auto conf : {FlowConfidence::Change, FlowConfidence::ChangeAndStructure}) {
        FlowOptions fo;
        fo.confidence = conf;
        for (int t = 0; t < 2; ++t) {
            const auto k = flowConfidence(c, t, fo);
            EXPECT_GT(mean(k), 0.99) << toString(conf) << " " << t;
        }
    }
}

TEST(FlowConfidence, NoiseEstimateFollowsTheSensorNoise)
{
    // Luma of three channels with independent noise sigma s: 0.75 s, plus the rounding of
    // the 8-bit luma (0.29).
    for (double s : {1.0, 2.0, 4.0}) {
        auto o = smallClip(1);
        o.sensorNoise = s;
        auto c = test::staticClipCube(o);
        const double expected = std::sqrt(0.75 * s * 0.75 * s + 0.29 * 0.29);
        EXPECT_NEAR(frameNoiseLevel(c, 0), expected, 0.2 * expected) << s;
    }
    auto flat = test::greyVideo(40, 30, 1, [](double, double, double) { return 0.3; });
    EXPECT_EQ(frameNoiseLevel(flat, 0), kMinNoiseLevel);
    auto tiny = test::greyVideo(2, 2, 1, [](double x, double, double) { return 0.3 * x; });
    EXPECT_EQ(frameNoiseLevel(tiny, 0), kMinNoiseLevel);
    EXPECT_THROW(frameNoiseLevel(flat, 1), ValueError);
}

TEST(FlowConfidence, TheGeneratedClipHoldsStillAndTheObjectMoves)
{
    const auto o = smallClip(6);
    const ClipFlowError e = clipFlowError(o, FlowOptions{});
    ASSERT_GT(e.nIssue, 100000);
    ASSERT_GT(e.nObject, 10000);
    EXPECT_LE(e.staticIssue, 0.1);
    EXPECT_LE(e.staticTrue, 0.1);
    EXPECT_LE(e.object, 0.25) << "velocity (" << o.vx << ", " << o.vy << ")";
    // The clip is the issue's case: without the confidence DIS moves the static background.
    FlowOptions none;
    none.confidence = FlowConfidence::None;
    const ClipFlowError raw = clipFlowError(o, none);
    EXPECT_GT(raw.staticIssue, 0.3);
    EXPECT_LE(raw.object, 0.25);
}

TEST(FlowConfidence, AKnownNoiseLevelReplacesTheEstimate)
{
    // A noise level far above the clip's gates the moving disc as well.
    auto o = smallClip(2);
    auto c = test::staticClipCube(o);
    FlowOptions loud;
    loud.noiseLevel = 200;
    EXPECT_EQ(mean(flowConfidence(c, 0, loud)), 0.0);
    FlowOptions est;
    EXPECT_GT(mean(flowConfidence(c, 0, est)), 0.05); // the disc's box
}

TEST(FlowConfidence, TheCacheKeyNamesTheConfidence)
{
    auto c = test::greyVideo(16, 16, 2, [](double, double, double) { return 0.5; });
    AnalysisRequest a = parseFieldList("flow"), b = a, d = a;
    b.flowOptions.confidence = FlowConfidence::None;
    d.flowOptions.changeHigh = 3;
    EXPECT_NE(cacheKey(c, "x.vdb", "flow", a), cacheKey(c, "x.vdb", "flow", b));
    EXPECT_NE(cacheKey(c, "x.vdb", "flow", a), cacheKey(c, "x.vdb", "flow", d));
}

// The flow grid is built block by block, blocks of one value as tiles: what it stores must be
// what was computed, at every voxel of every frame size, and nothing outside the cube.
TEST(FlowGrid, StoresEveryVoxelOfOddSizesAndNothingOutside)
{
    for (const auto& [W, H, D] : std::vector<std::array<int, 3>>{{37, 21, 11}, {64, 48, 16}, {9, 17, 8}, {70, 33, 9}}) {
        // A static flat left half (confidence 0: tiles) and a translating texture on the right.
        auto c = test::greyVideo(W, H, D, [&](double x, double y, double t) {
            return x < W / 2 ? 0.4 : 0.5 + 0.2 * std::sin(0.7 * (x - 1.1 * t)) * std::cos(0.5 * y + 0.3 * x);
        });
        computeFlow(c);
        const auto g = volume::vec3Grid(c, kFlowField);
        EXPECT_EQ(g->activeVoxelCount(), openvdb::Index64(W) * H * D) << W << "x" << H << "x" << D;
        const auto bbox = g->evalActiveVoxelBoundingBox();
        EXPECT_EQ(bbox.min(), openvdb::Coord(0, 0, 0));
        EXPECT_EQ(bbox.max(), openvdb::Coord(W - 1, H - 1, D - 1));
        double lo = 1e30, hi = -1e30;
        for (int t = 0; t < D; ++t) {
            std::vector<float> f;
            volume::readFrame(c, kFlowField, t, f);
            for (std::size_t i = 0; i < f.size(); i += 3) {
                ASSERT_EQ(f[i + 2], 1.0f);
                lo = std::min({lo, double(f[i]), double(f[i + 1]), 1.0});
                hi = std::max({hi, double(f[i]), double(f[i + 1]), 1.0});
            }
            // The static half holds still (its change is 0).
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W / 2 - 8; ++x) ASSERT_EQ(f[(std::size_t(y) * W + x) * 3], 0.0f);
        }
        EXPECT_EQ(g->metaValue<double>("value_min"), lo);
        EXPECT_EQ(g->metaValue<double>("value_max"), hi);
    }
}

// The stored flow is the method's flow times the confidence, voxel for voxel, in the blocks
// that became tiles (the static background) and in the leaves alike.
TEST(FlowGrid, StoresTheMethodsFlowTimesTheConfidence)
{
    auto o = smallClip(11);
    o.width = 100;
    o.height = 70;
    o.radius = 15;
    o.x0 = 40;
    o.y0 = 30;
    auto gated = test::staticClipCube(o), raw = gated;
    FlowOptions none;
    none.confidence = FlowConfidence::None;
    computeFlow(gated);
    volume::Cube plain;
    plain.info = raw.info;
    volume::setGrid(plain, volume::findGrid(raw, volume::kColorField));
    computeFlow(plain, none);
    std::int64_t zero = 0, moving = 0;
    for (int t = 0; t < o.frames; ++t) {
        std::vector<float> g, p;
        volume::readFrame(gated, kFlowField, t, g);
        volume::readFrame(plain, kFlowField, t, p);
        const auto c = flowConfidence(gated, std::min(t, o.frames - 2));
        for (std::size_t i = 0; i < c.size(); ++i) {
            const float dx = c[i] > 0 ? p[i * 3] * c[i] : 0.0f, dy = c[i] > 0 ? p[i * 3 + 1] * c[i] : 0.0f;
            ASSERT_EQ(g[i * 3], dx + 0.0f) << "frame " << t << " voxel " << i;
            ASSERT_EQ(g[i * 3 + 1], dy + 0.0f) << "frame " << t << " voxel " << i;
            ASSERT_EQ(g[i * 3 + 2], 1.0f);
            zero += c[i] == 0;
            moving += std::hypot(g[i * 3], g[i * 3 + 1]) > 1;
        }
    }
    EXPECT_GT(zero, 11 * 100 * 70 / 2); // mostly static
    EXPECT_GT(moving, 11 * 300);        // the disc moves
    // The static blocks of the first 8 frames are tiles (the last 3 frames, a partial slab,
    // are leaves either way): the gated grid holds fewer leaves.
    const auto& gt = volume::vec3Grid(gated, kFlowField)->tree();
    EXPECT_GT(gt.activeTileCount(), 0u);
    EXPECT_LT(gt.leafCount(), volume::vec3Grid(plain, kFlowField)->tree().leafCount());
}

// Long cubes: the flows of a slab are stored together (two sets of slab frames in turn, the
// store of one overlapping the next one's flows) and the last frame repeats the last pair's
// flow, also when it starts a slab of its own (25 frames). Each frame must hold DIS's own
// flow of its pair, DIS chained as computeFlow chains it (each pair starts from the one
// before), bit for bit: grey frames of exact sRGB codes, so that both see the same 8-bit frames.
TEST(FlowGrid, LongCubesStoreEveryPairsOwnFlow)
{
    const int W = 160, H = 120; // DIS fast's finest level fits: no change of scales
    auto code = [](int x, int y, int t) {
        const double u = x - 1.3 * t, v = y + 0.7 * t;
        return int(std::lround(128 + 60 * std::sin(0.21 * u) * std::cos(0.17 * v) + 30 * std::sin(0.05 * (u + v))));
    };
    for (int D : {25, 26}) {
        auto c = test::greyVideo(W, H, D, [&](double x, double y, double t) {
            return srgbToLinear(code(int(x), int(y), int(t)) / 255.0);
        });
        FlowOptions o;
        o.confidence = FlowConfidence::None;
        computeFlow(c, o);
        auto dis = cv::DISOpticalFlow::create(o.disPreset);
        cv::Mat a(H, W, CV_8UC1), b(H, W, CV_8UC1), flow;
        double lo = 1, hi = 1;
        for (int t = 0; t < D; ++t) {
            if (t + 1 < D) {
                for (int y = 0; y < H; ++y)
                    for (int x = 0; x < W; ++x) {
                        a.at<std::uint8_t>(y, x) = std::uint8_t(code(x, y, t));
                        b.at<std::uint8_t>(y, x) = std::uint8_t(code(x, y, t + 1));
                    }
                dis->calc(a, b, flow); // from the previous pair's flow, as computeFlow
            }
            std::vector<float> f;
            volume::readFrame(c, kFlowField, t, f);
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) {
                    const cv::Vec2f v = flow.at<cv::Vec2f>(y, x);
                    const float* p = &f[(std::size_t(y) * W + x) * 3];
                    ASSERT_EQ(p[0], v[0] + 0.0f) << D << " frames, frame " << t << " at " << x << "," << y;
                    ASSERT_EQ(p[1], v[1] + 0.0f) << D << " frames, frame " << t << " at " << x << "," << y;
                    ASSERT_EQ(p[2], 1.0f);
                    lo = std::min({lo, double(p[0]), double(p[1])});
                    hi = std::max({hi, double(p[0]), double(p[1])});
                }
        }
        const auto g = volume::vec3Grid(c, kFlowField);
        EXPECT_EQ(g->activeVoxelCount(), openvdb::Index64(W) * H * D);
        EXPECT_EQ(g->metaValue<double>("value_min"), lo);
        EXPECT_EQ(g->metaValue<double>("value_max"), hi);
        EXPECT_LT(lo, -0.5); // it moves
    }
}

// computeFlow reads scalar fields as well as colour: a scalar field's values are the luma, so
// it moves as the grey colour video of the same values does.
TEST(FlowGrid, AScalarFieldGivesTheSameMotion)
{
    auto tex = [](double x, double y, double t) {
        const double u = x - 1.2 * t, v = y + 0.6 * t;
        return 0.5 + 0.2 * std::sin(0.4 * u + 0.5 * std::sin(0.2 * v)) + 0.15 * std::cos(0.33 * v - 0.4 * std::cos(0.15 * u));
    };
    auto s = test::analyticCube(96, 80, 3, tex, "value");
    auto g = test::greyVideo(96, 80, 3, tex);
    FlowOptions o;
    o.field = "value";
    computeFlow(s, o);
    computeFlow(g);
    auto medians = [](const volume::Cube& c, double& mx, double& my) {
        std::vector<float> f;
        volume::readFrame(c, kFlowField, 0, f);
        std::vector<double> ux, uy;
        for (int y = 20; y < 60; ++y)
            for (int x = 20; x < 76; ++x) {
                ux.push_back(f[(std::size_t(y) * 96 + x) * 3]);
                uy.push_back(f[(std::size_t(y) * 96 + x) * 3 + 1]);
            }
        std::nth_element(ux.begin(), ux.begin() + ux.size() / 2, ux.end());
        std::nth_element(uy.begin(), uy.begin() + uy.size() / 2, uy.end());
        mx = ux[ux.size() / 2];
        my = uy[uy.size() / 2];
    };
    double sx, sy, gx, gy;
    medians(s, sx, sy);
    medians(g, gx, gy);
    EXPECT_NEAR(sx, gx, 0.01);
    EXPECT_NEAR(sy, gy, 0.01);
    EXPECT_NEAR(sx, 1.2, 0.15);
    EXPECT_NEAR(sy, -0.6, 0.15);
}

TEST(FlowExtremes, OneAndTwoFrameCubes)
{
    // One frame: no pairs, zero motion, no confidence to ask for.
    auto one = test::staticClipCube(smallClip(1));
    ASSERT_NO_THROW(computeFlow(one));
    std::vector<float> f;
    volume::readFrame(one, kFlowField, 0, f);
    for (std::size_t i = 0; i < f.size(); i += 3) {
        ASSERT_EQ(f[i], 0.0f);
        ASSERT_EQ(f[i + 1], 0.0f);
        ASSERT_EQ(f[i + 2], 1.0f);
    }
    EXPECT_THROW(flowConfidence(one, 0), ValueError);
    // Two frames: one pair; the last frame repeats it.
    auto two = test::staticClipCube(smallClip(2));
    ASSERT_NO_THROW(computeFlow(two));
    std::vector<float> f0, f1;
    volume::readFrame(two, kFlowField, 0, f0);
    volume::readFrame(two, kFlowField, 1, f1);
    EXPECT_EQ(f0, f1);
    EXPECT_GT(*std::max_element(f0.begin(), f0.end()), 1.0f); // the disc moves
    EXPECT_EQ(flowConfidence(two, 0).size(), std::size_t(320 * 240));
    EXPECT_THROW(flowConfidence(two, 1), ValueError);
    EXPECT_THROW(flowConfidence(two, -1), ValueError);
    // One pixel, one row, one column.
    for (const auto& [W, H] : std::vector<std::pair<int, int>>{{1, 1}, {1, 5}, {7, 1}}) {
        auto c = test::greyVideo(W, H, 2, [](double x, double y, double t) { return 0.1 + 0.01 * (x + y + t); });
        ASSERT_NO_THROW(computeFlow(c)) << W << "x" << H;
        EXPECT_EQ(flowConfidence(c, 0).size(), std::size_t(W * H));
    }
}
