#include <cubist/analysis/flow.h>
#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/core/text.h>
#include <cubist/volume/frames.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <tbb/parallel_for.h>

namespace cubist::analysis {

FlowMethod parseFlowMethod(const std::string& s)
{
    if (s == "dis") return FlowMethod::Dis;
    if (s == "farneback") return FlowMethod::Farneback;
    throw ValueError("FlowOptions::method '" + s + "': expected dis or farneback");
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

/// The coarsest pyramid level OpenCV's DIS builds for a w x h frame (its own formula, the
/// min term with its integer division), or -1 where it would build none.
int disCoarsestScale(int w, int h, int patch)
{
    const int lo = std::min(w, h) / patch, hi = std::max(w, h);
    if (lo < 1) return -1;
    const int a = int(std::log(hi / (4.0 * patch)) / std::log(2.0) + 0.5);
    const int b = int(std::log(double(lo)) / std::log(2.0));
    return std::min(a, b);
}

/// Frames smaller than this in x or y are padded to it (edges repeated) before the flow is
/// computed, and the flow is cropped back: DIS needs a patch (8 pixels) and a pyramid level
/// of at least 12 pixels, Farneback a polynomial neighbourhood.
constexpr int kMinFlowSide = 16;
/// DIS keeps refinement state for ten pyramid levels (0..9).
constexpr int kDisMaxScale = 9;

cv::Mat padded(const cv::Mat& m, int pw, int ph)
{
    if (pw == m.cols && ph == m.rows) return m;
    cv::Mat out;
    cv::copyMakeBorder(m, out, 0, ph - m.rows, 0, pw - m.cols, cv::BORDER_REPLICATE);
    return out;
}

} // namespace

void computeFlow(volume::Cube& cube, const FlowOptions& o, const ProgressFn& progress)
{
    const std::string field = o.field.empty() ? cube.defaultField() : o.field;
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    if (W < 1 || H < 1 || D < 1) throw ValueError(printable(cube.info.source) + ": cube is empty");
    if (o.disPreset < 0 || o.disPreset > 2)
        throw ValueError("DIS preset " + std::to_string(o.disPreset) + ": expected 0, 1 or 2");
    // Every frame size gives a flow: small sides are padded, and DIS's finest pyramid level is
    // never coarser than the coarsest one the size allows (OpenCV 4.6 crashes, or re-chooses
    // its scales and fails, when the preset's finest level is coarser).
    const int PW = std::max(W, kMinFlowSide), PH = std::max(H, kMinFlowSide);
    const std::string what = printable(cube.info.source) + ": optical flow (" + toString(o.method) +
                             (o.method == FlowMethod::Dis ? " preset " + std::to_string(o.disPreset) : "") +
                             ") on " + std::to_string(W) + "x" + std::to_string(H) + " frames";
    cv::Ptr<cv::DISOpticalFlow> dis;
    try {
        if (o.method == FlowMethod::Dis) {
            dis = cv::DISOpticalFlow::create(o.disPreset);
            const int coarsest = disCoarsestScale(PW, PH, dis->getPatchSize());
            if (coarsest < 0) throw ValueError(what + ": no pyramid level fits (internal error)");
            if (coarsest > kDisMaxScale)
                throw ValueError(what + ": frames too large for DIS (its pyramid holds at most " +
                                 std::to_string(kDisMaxScale + 1) + " levels; use FlowOptions::method farneback)");
            dis->setFinestScale(std::min(dis->getFinestScale(), coarsest));
        }
    } catch (const cv::Exception&) {
        throw ValueError(what + ": OpenCV could not set up DIS");
    }
    volume::FieldWriter out(cube.info, 3, kFlowField);
    std::vector<float> frame(std::size_t(W) * H * 3);
    cv::Mat prev = padded(grey8(cube, field, 0), PW, PH), flow;
    for (int k = 0; k < D; ++k) {
        if (k + 1 < D) {
            const cv::Mat next = padded(grey8(cube, field, k + 1), PW, PH);
            try {
                if (dis) dis->calc(prev, next, flow);
                else cv::calcOpticalFlowFarneback(prev, next, flow, 0.5, 3, 15, 3, 5, 1.2, 0);
            } catch (const cv::Exception&) {
                throw ValueError(what + ": OpenCV failed between frames " + std::to_string(k) +
                                 " and " + std::to_string(k + 1));
            }
            if (flow.rows != PH || flow.cols != PW || flow.type() != CV_32FC2)
                throw ValueError(what + ": OpenCV returned no flow between frames " +
                                 std::to_string(k) + " and " + std::to_string(k + 1));
            prev = next;
        } else if (flow.empty()) {
            flow = cv::Mat::zeros(PH, PW, CV_32FC2); // one frame: no motion
        } // else the last frame keeps the previous pair's flow
        // Along a side of one pixel there is no motion to see.
        const bool moveX = W > 1, moveY = H > 1;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const cv::Vec2f f = flow.at<cv::Vec2f>(y, x);
                float* p = &frame[(std::size_t(y) * W + x) * 3];
                p[0] = moveX && std::isfinite(f[0]) ? f[0] : 0.0f;
                p[1] = moveY && std::isfinite(f[1]) ? f[1] : 0.0f;
                p[2] = 1.0f;
            }
        out.add(frame.data());
        reportProgress(progress, k + 1, D);
    }
    out.finishInto(cube);
}

} // namespace cubist::analysis
