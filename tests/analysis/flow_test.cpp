#include <cubist/analysis/flow.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <gtest/gtest.h>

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
