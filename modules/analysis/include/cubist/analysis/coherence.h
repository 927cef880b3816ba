#pragma once
// Temporal coherence of a rendered sequence against its source video, two measures:
//
// - The warping error of Lai et al. (ECCV 2018, @cite lai2018): each output frame O_{t+1}
//   warped back to t along the source video's optical flow, occluded pixels masked by a
//   forward-backward check, the mean squared difference over the unmasked pixels, averaged
//   over the sequence. Lower is steadier; flicker raises it.
// - The change on the static background (issue 12): how much the output changes from frame
//   to frame where the source holds still, in 8-bit sRGB levels. Strokes that swim, pop or
//   fade on a still wall raise it; the source's own figure (its noise) is the floor.
#include <cubist/core/image.h>
#include <cubist/core/progress.h>

#include <cstdint>
#include <vector>

namespace cubist::analysis {

struct WarpingError {
    double mean = 0;               ///< over frame pairs
    std::vector<double> perPair;   ///< pair (t, t + 1)
    double validFraction = 0;      ///< mean share of pixels not masked as occluded
};

/// The change per frame on the static background. With s_t(p, c) the 8-bit sRGB code of the
/// source's frame t (encodeSrgb(linear, 8): clamped to [0, 1], rounded to 0..255) and o_t(p, c)
/// that of the output, for each pair (t, t + 1):
///   D_t(p) = (1/3) sum_c |s_{t+1}(p, c) - s_t(p, c)|, the source's frame difference in levels;
///   B_t(p) = the mean of D_t over the 15x15 box centred on p, clipped to the frame (divided by
///            the number of pixels of the box inside the frame);
///   p is static in pair t when B_t(p) < 2 (levels);
///   C_t(p) = (1/3) sum_c |o_{t+1}(p, c) - o_t(p, c)|, the output's change in levels.
/// mean = sum_t sum_{p static in t} C_t(p) / sum_t #static(t): pooled over all static pixels
/// of all pairs (0 when no pixel is static). One-channel images count their channel 0 as all
/// three. Applied with outputs = sources it gives the source's own figure (its noise).
struct StaticChange {
    double mean = 0;                    ///< levels of 0-255, pooled over pairs
    std::vector<double> perPair;        ///< mean of C_t over pair t's static pixels (0 when none)
    std::vector<double> staticShare;    ///< share of pixels static in pair t
    double staticFraction = 0;          ///< static pixels of all pairs / all pixels of all pairs
};

inline constexpr int kStaticBox = 15;          ///< side of the box filter, pixels
inline constexpr double kStaticLevels = 2.0;   ///< B_t below this (levels) is static

/// The source's side of both measures, computed once and reused for several outputs of the
/// same sources (the bench compares styles and baselines on one clip): per frame pair the
/// warp map and occlusion mask of the warping error and the static mask. Memory: about 10
/// bytes per pixel and pair. `sources`: n >= 2 frames of one size, linear RGB in their first
/// three channels (one channel: grey). `flow` false: the static masks only (staticChange;
/// warpingError then throws). Throws ValueError for fewer than two frames or a frame of
/// another size (naming it). Parallel over pairs (TBB), deterministic.
class CoherenceReference {
public:
    explicit CoherenceReference(const std::vector<Image>& sources, bool flow = true, const ProgressFn& = {});

    int width() const { return mW; }
    int height() const { return mH; }
    std::size_t frames() const { return mPairs.size() + 1; }

    /// `outputs`: as many frames as the sources, of their size. Throws ValueError otherwise.
    WarpingError warpingError(const std::vector<Image>& outputs) const;
    StaticChange staticChange(const std::vector<Image>& outputs) const;
    /// Pair t's static mask, row-major W x H: 1 where p is static in (t, t + 1), else 0.
    const std::vector<std::uint8_t>& staticMask(std::size_t t) const { return mPairs.at(t).still; }

private:
    struct Pair {
        std::vector<float> mapx, mapy;    ///< p + F(p), the forward flow's target
        std::vector<std::uint8_t> valid;  ///< not occluded and inside the frame
        std::vector<std::uint8_t> still;  ///< static background
    };
    int mW = 0, mH = 0;
    bool mFlow = true;
    std::vector<Pair> mPairs;
    void check(const std::vector<Image>& outputs, const char* what) const;
};

/// `outputs` and `sources` are n >= 2 frames of one size, linear RGB in their first three
/// channels; differences are taken on sRGB-encoded values in [0, 1] (what a viewer sees).
/// Flow: OpenCV DIS (medium preset) on the sources' luma, forward and backward; a pixel is
/// occluded when |F(p) + B(p + F(p))|^2 > 0.01 (|F|^2 + |B|^2) + 0.5 or p + F(p) leaves the
/// frame (Sundaram et al.'s check, as Lai et al. use it). Throws ValueError for fewer than two
/// frames or mismatched sizes. Parallel over pairs (TBB), deterministic.
WarpingError warpingError(const std::vector<Image>& outputs, const std::vector<Image>& sources,
                          const ProgressFn& = {});

/// The change on the static background (StaticChange) of `outputs` against `sources`, both
/// n >= 2 frames of one size. Throws ValueError as warpingError does.
StaticChange staticBackgroundChange(const std::vector<Image>& outputs, const std::vector<Image>& sources);

} // namespace cubist::analysis
