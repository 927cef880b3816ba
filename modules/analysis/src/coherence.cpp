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

/// The 8-bit sRGB codes of an image's three colour channels (channel 0 thrice for grey).
std::vector<std::uint8_t> codes8(const Image& im)
{
    const std::size_t n = std::size_t(im.width) * im.height;
    const int nc = im.numChannels();
    std::vector<std::uint8_t> out(3 * n);
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) out[3 * i + c] = std::uint8_t(encodeSrgb(im.data[i * nc + (nc >= 3 ? c : 0)], 8));
    return out;
}

/// sum_c |a - b| per pixel: three times the mean over the channels, in levels (an integer,
/// so that sums over boxes and frames are exact).
void channelAbsDiff(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b, std::vector<int>& out)
{
    out.resize(a.size() / 3);
    for (std::size_t i = 0; i < out.size(); ++i)
        out[i] = std::abs(int(a[3 * i]) - int(b[3 * i])) + std::abs(int(a[3 * i + 1]) - int(b[3 * i + 1])) +
                 std::abs(int(a[3 * i + 2]) - int(b[3 * i + 2]));
}

/// 1 where the kStaticBox box mean of d / 3 (clipped to the frame) is below kStaticLevels.
std::vector<std::uint8_t> stillMask(const std::vector<int>& d, int W, int H)
{
    std::vector<std::int64_t> I(std::size_t(W + 1) * (H + 1), 0);
    for (int y = 0; y < H; ++y) {
        std::int64_t row = 0;
        for (int x = 0; x < W; ++x) {
            row += d[std::size_t(y) * W + x];
            I[std::size_t(y + 1) * (W + 1) + x + 1] = I[std::size_t(y) * (W + 1) + x + 1] + row;
        }
    }
    const int r = kStaticBox / 2;
    std::vector<std::uint8_t> m(std::size_t(W) * H);
    for (int y = 0; y < H; ++y) {
        const int y0 = std::max(0, y - r), y1 = std::min(H, y + r + 1);
        for (int x = 0; x < W; ++x) {
            const int x0 = std::max(0, x - r), x1 = std::min(W, x + r + 1);
            const std::int64_t s = I[std::size_t(y1) * (W + 1) + x1] - I[std::size_t(y0) * (W + 1) + x1] -
                                   I[std::size_t(y1) * (W + 1) + x0] + I[std::size_t(y0) * (W + 1) + x0];
            m[std::size_t(y) * W + x] = double(s) < 3.0 * kStaticLevels * double(x1 - x0) * double(y1 - y0);
        }
    }
    return m;
}

void checkFrames(const std::vector<Image>& frames, std::size_t n, int W, int H, const char* what)
{
    for (std::size_t i = 0; i < frames.size(); ++i)
        if (frames[i].width != W || frames[i].height != H || frames[i].numChannels() < 1)
            throw ValueError(std::string(what) + ": frame " + std::to_string(i) + " is " + std::to_string(frames[i].width) +
                             "x" + std::to_string(frames[i].height) + " with " + std::to_string(frames[i].numChannels()) +
                             " channels; expected " + std::to_string(W) + "x" + std::to_string(H) + " like source frame 0");
    if (frames.size() != n)
        throw ValueError(std::string(what) + ": " + std::to_string(frames.size()) + " output frames for " +
                         std::to_string(n) + " source frames; expected as many");
}

} // namespace

CoherenceReference::CoherenceReference(const std::vector<Image>& sources, bool flow, const ProgressFn& progress)
{
    const std::size_t n = sources.size();
    if (n < 2)
        throw ValueError("coherence: " + std::to_string(n) + " source frames; expected at least two");
    mW = sources[0].width;
    mH = sources[0].height;
    if (mW < 1 || mH < 1) throw ValueError("coherence: source frame 0 is " + std::to_string(mW) + "x" + std::to_string(mH) + "; expected at least 1x1");
    checkFrames(sources, n, mW, mH, "coherence, sources");
    mFlow = flow;
    const int W = mW, H = mH;
    mPairs.resize(n - 1);
    std::atomic<std::int64_t> done{0};
    tbb::parallel_for(std::size_t(0), n - 1, [&](std::size_t t) {
        Pair& p = mPairs[t];
        std::vector<int> d;
        channelAbsDiff(codes8(sources[t]), codes8(sources[t + 1]), d);
        p.still = stillMask(d, W, H);
        if (flow) {
            const cv::Mat s0 = luma8(srgb(sources[t])), s1 = luma8(srgb(sources[t + 1]));
            auto dis = cv::DISOpticalFlow::create(cv::DISOpticalFlow::PRESET_MEDIUM);
            cv::Mat fwd, bwd;
            dis->calc(s0, s1, fwd);
            dis->calc(s1, s0, bwd);
            cv::Mat mapx(H, W, CV_32F), mapy(H, W, CV_32F);
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) {
                    const auto f = fwd.at<cv::Vec2f>(y, x);
                    mapx.at<float>(y, x) = x + f[0];
                    mapy.at<float>(y, x) = y + f[1];
                }
            cv::Mat bwdAt;
            cv::remap(bwd, bwdAt, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
            p.valid.assign(std::size_t(W) * H, 0);
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) {
                    const auto f = fwd.at<cv::Vec2f>(y, x);
                    const auto b = bwdAt.at<cv::Vec2f>(y, x);
                    const double qx = x + f[0], qy = y + f[1];
                    if (qx < 0 || qy < 0 || qx > W - 1 || qy > H - 1) continue;
                    const double ex = f[0] + b[0], ey = f[1] + b[1];
                    if (ex * ex + ey * ey > 0.01 * (f[0] * f[0] + f[1] * f[1] + b[0] * b[0] + b[1] * b[1]) + 0.5) continue;
                    p.valid[std::size_t(y) * W + x] = 1;
                }
            p.mapx.assign(mapx.ptr<float>(0), mapx.ptr<float>(0) + std::size_t(W) * H);
            p.mapy.assign(mapy.ptr<float>(0), mapy.ptr<float>(0) + std::size_t(W) * H);
        }
        reportProgress(progress, ++done, std::int64_t(n - 1));
    });
}

void CoherenceReference::check(const std::vector<Image>& outputs, const char* what) const
{
    checkFrames(outputs, frames(), mW, mH, what);
}

WarpingError CoherenceReference::warpingError(const std::vector<Image>& outputs) const
{
    if (!mFlow) throw ValueError("warping error: this coherence reference was built without the flow");
    check(outputs, "warping error");
    const std::size_t n = frames();
    const int W = mW, H = mH;
    WarpingError r;
    r.perPair.assign(n - 1, 0);
    std::vector<double> valid(n - 1, 0);
    tbb::parallel_for(std::size_t(0), n - 1, [&](std::size_t t) {
        const Pair& p = mPairs[t];
        const cv::Mat o0 = srgb(outputs[t]), o1 = srgb(outputs[t + 1]);
        const cv::Mat mapx(H, W, CV_32F, const_cast<float*>(p.mapx.data()));
        const cv::Mat mapy(H, W, CV_32F, const_cast<float*>(p.mapy.data()));
        cv::Mat warped;
        cv::remap(o1, warped, mapx, mapy, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
        double sum = 0;
        std::int64_t count = 0;
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                if (!p.valid[std::size_t(y) * W + x]) continue;
                const float* a = o0.ptr<float>(y) + 3 * x;
                const float* w = warped.ptr<float>(y) + 3 * x;
                double d = 0;
                for (int c = 0; c < 3; ++c) d += double(a[c] - w[c]) * (a[c] - w[c]);
                sum += d;
                ++count;
            }
        r.perPair[t] = count ? sum / count : 0;
        valid[t] = double(count) / (double(W) * H);
    });
    for (std::size_t t = 0; t + 1 < n; ++t) {
        r.mean += r.perPair[t] / double(n - 1);
        r.validFraction += valid[t] / double(n - 1);
    }
    return r;
}

StaticChange CoherenceReference::staticChange(const std::vector<Image>& outputs) const
{
    check(outputs, "static-background change");
    const std::size_t n = frames();
    StaticChange r;
    r.perPair.assign(n - 1, 0);
    r.staticShare.assign(n - 1, 0);
    std::vector<std::int64_t> sums(n - 1, 0), counts(n - 1, 0); // sums of 3 C_t: integers
    tbb::parallel_for(std::size_t(0), n - 1, [&](std::size_t t) {
        std::vector<int> c;
        channelAbsDiff(codes8(outputs[t]), codes8(outputs[t + 1]), c);
        const auto& m = mPairs[t].still;
        std::int64_t sum = 0, count = 0;
        for (std::size_t i = 0; i < m.size(); ++i)
            if (m[i]) {
                sum += c[i];
                ++count;
            }
        sums[t] = sum;
        counts[t] = count;
        r.perPair[t] = count ? double(sum) / (3.0 * double(count)) : 0;
        r.staticShare[t] = double(count) / double(m.size());
    });
    std::int64_t sum = 0, count = 0;
    for (std::size_t t = 0; t + 1 < n; ++t) {
        sum += sums[t];
        count += counts[t];
    }
    r.mean = count ? double(sum) / (3.0 * double(count)) : 0;
    r.staticFraction = double(count) / (double(n - 1) * double(mW) * mH);
    return r;
}

WarpingError warpingError(const std::vector<Image>& outputs, const std::vector<Image>& sources, const ProgressFn& progress)
{
    if (outputs.size() != sources.size())
        throw ValueError("warping error: " + std::to_string(outputs.size()) + " output frames for " +
                         std::to_string(sources.size()) + " source frames; expected as many, at least two");
    return CoherenceReference(sources, true, progress).warpingError(outputs);
}

StaticChange staticBackgroundChange(const std::vector<Image>& outputs, const std::vector<Image>& sources)
{
    if (outputs.size() != sources.size())
        throw ValueError("static-background change: " + std::to_string(outputs.size()) + " output frames for " +
                         std::to_string(sources.size()) + " source frames; expected as many, at least two");
    return CoherenceReference(sources, false).staticChange(outputs);
}

} // namespace cubist::analysis
