// detail::gaussianBlur (bands of rows blurred in parallel) against one cv::GaussianBlur call:
// bit-identical at every size, type and sigma the fields use, and beyond.
#include "detail/gaussian_blur.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <vector>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace {

using cubist::analysis::detail::gaussianBlur;
using cubist::analysis::detail::gaussianBlurBands;
using cubist::analysis::detail::gaussianBlurRows;

bool sameBits(const cv::Mat& a, const cv::Mat& b)
{
    return a.size() == b.size() && a.type() == b.type() && a.isContinuous() && b.isContinuous() &&
           std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

TEST(GaussianBlur, BandsAreBitIdenticalToOneOpenCvCall)
{
    cv::RNG rng(7);
    int banded = 0;
    for (const cv::Size size : {cv::Size(640, 480), cv::Size(8, 32), cv::Size(9, 47), cv::Size(37, 33), cv::Size(101, 67),
                                cv::Size(1, 100), cv::Size(2, 64), cv::Size(130, 31), cv::Size(5, 3), cv::Size(1, 1)})
        for (const int type : {CV_64FC4, CV_32FC3, CV_64FC1, CV_32FC1})
            for (const double sigma : {0.5, 1.0, 2.0, 4.0, 12.0}) {
                cv::Mat src(size, type);
                rng.fill(src, cv::RNG::UNIFORM, -1e3, 1e3);
                cv::Mat want, got;
                cv::GaussianBlur(src, want, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
                gaussianBlur(src, got, sigma);
                EXPECT_TRUE(sameBits(want, got)) << size << " type " << type << " sigma " << sigma;
                banded += gaussianBlurBands(size.width, size.height) > 1;
            }
    EXPECT_GT(banded, 0); // the bands were exercised, not only the one-call path
    EXPECT_EQ(gaussianBlurBands(640, 480), 8);
    EXPECT_EQ(gaussianBlurBands(1, 480), 1);
}

TEST(GaussianBlur, ZeroSigmaCopiesAndARecycledFrameKeepsItsMemory)
{
    cv::Mat src(48, 64, CV_64FC4, cv::Scalar(1, 2, 3, 4)), dst;
    gaussianBlur(src, dst, 0.0);
    EXPECT_TRUE(sameBits(src, dst));
    EXPECT_NE(src.data, dst.data);
    const uchar* before = dst.data;
    gaussianBlur(src, dst, 2.0);
    EXPECT_EQ(before, dst.data);
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(dst.at<cv::Vec4d>(10, 10)[c], c + 1.0, 1e-12); // a constant stays constant
}

TEST(GaussianBlur, RowsFromASourceAreTheBlurOfTheImage)
{
    // gaussianBlurRows makes each band's rows as it filters them (fields.cpp: the gradient
    // frame is never written whole): the same bits as gaussianBlur of the whole image, hence
    // as one cv::GaussianBlur call. The source is called for every row at least once, from
    // several threads.
    cv::RNG rng(11);
    for (const cv::Size size : {cv::Size(640, 480), cv::Size(37, 33), cv::Size(2, 64), cv::Size(1, 100), cv::Size(130, 31)})
        for (const int cn : {1, 3, 4})
            for (const double sigma : {0.0, 0.5, 2.0, 12.0}) {
                cv::Mat src(size, CV_MAKETYPE(CV_64F, cn));
                rng.fill(src, cv::RNG::UNIFORM, -1e3, 1e3);
                cv::Mat want, got, scratch;
                gaussianBlur(src, want, sigma);
                std::vector<std::atomic<int>> calls(std::size_t(size.height));
                gaussianBlurRows(
                    size.width, size.height, cn,
                    [&](int y, double* out) {
                        ASSERT_TRUE(y >= 0 && y < size.height);
                        ++calls[std::size_t(y)];
                        std::memcpy(out, src.ptr<double>(y), std::size_t(size.width) * cn * sizeof(double));
                    },
                    got, sigma, scratch);
                EXPECT_TRUE(sameBits(want, got)) << size << " channels " << cn << " sigma " << sigma;
                for (const auto& c : calls) ASSERT_GE(c.load(), 1);
            }
}

} // namespace
