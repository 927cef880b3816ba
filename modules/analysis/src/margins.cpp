#include <cubist/analysis/margins.h>

#include <cubist/core/error.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace cubist::analysis {

int temporalRadius(double sigma)
{
    // As gaussianWeights in fields.cpp and scalarImportance truncate the Gaussian.
    // (held below 2^31 frames: no value converts out of range)
    return sigma > 0 ? int(std::ceil(3.0 * std::min(sigma, 1e8))) : 0;
}

FrameMargin importanceMargin(const FieldOptions& o)
{
    // Gradient frames k - R .. k + R, each reading k - 1 and k + 1 (the time difference).
    const int r = temporalRadius(o.temporalSigma) + 1;
    return {r, r};
}

FrameMargin orientationMargin(const FieldOptions& o)
{
    // The structure tensor takes spatial gradients only: the Gaussian's support alone.
    const int r = temporalRadius(o.temporalSigma);
    return {r, r};
}

FrameMargin flowMargin(const FlowOptions& o)
{
    if (o.method == FlowMethod::IsoDensity) return {1, 1}; // central differences along z
    return {0, 1};                                         // the pair t, t + 1
}

bool flowIsLocal(const FlowOptions& o) { return o.method != FlowMethod::Dis; }

FrameMargin chain(const FrameMargin& outer, const FrameMargin& inner)
{
    return {outer.before + inner.before, outer.after + inner.after};
}

FrameMargin widest(const FrameMargin& a, const FrameMargin& b)
{
    return {std::max(a.before, b.before), std::max(a.after, b.after)};
}

FrameSpan framesToLoad(const FrameSpan& out, const FrameMargin& m, int sourceFrames, bool flowPair)
{
    if (out.empty() || out.first < 0 || out.last >= sourceFrames)
        throw ValueError("frames " + std::to_string(out.first) + ".." + std::to_string(out.last) +
                         ": expected a span inside the source's frames 0.." + std::to_string(sourceFrames - 1));
    FrameSpan s{std::max(0, out.first - m.before), std::min(sourceFrames - 1, out.last + m.after)};
    // The last frame's flow is the pair (D - 2, D - 1)'s.
    if (flowPair && out.last == sourceFrames - 1) s.first = std::max(0, std::min(s.first, sourceFrames - 2));
    return s;
}

} // namespace cubist::analysis
