#pragma once
// A Gaussian blur in x and y that uses both cores: OpenCV's cv::GaussianBlur of a float or
// double image runs on one thread (4.6: 14 ms for a 640x480 four-channel double frame at
// sigma 2, the same at 1 and 2 OpenCV threads), so here the output is cut into bands of rows,
// each blurred by its own cv::GaussianBlur call in parallel. OpenCV filters a band (a ROI)
// with its neighbours' rows from the whole image and replicates only at the image's own
// borders, so the result is bit-identical to one call on the whole image; images of one
// column (where OpenCV takes another path) and small images are blurred in one call.
namespace cv {
class Mat;
}

namespace cubist::analysis::detail {

/// dst = src blurred with a Gaussian of `sigma` in x and y, BORDER_REPLICATE, the kernel size
/// OpenCV derives from sigma (cv::Size(0, 0)); a copy where sigma <= 0. `dst` must not share
/// `src`'s pixels; it is (re)allocated to src's size and type unless it already has them.
void gaussianBlur(const cv::Mat& src, cv::Mat& dst, double sigma);

/// How many bands gaussianBlur cuts a width x height image into (1: one call).
int gaussianBlurBands(int width, int height);

} // namespace cubist::analysis::detail
