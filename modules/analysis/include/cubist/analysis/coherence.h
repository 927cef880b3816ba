#pragma once
// Temporal coherence of a rendered sequence: the warping error of Lai et al. (ECCV 2018,
// @cite lai2018): each output frame O_{t+1} warped back to t along the source video's optical
// flow, occluded pixels masked by a forward-backward check, the mean squared difference over
// the unmasked pixels, averaged over the sequence. Lower is steadier; flicker raises it.
#include <cubist/core/image.h>
#include <cubist/core/progress.h>

#include <vector>

namespace cubist::analysis {

struct WarpingError {
    double mean = 0;               ///< over frame pairs
    std::vector<double> perPair;   ///< pair (t, t + 1)
    double validFraction = 0;      ///< mean share of pixels not masked as occluded
};

/// `outputs` and `sources` are n >= 2 frames of one size, linear RGB in their first three
/// channels; differences are taken on sRGB-encoded values in [0, 1] (what a viewer sees).
/// Flow: OpenCV DIS (medium preset) on the sources' luma, forward and backward; a pixel is
/// occluded when |F(p) + B(p + F(p))|^2 > 0.01 (|F|^2 + |B|^2) + 0.5 or p + F(p) leaves the
/// frame (Sundaram et al.'s check, as Lai et al. use it). Throws ValueError for fewer than two
/// frames or mismatched sizes. Parallel over pairs (TBB), deterministic.
WarpingError warpingError(const std::vector<Image>& outputs, const std::vector<Image>& sources,
                          const ProgressFn& = {});

} // namespace cubist::analysis
