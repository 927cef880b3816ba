// Numerical extremes of the analysis fields (issue 10): importance and orientation of a
// texture scaled from 1e-30 to 1e30 agree with the unscaled case, every value is finite, and
// one huge voxel does not spoil the rest of the cube. New extremes of this module go here.
#include <cubist/analysis/fields.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include "color_fixtures.h"

#include <cmath>
#include <gtest/gtest.h>

using namespace cubist;
using namespace cubist::analysis;

namespace {

constexpr int W = 48, H = 24, D = 10;

/// A moving sinusoid texture in [0.1, 0.9], with a constant (flat) band at x < 16 (x < 6 stays flat after all the smoothing).
double texture(double x, double y, double t)
{
    if (x < 16) return 0.3;
    return 0.5 + 0.4 * std::sin(0.55 * (x - 1.5 * t)) * std::cos(0.35 * y + 0.2 * t);
}

struct Fields {
    std::vector<std::vector<float>> importance, orientation, coherence;
};

Fields fieldsOf(double scale, const std::function<double(double, double, double)>& f = texture)
{
    auto c = test::greyVideo(W, H, D, [&](double x, double y, double t) { return scale * f(x, y, t); });
    computeImportanceAndOrientation(c);
    Fields out;
    for (int t = 0; t < D; ++t) {
        std::vector<float> v;
        volume::readFrame(c, kImportanceField, t, v);
        out.importance.push_back(v);
        volume::readFrame(c, kOrientationField, t, v);
        out.orientation.push_back(v);
        volume::readFrame(c, kCoherenceField, t, v);
        out.coherence.push_back(v);
    }
    return out;
}

double maxOf(const std::vector<std::vector<float>>& f)
{
    double m = 0;
    for (const auto& fr : f)
        for (float v : fr) m = std::max(m, double(v));
    return m;
}

double angleErrorDeg(double a, double b) // orientations are defined modulo 180 degrees
{
    double d = std::fmod(std::fabs(a - b), M_PI);
    return std::min(d, M_PI - d) * 180 / M_PI;
}

} // namespace

class AnalysisExtremesScale : public ::testing::TestWithParam<double> {};

TEST_P(AnalysisExtremesScale, ImportanceAndOrientationAreScaleInvariant)
{
    static const Fields reference = fieldsOf(1.0);
    const double scale = GetParam();
    const Fields f = fieldsOf(scale);
    const double refMax = maxOf(reference.importance), max = maxOf(f.importance);
    ASSERT_GT(refMax, 0.1);
    ASSERT_GT(max, 0.0) << "importance vanished at scale " << scale;
    EXPECT_NEAR(max / (refMax * scale), 1.0, 1e-4);
    double worstImp = 0, worstCoh = 0, worstAngle = 0;
    int flatRef = 0, flat = 0;
    for (int t = 0; t < D; ++t)
        for (std::size_t i = 0; i < f.importance[t].size(); ++i) {
            ASSERT_TRUE(std::isfinite(f.importance[t][i]) && std::isfinite(f.orientation[t][i]) &&
                        std::isfinite(f.coherence[t][i]))
                << "scale " << scale << " frame " << t << " voxel " << i;
            worstImp = std::max(worstImp, std::fabs(f.importance[t][i] / max - reference.importance[t][i] / refMax));
            worstCoh = std::max(worstCoh, double(std::fabs(f.coherence[t][i] - reference.coherence[t][i])));
            if (reference.coherence[t][i] > 0.05)
                worstAngle = std::max(worstAngle, angleErrorDeg(f.orientation[t][i], reference.orientation[t][i]));
            flatRef += reference.coherence[t][i] == 0;
            flat += f.coherence[t][i] == 0;
        }
    EXPECT_LT(worstImp, 1e-4) << "importance relative to its maximum, scale " << scale;
    EXPECT_LT(worstCoh, 1e-3) << "coherence, scale " << scale;
    EXPECT_LT(worstAngle, 0.05) << "orientation in degrees, scale " << scale;
    // The flat band is flat at every scale, and the texture is not.
    EXPECT_GT(flatRef, 0);
    EXPECT_EQ(flat, flatRef) << "voxels without orientation, scale " << scale;
}

INSTANTIATE_TEST_SUITE_P(Sweep, AnalysisExtremesScale,
                         ::testing::Values(1e-30, 1e-12, 1e-5, 1.0, 1e5, 1e19, 1e30));

TEST(AnalysisExtremes, OneHugeVoxelLeavesTheRestOfTheCubeAlone)
{
    // Before issue 10 the squares of its gradients overflowed float, and "Inf in field
    // 'importance'" blocked the whole cube.
    auto spiked = [](double x, double y, double t) { return x == 40 && y == 12 && t == 5 ? 1e30 : texture(x, y, t); };
    const Fields f = fieldsOf(1.0, spiked), reference = fieldsOf(1.0);
    for (int t = 0; t < D; ++t)
        for (std::size_t i = 0; i < f.importance[t].size(); ++i)
            ASSERT_TRUE(std::isfinite(f.importance[t][i])) << "frame " << t << " voxel " << i;
    EXPECT_GT(maxOf(f.importance), 1e27); // the spike, spread by the smoothing
    // Frames beyond the support of frame 5 (3 sigma_t plus the central difference) are untouched.
    for (int t : {0}) { // frame 1 integrates frame 4, whose time derivative sees frame 5
        for (std::size_t i = 0; i < f.importance[t].size(); ++i)
            ASSERT_FLOAT_EQ(f.importance[t][i], reference.importance[t][i]) << "frame " << t << " voxel " << i;
    }
}

TEST(AnalysisExtremes, TinyValuesDoNotUnderflowToZeroImportance)
{
    const Fields f = fieldsOf(1e-30);
    EXPECT_GT(maxOf(f.importance), 1e-31);
}
