#include "detail/gaussian_blur.h"

#include <algorithm>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

namespace cubist::analysis::detail {

int gaussianBlurBands(int width, int height)
{
    // At least 16 rows a band; 8 bands at most (enough to balance two to eight threads). One
    // column takes OpenCV's own path, which gives other values when cut: one call there.
    if (width < 8 || height < 32) return 1;
    return std::min(8, height / 16);
}

void gaussianBlur(const cv::Mat& src, cv::Mat& dst, double sigma)
{
    CV_Assert(dst.empty() || dst.data != src.data);
    if (!(sigma > 0)) {
        src.copyTo(dst);
        return;
    }
    dst.create(src.size(), src.type());
    const int bands = gaussianBlurBands(src.cols, src.rows);
    if (bands == 1) {
        cv::GaussianBlur(src, dst, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
        return;
    }
    tbb::parallel_for(0, bands, [&](int b) {
        const int y0 = int(std::int64_t(src.rows) * b / bands), y1 = int(std::int64_t(src.rows) * (b + 1) / bands);
        cv::Mat out = dst.rowRange(y0, y1);
        cv::GaussianBlur(src.rowRange(y0, y1), out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
    });
}

} // namespace cubist::analysis::detail
