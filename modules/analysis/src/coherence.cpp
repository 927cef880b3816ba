#include <cubist/analysis/coherence.h>

#include <cubist/core/error.h>
#include <cubist/core/srgb.h>

#include <atomic>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <tbb/parallel_for.h>

namespace cubist::analysis {

namespace {

cv::Mat srgb(const Image& im)
{
    cv::Mat m(im.height, im.width, CV_32FC3);
    const int nc = im.numChannels();
    for (int y = 0; y < im.height; ++y) {
        float* row = m.ptr<float>(y);
        for (int x = 0; x < im.width; ++x)
            for (int c = 0; c < 3; ++c)
                row[x * 3 + c] = float(linearToSrgb(std::clamp(double(im.data[(std::size_t(y) * im.width + x) * nc + (nc >= 3 ? c : 0)]), 0.0, 1.0)));
    }
    return m;
}

cv::Mat luma8(const cv::Mat& srgbF)
{
    cv::Mat g(srgbF.rows, srgbF.cols, CV_8U);
    for (int y = 0; y < srgbF.rows; ++y) {
        const float* r = srgbF.ptr<float>(y);
        auto* o = g.ptr<std::uint8_t>(y);
        for (int x = 0; x < srgbF.cols; ++x)
            o[x] = cv::saturate_cast<std::uint8_t>(255.0 * (0.2126 * r[3 * x] + 0.7152 * r[3 * x + 1] + 0.0722 * r[3 * x + 2]));
    }
    return g;
}

} // namespace

WarpingError warpingError(const std::vector<Image>& outputs, const std::vector<Image>& sources, const ProgressFn& progress)
{
    const std::size_t n = outputs.size();
    if (n < 2 || sources.size() != n)
        throw ValueError("warping error needs at least two output frames and as many source frames (got " +
                         std::to_string(n) + " and " + std::to_string(sources.size()) + ")");
    const int W = outputs[0].width, H = outputs[0].height;
    for (std::size_t i = 0; i < n; ++i)
        if (outputs[i].width != W || outputs[i].height != H || sources[i].width != W || sources[i].height != H ||
            outputs[i].numChannels() < 1 || sources[i].numChannels() < 1)
            throw ValueError("warping error: frame " + std::to_string(i) + " is not " + std::to_string(W) + "x" +
                             std::to_string(H) + " like frame 0");
    WarpingError r;
    r.perPair.assign(n - 1, 0);
    std::vector<double> valid(n - 1, 0);
    std::atomic<std::int64_t> done{0};
    tbb::parallel_for(std::size_t(0), n - 1, [&](std::size_t t) {
        const cv::Mat s0 = luma8(srgb(sources[t])), s1 = luma8(srgb(sources[t + 1]));
        auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
        cv::Mat fwd, bwd;
        dis->calc(s0, s1, fwd);
        dis->calc(s1, s0, bwd);
        const cv::Mat o0 = srgb(outputs[t]), o1 = srgb(outputs[t + 1]);
        cv::Mat mapx(H, W, CV_32F), mapy(H, W, CV_32F);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const auto f = fwd.at<cv::Vec2f>(y, x);
                mapx.at<float>(y, x) = x + f[0];
                mapy.at<float>(y, x) = y + f[1];
            }
        cv::Mat warped, bwdAt;
        cv::remap(o1, warped, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
        cv::remap(bwd, bwdAt, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
        double sum = 0;
        std::int64_t count = 0;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const auto f = fwd.at<cv::Vec2f>(y, x);
                const auto b = bwdAt.at<cv::Vec2f>(y, x);
                const double qx = x + f[0], qy = y + f[1];
                if (qx < 0 || qy < 0 || qx > W - 1 || qy > H - 1) continue;
                const double ex = f[0] + b[0], ey = f[1] + b[1];
                if (ex * ex + ey * ey > 0.01 * (f[0] * f[0] + f[1] * f[1] + b[0] * b[0] + b[1] * b[1]) + 0.5) continue;
                const float* a = o0.ptr<float>(y) + 3 * x;
                const float* w = warped.ptr<float>(y) + 3 * x;
                double d = 0;
                for (int c = 0; c < 3; ++c) d += double(a[c] - w[c]) * (a[c] - w[c]);
                sum += d;
                ++count;
            }
        r.perPair[t] = count ? sum / count : 0;
        valid[t] = double(count) / (double(W) * H);
        reportProgress(progress, ++done, std::int64_t(n - 1));
    });
    for (std::size_t t = 0; t + 1 < n; ++t) {
        r.mean += r.perPair[t] / double(n - 1);
        r.validFraction += valid[t] / double(n - 1);
    }
    return r;
}

} // namespace cubist::analysis
