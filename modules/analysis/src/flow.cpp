#include <cubist/analysis/flow.h>
#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/volume/frames.h>

#include <algorithm>
#include <opencv2/video/tracking.hpp>
#include <tbb/parallel_for.h>

namespace cubist::analysis {

FlowMethod parseFlowMethod(const std::string& s)
{
    if (s == "dis") return FlowMethod::Dis;
    if (s == "farneback") return FlowMethod::Farneback;
    throw ValueError("--flow '" + s + "': expected dis or farneback");
}

const char* toString(FlowMethod m) { return m == FlowMethod::Dis ? "dis" : "farneback"; }

namespace {

/// Linear values at which the nearest 8-bit sRGB code steps from c to c + 1: a binary search
/// over them gives the nearest code (as encodeSrgb does, but for values within float rounding
/// of a midpoint) without a pow per pixel.
const std::vector<float>& srgbSteps()
{
    static const std::vector<float> steps = [] {
        std::vector<float> s(255);
        for (int c = 0; c < 255; ++c) s[c] = float(srgbToLinear((c + 0.5) / 255.0));
        return s;
    }();
    return steps;
}

/// sRGB-encoded Rec.709 luma of frame k as 8-bit grey (parallel over rows).
cv::Mat grey8(const volume::Cube& c, const std::string& field, int k)
{
    std::vector<float> buf;
    const int comps = volume::readFrame(c, field, k, buf);
    cv::Mat g(c.info.height, c.info.width, CV_8UC1);
    const auto& steps = srgbSteps();
    tbb::parallel_for(0, g.rows, [&](int y) {
        std::uint8_t* row = g.ptr<std::uint8_t>(y);
        for (int x = 0; x < g.cols; ++x) {
            const float* p = &buf[(std::size_t(y) * g.cols + x) * comps];
            const float lum = comps == 3 ? 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2] : p[0];
            row[x] = std::uint8_t(std::upper_bound(steps.begin(), steps.end(), lum) - steps.begin());
        }
    });
    return g;
}

} // namespace

void computeFlow(volume::Cube& cube, const FlowOptions& o, const ProgressFn& progress)
{
    const std::string field = o.field.empty() ? cube.defaultField() : o.field;
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    if (W < 1 || H < 1 || D < 1) throw ValueError(cube.info.source + ": cube is empty");
    if (o.disPreset < 0 || o.disPreset > 2)
        throw ValueError("DIS preset " + std::to_string(o.disPreset) + ": expected 0, 1 or 2");
    volume::FieldWriter out(cube.info, 3, kFlowField);
    std::vector<float> frame(std::size_t(W) * H * 3);
    cv::Ptr<cv::DISOpticalFlow> dis;
    if (o.method == FlowMethod::Dis) dis = cv::DISOpticalFlow::create(o.disPreset);
    cv::Mat prev = grey8(cube, field, 0), flow;
    for (int k = 0; k < D; ++k) {
        if (k + 1 < D) {
            const cv::Mat next = grey8(cube, field, k + 1);
            if (W < 2 || H < 2) {
                flow = cv::Mat::zeros(H, W, CV_32FC2); // no neighbourhood to match
            } else if (dis) {
                dis->calc(prev, next, flow);
            } else {
                cv::calcOpticalFlowFarneback(prev, next, flow, 0.5, 3, 15, 3, 5, 1.2, 0);
            }
            prev = next;
        } else if (flow.empty()) {
            flow = cv::Mat::zeros(H, W, CV_32FC2); // one frame: no motion
        } // else the last frame keeps the previous pair's flow
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
                float* p = &frame[(std::size_t(y) * W + x) * 3];
                p[0] = std::isfinite(f[0]) ? f[0] : 0.0f;
                p[1] = std::isfinite(f[1]) ? f[1] : 0.0f;
                p[2] = 1.0f;
            }
        out.add(frame.data());
        reportProgress(progress, k + 1, D);
    }
    out.finishInto(cube);
}

} // namespace cubist::analysis
