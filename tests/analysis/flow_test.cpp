#include <cubist/analysis/flow.h>
#include <cubist/core/srgb.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"
#include "detail/grid_builder.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <gtest/gtest.h>
#include <random>
#include <string>

using namespace cubist;
using namespace cubist::analysis;

namespace {
// A smooth random-looking texture, sampled continuously so sub-pixel shifts are exact.
double texture(double x, double y)
{
    return 0.5 + 0.12 * std::sin(0.31 * x + 0.7 * std::sin(0.13 * y)) + 0.1 * std::cos(0.23 * y - 0.4 * std::cos(0.17 * x)) +
           0.08 * std::sin(0.11 * (x + y)) * std::cos(0.29 * (x - y));
}
double median(std::vector<double> v)
{
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
}
} // namespace

TEST(Flow, TranslatingPatternRecoversTheShift)
{
    const double dx = 1.3, dy = -0.7;
    auto c = test::greyVideo(96, 80, 4, [&](double x, double y, double t) { return texture(x - dx * t, y - dy * t); });
    for (FlowMethod m : {FlowMethod::Dis, FlowMethod::Farneback}) {
        FlowOptions o;
        o.method = m;
        o.disPreset = 2;
        computeFlow(c, o);
        for (int t = 0; t < 4; ++t) {
            std::vector<float> f;
            ASSERT_EQ(volume::readFrame(c, kFlowField, t, f), 3);
            std::vector<double> ux, uy;
            for (int y = 16; y < 64; ++y)
                for (int x = 16; x < 80; ++x) {
                    const float* p = &f[(std::size_t(y) * 96 + x) * 3];
                    ux.push_back(p[0]);
                    uy.push_back(p[1]);
                    ASSERT_EQ(p[2], 1.0f);
                }
            EXPECT_NEAR(median(ux), dx, 0.1) << toString(m) << " frame " << t;
            EXPECT_NEAR(median(uy), dy, 0.1) << toString(m) << " frame " << t;
        }
    }
}

TEST(Flow, OneFrameAndTinyCubesHaveZeroMotion)
{
    auto one = test::greyVideo(16, 16, 1, [](double x, double, double) { return 0.01 * x; });
    computeFlow(one);
    std::vector<float> f;
    volume::readFrame(one, kFlowField, 0, f);
    for (std::size_t i = 0; i < f.size(); i += 3) {
        ASSERT_EQ(f[i], 0.0f);
        ASSERT_EQ(f[i + 2], 1.0f);
    }
    auto row = test::greyVideo(16, 1, 3, [](double x, double, double t) { return 0.01 * (x + t); });
    ASSERT_NO_THROW(computeFlow(row));
    EXPECT_THROW(parseFlowMethod("lucas"), ValueError);
}

namespace {
// Deterministic noise in [0, 1] (the crash reports used random frames).
double noise(double x, double y, double t)
{
    std::uint32_t h = std::uint32_t(x) * 73856093u ^ std::uint32_t(y) * 19349663u ^ std::uint32_t(t) * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return (h & 0xffff) / 65535.0;
}
} // namespace

// Issue 9, case 3: DIS crashed (SIGSEGV) or threw OpenCV's own assertion text on wide, short
// frames, on tiny frames and on very tall or very wide ones. Every size gives a flow.
TEST(Flow, EveryFrameSizeGivesAFlowWithEveryMethod)
{
    const std::vector<std::pair<int, int>> sizes = {
        {1, 1},   {1, 9},    {9, 1},   {1, 40},  {40, 1},   {2, 2},    {3, 5},    {8, 8},
        {11, 8},  {12, 8},   {7, 30},  {16, 16}, {80, 24},  {96, 24},  {128, 16}, {160, 24},
        {256, 16}, {320, 24}, {64, 12}, {100, 13}, {16, 1000}, {2000, 16}, {4000, 16}, {24, 80}};
    for (const auto& [W, H] : sizes) {
        auto c = test::greyVideo(W, H, 3, noise);
        for (int variant = 0; variant < 4; ++variant) {
            FlowOptions o;
            o.method = variant < 3 ? FlowMethod::Dis : FlowMethod::Farneback;
            o.disPreset = variant < 3 ? variant : 1;
            SCOPED_TRACE(std::to_string(W) + "x" + std::to_string(H) + " " + toString(o.method) +
                         " preset " + std::to_string(o.disPreset));
            ASSERT_NO_THROW(computeFlow(c, o));
            for (int t = 0; t < 3; ++t) {
                std::vector<float> f;
                ASSERT_EQ(volume::readFrame(c, kFlowField, t, f), 3);
                ASSERT_EQ(f.size(), std::size_t(W) * H * 3);
                for (std::size_t i = 0; i < f.size(); i += 3) {
                    ASSERT_TRUE(std::isfinite(f[i]) && std::isfinite(f[i + 1]));
                    ASSERT_EQ(f[i + 2], 1.0f);
                }
            }
        }
    }
}

// The wide, short frames that crashed do not just survive: their motion is found.
TEST(Flow, WideShortFramesRecoverTheShift)
{
    const double dx = 1.0, dy = 0.5;
    for (const auto& [W, H] : std::vector<std::pair<int, int>>{{80, 24}, {256, 16}, {64, 12}}) {
        auto c = test::greyVideo(W, H, 3, [&](double x, double y, double t) { return texture(3 * (x - dx * t), 3 * (y - dy * t)); });
        for (int preset : {0, 1}) {
            FlowOptions o;
            o.disPreset = preset;
            computeFlow(c, o);
            std::vector<float> f;
            volume::readFrame(c, kFlowField, 0, f);
            std::vector<double> ux;
            for (int y = H / 4; y < H - H / 4; ++y)
                for (int x = W / 4; x < W - W / 4; ++x) ux.push_back(f[(std::size_t(y) * W + x) * 3]);
            EXPECT_NEAR(median(ux), dx, 0.35) << W << "x" << H << " preset " << preset;
        }
    }
}

namespace {
/// The nearest 8-bit sRGB code of linear v by its definition: how many of the codes' upper
/// midpoints (c + 0.5) / 255, as linear floats, lie at or below v (NaN: 255).
int nearestCode(float v)
{
    if (std::isnan(v)) return 255;
    int c = 0;
    while (c < 255 && float(srgbToLinear((c + 0.5) / 255.0)) <= v) ++c;
    return c;
}

/// A W x H x D cube of `comps` channels (1: a float field "density"; 3: "color") from f(x, y,
/// t, channel).
volume::Cube channelCube(int W, int H, int D, int comps, const std::function<float(int, int, int, int)>& f)
{
    volume::Cube cube;
    cube.info = test::videoInfo(W, H, D);
    volume::detail::SlabBuilder b(W, H, comps, comps == 3 ? volume::kColorField : "density", "analytic");
    std::vector<float> s(std::size_t(W) * H * comps);
    for (int t = 0; t < D; ++t) {
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                for (int c = 0; c < comps; ++c) s[(std::size_t(y) * W + x) * comps + c] = f(x, y, t, c);
        b.addSlice(s.data());
    }
    auto g = b.finish();
    g->setTransform(volume::cubeTransform(cube.info));
    volume::setGrid(cube, g);
    return cube;
}
} // namespace

// The grey frames the flow is computed on: every pixel the nearest code of its luma, in the
// vectorised read (AVX2, where the CPU has it) and the scalar one alike, on values at and one
// float step either side of every code's midpoint, below 0 and from 1 up, in leaves cut by the
// cube's edges (37x23, 11 frames: a slab of 8 and one of 3) and in a constant corner that the
// colour grid holds as a tile.
TEST(Flow, GreyFramesAreTheNearestCodeOfTheLumaWithAndWithoutAvx2)
{
    const int W = 37, H = 23, D = 11;
    std::vector<float> values;
    for (int c = 0; c < 255; ++c) {
        const float m = float(srgbToLinear((c + 0.5) / 255.0));
        values.insert(values.end(), {m, std::nextafter(m, 0.0f), std::nextafter(m, 2.0f)});
    }
    values.insert(values.end(), {0.0f, -0.0f, -0.25f, 1.0f, std::nextafter(1.0f, 0.0f), 1.5f, 1e-9f, 0.999999f});
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> any(-0.2f, 1.3f);
    auto value = [&](int x, int y, int t, int c) {
        if (x < 8 && y < 8 && t < 8) return 0.3f; // one value in a whole leaf: a tile
        const std::uint32_t k = std::uint32_t((x * 131 + y * 71 + t * 29 + c * 17) % 997);
        return k < values.size() ? values[k] : any(rng);
    };
    // Grey pixels (r = g = b) put the luma within rounding of the midpoints; colour ones mix.
    const auto grey = channelCube(W, H, D, 3, [&](int x, int y, int t, int) { return value(x, y, t, 0); });
    const auto colour = channelCube(W, H, D, 3, value);
    const auto density = channelCube(W, H, D, 1, [&](int x, int y, int t, int c) { return 300.0f * value(x, y, t, c) - 40.0f; });
    ASSERT_EQ(volume::vec3Grid(colour, volume::kColorField)->tree().probeConstLeaf(openvdb::Coord(0, 0, 0)), nullptr);
    const char* before = std::getenv("CUBIST_SIMD");
    const std::string kept = before ? before : "";
    for (const char* simd : {"", "scalar"}) {
        SCOPED_TRACE(std::string("CUBIST_SIMD=") + simd);
        if (*simd) setenv("CUBIST_SIMD", simd, 1);
        else unsetenv("CUBIST_SIMD");
        for (const auto* cube : {&grey, &colour, &density}) {
            const bool isFloat = cube == &density;
            const std::string field = isFloat ? "density" : volume::kColorField;
            const auto range = greyRange(*cube, field);
            ASSERT_EQ(range[0] < 0, isFloat); // the float field is mapped from its range
            const float offset = float(range[0]), scale = float(1.0 / (range[1] - range[0]));
            for (int t = 0; t < D; ++t) {
                const auto codes = flowGrey(*cube, t, field);
                ASSERT_EQ(codes.size(), std::size_t(W) * H);
                std::vector<float> f;
                volume::readFrame(*cube, field, t, f);
                for (int i = 0; i < W * H; ++i) {
                    const float luma = isFloat ? (f[i] - offset) * scale
                                               : 0.2126f * f[3 * i] + 0.7152f * f[3 * i + 1] + 0.0722f * f[3 * i + 2];
                    ASSERT_EQ(int(codes[i]), nearestCode(luma)) << field << " frame " << t << " pixel " << i << " luma " << luma;
                }
            }
        }
    }
    if (before) setenv("CUBIST_SIMD", kept.c_str(), 1);
    else unsetenv("CUBIST_SIMD");
}
