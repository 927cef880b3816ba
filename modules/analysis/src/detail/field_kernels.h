#pragma once
// The per-pixel end of computeFields: from the smoothed [|grad|, Jxx, Jxy, Jyy] of a pixel
// to its importance, orientation and coherence. finishPixels is the vectorised form (AVX2,
// four pixels at a time, with a fast atan2); finishPixelsReference is the definition, one
// pixel at a time with std::atan2. The two give the same bits for every input: the fast
// atan2 is within kFastAtan2Error of std::atan2, and a pixel whose float angle could differ
// within that bound (or whose atan2 arguments are zero or not finite) takes the definition.
#include <cstddef>

namespace cubist::analysis::detail {

/// Bound on |fastAtan2(y, x) - std::atan2(y, x)| (radians) that finishPixels relies on; the
/// measured maximum is far below it (tests/analysis/fields_test.cpp).
inline constexpr double kFastAtan2Error = 1e-12;

/// atan2(y, x) for finite non-zero x and y, as finishPixels computes it (scalar; for tests).
double fastAtan2(double y, double x);

/// For pixels i < n of `acc` (four doubles a pixel: g, a = Jxx, b = Jxy, c = Jyy):
///   importance[i] = float(clamp(g, 0, FLT_MAX));
///   where a + c > flatTrace: orientation[i] = float(theta), theta = atan2(2b, a - c) / 2 +
///   pi/2, less pi above pi/2; coherence[i] = float(clamp(sqrt((a - c)^2 + 4 b^2) / (a + c), 0, 1));
///   elsewhere both 0.
/// A null output is not written (orientation and coherence are written together).
void finishPixels(const double* acc, std::size_t n, double flatTrace, float* importance, float* orientation,
                  float* coherence);
void finishPixelsReference(const double* acc, std::size_t n, double flatTrace, float* importance,
                           float* orientation, float* coherence);

/// acc[i] = sum_q w[q] src[q][off + i] for i < len, summed from 0 in window order (0 + w0 s0,
/// then + wq sq for q = 1, 2, ...), each product rounded before its add (no fused
/// multiply-add): the temporal sum of one pixel's window, for a row at once.
void temporalSum(double* acc, const double* const* src, const double* w, std::size_t nsrc, std::size_t off,
                 std::size_t len);

/// finishPixels of the temporal sums of n pixels (temporalSum(acc, src, w, nsrc, off, 4 n)),
/// the same bits; on an AVX2 machine each four pixels are summed in registers and finished
/// there (acc only for the last n % 4). `acc`: room for 4 n doubles.
void finishWindow(const double* const* src, const double* w, std::size_t nsrc, std::size_t off, std::size_t n,
                  double flatTrace, float* importance, float* orientation, float* coherence, double* acc);

} // namespace cubist::analysis::detail
