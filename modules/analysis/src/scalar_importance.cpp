// Importance of a float field (analysis/scalar_importance.h).
#include <cubist/analysis/scalar_importance.h>

#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/volume/frames.h>

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace cubist::analysis {

std::vector<float> scalarImportance(const volume::Cube& cube, const std::string& field, const FieldOptions& o)
{
    if (cube.fieldType(field) != volume::FieldType::Float) // fieldType names the fields when absent
        throw ValueError(printable(cube.info.source) + ": importance of '" + printable(field) +
                         "': a vec3 field (expected a float field; the colour's importance is computeImportance)");
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    const std::size_t plane = std::size_t(W) * H, n = plane * std::size_t(std::max(D, 0));
    checkMemory(3.0 * 4.0 * double(n), printable(cube.info.source) + ": importance of '" + printable(field) + "'");
    // 1. The field's frames, pre-smoothed in x and y.
    std::vector<float> s(n);
    std::vector<float> frame;
    for (int t = 0; t < D; ++t) {
        volume::readFrame(cube, field, t, frame);
        for (float v : frame)
            if (!std::isfinite(v))
                throw ValueError(printable(cube.info.source) + ": importance of '" + printable(field) + "': frame " +
                                 std::to_string(t) + " holds NaN or infinity (expected finite values)");
        cv::Mat m(H, W, CV_32F, frame.data());
        if (o.derivativeSigma > 0) cv::GaussianBlur(m, m, cv::Size(0, 0), o.derivativeSigma, o.derivativeSigma, cv::BORDER_REPLICATE);
        std::copy(frame.begin(), frame.end(), s.begin() + std::ptrdiff_t(plane * t));
    }
    // 2. |grad| per voxel (double), blurred in x and y.
    std::vector<float> g(n);
    tbb::parallel_for(0, D, [&](int t) {
        const float* c = s.data() + plane * t;
        const float* prev = s.data() + plane * std::max(t - 1, 0);
        const float* next = s.data() + plane * std::min(t + 1, D - 1);
        const double ht = D > 1 ? (std::min(t + 1, D - 1) - std::max(t - 1, 0)) : 1;
        cv::Mat m(H, W, CV_64F);
        for (int y = 0; y < H; ++y) {
            const int y0 = std::max(y - 1, 0), y1 = std::min(y + 1, H - 1);
            for (int x = 0; x < W; ++x) {
                const int x0 = std::max(x - 1, 0), x1 = std::min(x + 1, W - 1);
                const double gx = x1 > x0 ? (double(c[std::size_t(y) * W + x1]) - c[std::size_t(y) * W + x0]) / (x1 - x0) : 0.0;
                const double gy = y1 > y0 ? (double(c[std::size_t(y1) * W + x]) - c[std::size_t(y0) * W + x]) / (y1 - y0) : 0.0;
                const std::size_t k = std::size_t(y) * W + x;
                const double gt = D > 1 ? (double(next[k]) - prev[k]) / ht : 0.0;
                m.at<double>(y, x) = std::sqrt(gx * gx + gy * gy + gt * gt);
            }
        }
        if (o.spatialSigma > 0) cv::GaussianBlur(m, m, cv::Size(0, 0), o.spatialSigma, o.spatialSigma, cv::BORDER_REPLICATE);
        float* out = g.data() + plane * t;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) out[std::size_t(y) * W + x] = float(std::min(m.at<double>(y, x), double(FLT_MAX)));
    });
    // 3. Blurred in t: Gaussian weights renormalised at the cube's ends (s is reused for the result).
    const int R = o.temporalSigma > 0 ? int(std::ceil(3.0 * o.temporalSigma)) : 0;
    if (R == 0) return g;
    std::vector<double> w(std::size_t(2 * R + 1));
    for (int d = -R; d <= R; ++d) w[std::size_t(d + R)] = std::exp(-0.5 * d * d / (o.temporalSigma * o.temporalSigma));
    tbb::parallel_for(0, D, [&](int t) {
        const int a = std::max(t - R, 0), b = std::min(t + R, D - 1);
        double wsum = 0;
        for (int k = a; k <= b; ++k) wsum += w[std::size_t(k - t + R)];
        float* out = s.data() + plane * t;
        for (std::size_t i = 0; i < plane; ++i) {
            double acc = 0;
            for (int k = a; k <= b; ++k) acc += w[std::size_t(k - t + R)] * g[plane * k + i];
            out[i] = float(acc / wsum);
        }
    });
    return s;
}

void addScalarImportance(volume::Cube& cube, const std::string& field, const std::string& grid, const FieldOptions& o,
                         const ProgressFn& progress)
{
    const std::vector<float> imp = scalarImportance(cube, field, o);
    volume::FieldWriter w(cube.info, 1, grid);
    const std::size_t plane = std::size_t(cube.info.width) * cube.info.height;
    for (int t = 0; t < cube.info.depth; ++t) {
        w.add(imp.data() + plane * std::size_t(t));
        reportProgress(progress, t + 1, cube.info.depth);
    }
    w.finishInto(cube);
}

} // namespace cubist::analysis
