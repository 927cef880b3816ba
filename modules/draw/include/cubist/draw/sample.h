#pragma once
// Bilinear texture sampling, the rule every back end and the per-pixel cuts share: texel
// (i, j) centred at (i + 0.5, j + 0.5), clamped to the edge or wrapped.
#include <cubist/draw/drawlist.h>

#include <algorithm>
#include <cstddef>

namespace cubist::draw {

/// Bilinear sample at continuous texel coordinates (x, y) into out[0 .. min(channels, max) - 1].
/// Wrap: the texture repeats; otherwise clamp to edge. Coordinates are clamped to +-1e9 first.
template <bool Wrap>
inline void sampleBilinear(const Texture& t, double x, double y, float* out, int maxChannels = 4)
{
    // floor without a libm call (the x86-64 baseline has no SSE4.1 round): exact within int range
    auto ifloor = [](double v) {
        const int i = int(v);
        return i - (v < i);
    };
    x = std::clamp(x - 0.5, -1e9, 1e9);
    y = std::clamp(y - 0.5, -1e9, 1e9);
    int x0 = ifloor(x), y0 = ifloor(y), x1 = x0 + 1, y1 = y0 + 1;
    const float ax = float(x - x0), ay = float(y - y0);
    if constexpr (Wrap) {
        auto wrap = [](int v, int n) {
            v %= n;
            return v < 0 ? v + n : v;
        };
        x0 = wrap(x0, t.width);
        x1 = wrap(x1, t.width);
        y0 = wrap(y0, t.height);
        y1 = wrap(y1, t.height);
    } else {
        x0 = std::clamp(x0, 0, t.width - 1);
        x1 = std::clamp(x1, 0, t.width - 1);
        y0 = std::clamp(y0, 0, t.height - 1);
        y1 = std::clamp(y1, 0, t.height - 1);
    }
    const int c = t.channels;
    const float* p00 = &t.data[(std::size_t(y0) * t.width + x0) * c];
    const float* p10 = &t.data[(std::size_t(y0) * t.width + x1) * c];
    const float* p01 = &t.data[(std::size_t(y1) * t.width + x0) * c];
    const float* p11 = &t.data[(std::size_t(y1) * t.width + x1) * c];
    const int n = std::min(c, maxChannels);
    for (int k = 0; k < n; ++k) {
        const float top = p00[k] + ax * (p10[k] - p00[k]);
        const float bot = p01[k] + ax * (p11[k] - p01[k]);
        out[k] = top + ay * (bot - top);
    }
}

} // namespace cubist::draw
