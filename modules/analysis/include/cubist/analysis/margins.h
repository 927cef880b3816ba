#pragma once
// Temporal margins of the derived fields (issue 15, item 1): which source frames the value of
// a field at frames a..b reads, so that a window of a long clip (render --frames A:B) can be
// loaded with just those frames and give, inside a..b, the fields of the whole clip.
//
//  - importance (colour or a scalar): the temporal Gaussian's support R = ceil(3 sigma_t)
//    (0 for sigma_t = 0) of gradient frames, each of which reads one frame either side for
//    its central time difference: R + 1 frames either side.
//  - orientation and coherence: the same Gaussian over frames of spatial gradients only: R.
//  - optical flow (DIS, Farneback): the pair t, t + 1 (the last frame repeats the flow of
//    t - 1, t). Farneback's flow and the confidence of every method read no other frame; DIS
//    starts each pair from the flow of the pair before (its initial guess), so its flow
//    depends, ever more weakly, on all frames before the window: not exact (flowIsLocal).
//  - iso-density flow: central differences along the sweep: 1 frame either side.
//
// Margins of chained stages add (chain); stages read side by side take the larger (widest).
// Besides frames, three fields read values of the whole cube they are given, so a window can
// differ from the whole where these differ: orientation's flatness threshold (1e-10 of the
// colour's peak squared, from the loaded frames' range), the grey mapping of optical flow of a
// float field outside [0, 1] (its range), and the worms' importance reference (the field's
// maximum). Video colour in [0, 1] whose brightest voxel is the same gives the same values.
#include <cubist/analysis/fields.h>
#include <cubist/analysis/flow.h>

namespace cubist::analysis {

/// Frames before and after a frame that its value reads.
struct FrameMargin {
    int before = 0, after = 0;
    bool operator==(const FrameMargin& o) const { return before == o.before && after == o.after; }
};

/// Source frames first..last (inclusive); empty when last < first.
struct FrameSpan {
    int first = 0, last = -1;
    bool empty() const { return last < first; }
    int count() const { return empty() ? 0 : last - first + 1; }
    bool operator==(const FrameSpan& o) const { return first == o.first && last == o.last; }
};

/// ceil(3 sigma): the frames either side that the temporal Gaussian of sigma frames weighs
/// (0 for sigma <= 0), as computeImportance and computeOrientation truncate it.
int temporalRadius(double sigmaFrames);

FrameMargin importanceMargin(const FieldOptions& = {});
FrameMargin orientationMargin(const FieldOptions& = {});
FrameMargin flowMargin(const FlowOptions& = {});
/// True when flow at frame t reads no frame outside flowMargin (every method but DIS).
bool flowIsLocal(const FlowOptions& = {});

/// The margin of a stage that reads `outer`'s frames of values that each read `inner`'s.
FrameMargin chain(const FrameMargin& outer, const FrameMargin& inner);
/// The larger margin on each side.
FrameMargin widest(const FrameMargin& a, const FrameMargin& b);

/// The frames to load so that values at `out` read only loaded frames: `out` grown by the
/// margin and clipped to the source's frames 0..sourceFrames-1. The flow of the last source
/// frame repeats that of the pair before it, so a span ending there reaches one frame further
/// back when `flowPair` (the flow is one of the fields). Throws ValueError for an empty span
/// or one outside the source.
FrameSpan framesToLoad(const FrameSpan& out, const FrameMargin&, int sourceFrames, bool flowPair = false);

} // namespace cubist::analysis
