#include "detail/gaussian_blur.h"

#include <algorithm>
#include <cstdint>
#include <immintrin.h>
#include <opencv2/imgproc.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <vector>

namespace cubist::analysis::detail {

int gaussianBlurBands(int width, int height)
{
    // At least 16 rows a band; 8 bands at most (enough to balance two to eight threads). One
    // column takes OpenCV's own path, which gives other values when cut: one call there.
    if (width < 8 || height < 32) return 1;
    return std::min(8, height / 16);
}

namespace {

/// OpenCV 4.6's kernel size for a float or double image and sigma (createGaussianKernels).
int openCvKernelSize(double sigma) { return cvRound(sigma * 4 * 2 + 1) | 1; }

bool haveAvx2Fma()
{
    static const bool yes = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    return yes;
}

/// Doubles from one ring row to the next: a row and one cache line more, rounded to whole
/// lines, so that the rows do not all start at one offset modulo 4 KiB (640 pixels of 4
/// doubles are 5 pages: the 17 rows the column pass reads would share one set of the L1 cache).
std::size_t ringStride(int rw) { return (std::size_t(rw) + 7) / 8 * 8 + 8; }

/// Vectors of four sums a pass keeps in flight (two FMA units of latency 4 want eight).
constexpr int kAcc = 8;

/// Row yy of src filtered in x (the ring's slot yy % ks, computed unless it holds yy already).
__attribute__((target("avx2,fma"))) const double* filteredRow(const RowSource& source, int W, int cn, int yy,
                                                             const double* kx, int ks, std::vector<double>& ext,
                                                             std::vector<double>& ring, std::vector<int>& slotRow)
{
    const int R = ks / 2, rw = W * cn;
    const int slot = yy % ks;
    double* o = ring.data() + std::size_t(slot) * ringStride(rw);
    if (slotRow[std::size_t(slot)] == yy) return o;
    slotRow[std::size_t(slot)] = yy;
    double* s = ext.data() + std::size_t(R) * cn; // the row itself, then its ends replicated
    source(yy, s);
    for (int c = 0; c < cn; ++c) {
        for (int x = 0; x < R; ++x) ext[std::size_t(x) * cn + c] = s[c];
        for (int x = 0; x < R; ++x) ext[std::size_t(W + R + x) * cn + c] = s[std::size_t(W - 1) * cn + c];
    }
    const double* e = ext.data();
    int i = 0;
    // kAcc vectors of independent sums: enough to cover the fused multiply-add's latency (the
    // order of each sum is fixed: the bits do not depend on how many run side by side).
    for (; i + 4 * kAcc <= rw; i += 4 * kAcc) {
        const __m256d f0 = _mm256_set1_pd(kx[0]);
        __m256d a[kAcc];
        for (int v = 0; v < kAcc; ++v) a[v] = _mm256_mul_pd(f0, _mm256_loadu_pd(e + i + 4 * v));
        for (int j = 1; j < ks; ++j) {
            const __m256d f = _mm256_set1_pd(kx[j]);
            const double* p = e + i + std::size_t(j) * cn;
            for (int v = 0; v < kAcc; ++v) a[v] = _mm256_fmadd_pd(f, _mm256_loadu_pd(p + 4 * v), a[v]);
        }
        for (int v = 0; v < kAcc; ++v) _mm256_storeu_pd(o + i + 4 * v, a[v]);
    }
    for (; i + 4 <= rw; i += 4) {
        __m256d a = _mm256_mul_pd(_mm256_set1_pd(kx[0]), _mm256_loadu_pd(e + i));
        for (int j = 1; j < ks; ++j)
            a = _mm256_fmadd_pd(_mm256_set1_pd(kx[j]), _mm256_loadu_pd(e + i + std::size_t(j) * cn), a);
        _mm256_storeu_pd(o + i, a);
    }
    for (; i < rw; ++i) {
        double s0 = kx[0] * e[i];
        for (int j = 1; j < ks; ++j) s0 = __builtin_fma(kx[j], e[i + std::size_t(j) * cn], s0);
        o[i] = s0;
    }
    return o;
}

/// Rows [y0, y1) of the blur of a CV_64F image of `cn` channels, in OpenCV's arithmetic on an
/// AVX2 machine (its filter code is dispatched to AVX2 there, where the compiler fuses each
/// multiply-add): the row pass s = k0 e0, then s = fma(k_j, e_j, s) for j = 1..ks-1 over the
/// row extended by replicating its ends; the column pass, the kernel being symmetric,
/// s = fma(k0, c0, 0), then s = fma(k_j, c_j + c_-j, s) for j = 1..R over rows clamped to the
/// image. Row-filtered rows are kept in a ring of ks rows.
__attribute__((target("avx2,fma"))) void blurRows64(const RowSource& source, int W, int H, int cn, cv::Mat& dst,
                                                   const double* kx, int ks, bool symmetric, int y0, int y1)
{
    const int R = ks / 2, rw = W * cn;
    std::vector<double> ext(std::size_t(W + 2 * R) * cn);
    std::vector<double> ring(std::size_t(ks) * ringStride(rw));
    std::vector<int> slotRow(std::size_t(ks), -1);
    std::vector<const double*> rows(static_cast<std::size_t>(ks));
    for (int y = y0; y < y1; ++y) {
        for (int j = -R; j <= R; ++j) rows[std::size_t(j + R)] = filteredRow(source, W, cn, std::clamp(y + j, 0, H - 1), kx, ks, ext, ring, slotRow);
        double* o = dst.ptr<double>(y);
        if (!symmetric) { // OpenCV's general column filter: s = k0 c_-R, s = fma(k_j, c_j, s)
            for (int i = 0; i < rw; ++i) {
                double s0 = kx[0] * rows[0][i] + 0.0;
                for (int j = 1; j < ks; ++j) s0 = __builtin_fma(kx[j], rows[std::size_t(j)][i], s0);
                o[i] = s0;
            }
            continue;
        }
        const double* ky = kx + R;
        const double* const* c = rows.data() + R;
        int i = 0;
        const __m256d zero = _mm256_setzero_pd();
        for (; i + 4 * kAcc <= rw; i += 4 * kAcc) {
            const __m256d f0 = _mm256_set1_pd(ky[0]);
            __m256d a[kAcc];
            for (int v = 0; v < kAcc; ++v) a[v] = _mm256_fmadd_pd(f0, _mm256_loadu_pd(c[0] + i + 4 * v), zero);
            for (int j = 1; j <= R; ++j) {
                const __m256d f = _mm256_set1_pd(ky[j]);
                const double *p = c[j] + i, *q = c[-j] + i;
                for (int v = 0; v < kAcc; ++v)
                    a[v] = _mm256_fmadd_pd(f, _mm256_add_pd(_mm256_loadu_pd(p + 4 * v), _mm256_loadu_pd(q + 4 * v)), a[v]);
            }
            for (int v = 0; v < kAcc; ++v) _mm256_storeu_pd(o + i + 4 * v, a[v]);
        }
        for (; i + 4 <= rw; i += 4) {
            __m256d a = _mm256_fmadd_pd(_mm256_set1_pd(ky[0]), _mm256_loadu_pd(c[0] + i), zero);
            for (int j = 1; j <= R; ++j)
                a = _mm256_fmadd_pd(_mm256_set1_pd(ky[j]),
                                    _mm256_add_pd(_mm256_loadu_pd(c[j] + i), _mm256_loadu_pd(c[-j] + i)), a);
            _mm256_storeu_pd(o + i, a);
        }
        for (; i < rw; ++i) {
            double s0 = __builtin_fma(ky[0], c[0][i], 0.0);
            for (int j = 1; j <= R; ++j) s0 = __builtin_fma(ky[j], c[j][i] + c[-j][i], s0);
            o[i] = s0;
        }
    }
}

} // namespace

namespace {

/// Our own passes, where they give OpenCV's bits: double, two columns or more, an AVX2+FMA
/// machine (OpenCV's kernel, its order of operations, its fused multiply-adds), vectorised
/// and without its per-call buffers, in up to 4 bands of rows in parallel.
bool ownBlur(int width, int depth, double sigma)
{
    return depth == CV_64F && width >= 2 && sigma > 0 && openCvKernelSize(sigma) > 1 && haveAvx2Fma();
}

/// Rows [y0, y1) of our own passes (see blurRows64).
void ownBlurBand(const RowSource& source, int W, int H, int cn, cv::Mat& dst, double sigma, int y0, int y1)
{
    const int ks = openCvKernelSize(sigma);
    const cv::Mat k = cv::getGaussianKernel(ks, sigma, CV_64F);
    const double* kx = k.ptr<double>();
    bool symmetric = true;
    for (int j = 0; j < ks / 2; ++j) symmetric = symmetric && kx[j] == kx[ks - 1 - j];
    blurRows64(source, W, H, cn, dst, kx, ks, symmetric, y0, y1);
}

void ownBlur(const RowSource& source, int W, int H, int cn, cv::Mat& dst, double sigma)
{
    const int n = gaussianBlurBands(W, H) == 1 ? 1 : std::max(1, std::min(4, H / 32));
    tbb::parallel_for(0, n, [&](int b) {
        const int y0 = int(std::int64_t(H) * b / n), y1 = int(std::int64_t(H) * (b + 1) / n);
        ownBlurBand(source, W, H, cn, dst, sigma, y0, y1);
    });
}

} // namespace

void gaussianBlur(const cv::Mat& src, cv::Mat& dst, double sigma)
{
    CV_Assert(dst.empty() || dst.data != src.data);
    if (!(sigma > 0)) {
        src.copyTo(dst);
        return;
    }
    dst.create(src.size(), src.type());
    if (ownBlur(src.cols, src.depth(), sigma)) {
        const std::size_t rw = std::size_t(src.cols) * src.channels();
        ownBlur([&](int y, double* out) { std::copy_n(src.ptr<double>(y), rw, out); }, src.cols, src.rows,
                src.channels(), dst, sigma);
        return;
    }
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

void gaussianBlurBand(const cv::Mat& src, cv::Mat& dst, double sigma, int y0, int y1)
{
    CV_Assert(dst.size() == src.size() && dst.type() == src.type() && dst.data != src.data);
    CV_Assert(0 <= y0 && y0 <= y1 && y1 <= src.rows);
    if (y0 == y1) return;
    if (!(sigma > 0)) {
        src.rowRange(y0, y1).copyTo(dst.rowRange(y0, y1));
        return;
    }
    if (ownBlur(src.cols, src.depth(), sigma)) {
        const std::size_t rw = std::size_t(src.cols) * src.channels();
        ownBlurBand([&](int y, double* out) { std::copy_n(src.ptr<double>(y), rw, out); }, src.cols, src.rows,
                    src.channels(), dst, sigma, y0, y1);
        return;
    }
    if (y0 == 0 && y1 == src.rows) {
        cv::GaussianBlur(src, dst, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
        return;
    }
    // A band: OpenCV reads its neighbour rows from the whole image (see the header).
    CV_Assert(gaussianBlurBands(src.cols, src.rows) > 1 && y1 - y0 >= src.rows / gaussianBlurBands(src.cols, src.rows));
    cv::Mat out = dst.rowRange(y0, y1);
    cv::GaussianBlur(src.rowRange(y0, y1), out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
}

bool gaussianBlurRowsInBands(int width, double sigma) { return ownBlur(width, CV_64F, sigma); }

void gaussianBlurRowsBand(int width, int height, int channels, const RowSource& source, cv::Mat& dst, double sigma,
                          int y0, int y1)
{
    CV_Assert(gaussianBlurRowsInBands(width, sigma) && dst.rows == height && dst.cols == width &&
              dst.type() == CV_MAKETYPE(CV_64F, channels) && 0 <= y0 && y0 <= y1 && y1 <= height);
    if (y0 < y1) ownBlurBand(source, width, height, channels, dst, sigma, y0, y1);
}

void gaussianBlurRows(int width, int height, int channels, const RowSource& source, cv::Mat& dst, double sigma,
                      cv::Mat& scratch)
{
    CV_Assert(width > 0 && height > 0 && channels > 0 && channels <= CV_CN_MAX);
    const int type = CV_MAKETYPE(CV_64F, channels);
    if (sigma > 0 && ownBlur(width, CV_64F, sigma)) {
        dst.create(height, width, type);
        ownBlur(source, width, height, channels, dst, sigma);
        return;
    }
    scratch.create(height, width, type);
    tbb::parallel_for(tbb::blocked_range<int>(0, height, 8), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y != r.end(); ++y) source(y, scratch.ptr<double>(y));
    });
    gaussianBlur(scratch, dst, sigma);
}

} // namespace cubist::analysis::detail
