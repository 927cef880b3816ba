#include <cubist/analysis/flow.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"

#include <algorithm>
#include <cmath>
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
