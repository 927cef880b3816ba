#pragma once
// A Gaussian blur in x and y that uses both cores, bit-identical to one cv::GaussianBlur call.
// OpenCV 4.6's cv::GaussianBlur of a float or double image runs on one thread (14 ms for a
// 640x480 four-channel double frame at sigma 2, the same at 1 and 2 OpenCV threads), and its
// double path is scalar. Double images on an AVX2+FMA machine are blurred by our own
// separable passes in OpenCV's arithmetic there (its kernel, its order of operations, its
// fused multiply-adds: OpenCV's filters are dispatched to AVX2, where the compiler fuses
// them), vectorised, in bands of rows in parallel; about 2.3x less CPU than OpenCV's. Other
// images are cut into bands of rows, each blurred by its own cv::GaussianBlur call in
// parallel: OpenCV filters a band (a ROI) with its neighbours' rows from the whole image and
// replicates only at the image's own borders, so the result is the same bits. Images of one
// column (where OpenCV takes another path) and small images are blurred in one call.
#include <functional>

namespace cv {
class Mat;
}

namespace cubist::analysis::detail {

/// dst = src blurred with a Gaussian of `sigma` in x and y, BORDER_REPLICATE, the kernel size
/// OpenCV derives from sigma (cv::Size(0, 0)); a copy where sigma <= 0. `dst` must not share
/// `src`'s pixels; it is (re)allocated to src's size and type unless it already has them.
void gaussianBlur(const cv::Mat& src, cv::Mat& dst, double sigma);

/// Writes row y of an image (width * channels doubles) at `out`; called from several threads
/// at once, for rows in any order, some rows more than once.
using RowSource = std::function<void(int y, double* out)>;

/// dst = gaussianBlur of the CV_64F image of `channels` channels whose rows `source` writes,
/// the same bits, without the image: where our own passes serve (see above) each band makes
/// its rows as it filters them (the rows of a band's margins twice), else the image is made in
/// `scratch` (kept for the next call) and blurred.
void gaussianBlurRows(int width, int height, int channels, const RowSource& source, cv::Mat& dst, double sigma,
                      cv::Mat& scratch);

/// How many bands gaussianBlur cuts a width x height image into (1: one call).
int gaussianBlurBands(int width, int height);

/// Rows [y0, y1) of gaussianBlur(src, dst, sigma), the same bits, into `dst`, which the caller
/// has created with src's size and type; bands of one image may be blurred on several threads
/// at once. The band is the whole image, or, where gaussianBlurBands(cols, rows) = n > 1, at
/// least rows / n rows; any band where our own passes serve (double images, see above).
void gaussianBlurBand(const cv::Mat& src, cv::Mat& dst, double sigma, int y0, int y1);

/// Whether gaussianBlurRows makes its rows itself (our own passes serve: width, sigma, this
/// machine), so that gaussianBlurRowsBand may be used.
bool gaussianBlurRowsInBands(int width, double sigma);

/// Rows [y0, y1) of gaussianBlurRows(width, height, channels, source, dst, sigma), the same
/// bits, where gaussianBlurRowsInBands(width, sigma); `dst` created by the caller (height x
/// width, CV_64F of `channels`). Any band; bands of one image may run on several threads at
/// once (a band makes the rows of its margins itself).
void gaussianBlurRowsBand(int width, int height, int channels, const RowSource& source, cv::Mat& dst, double sigma,
                          int y0, int y1);

} // namespace cubist::analysis::detail
