#pragma once
// Shared by the OpenGL back end's tests: one renderer for the whole program (a context costs
// tens of milliseconds), and the comparisons the parity contract is stated in.
#include <cubist/core/image.h>
#include <cubist/core/srgb.h>
#include <cubist/gl/renderer.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

namespace cubist::test {

/// The program's renderer (the platform CUBIST_GL_PLATFORM or auto picks).
inline gl::Renderer& glRenderer()
{
    static std::unique_ptr<gl::Renderer> r = std::make_unique<gl::Renderer>();
    return *r;
}

/// Mesa's software rasteriser, where the back end is bit-identical to the CPU (README).
inline bool isLlvmpipe() { return glRenderer().description().find("llvmpipe") != std::string::npos; }

struct Parity {
    std::size_t pixels = 0;
    std::size_t over2 = 0;     ///< pixels where some channel differs by more than 2/255 in 8-bit sRGB
    std::size_t identical = 0; ///< pixels whose R, G, B, A are bit-identical
    double maxAbs = 0;         ///< largest difference of any R, G, B, A value (linear)
    std::size_t idDiffer = 0;  ///< pixels whose ids differ (when both have an id channel)
    double shareOver2() const { return pixels ? double(over2) / pixels : 0; }
    double shareIdentical() const { return pixels ? double(identical) / pixels : 0; }
    double shareIdAgree() const { return pixels ? 1 - double(idDiffer) / pixels : 0; }
    std::string text() const
    {
        return std::to_string(pixels) + " pixels: " + std::to_string(over2) + " differ by more than 2/255 (sRGB), " +
               std::to_string(identical) + " bit-identical, max |difference| " + std::to_string(maxAbs) + ", " +
               std::to_string(idDiffer) + " ids differ";
    }
};

/// Compares two R, G, B, A (+ id) images of the same size (premultiplied colour, encoded to
/// 8-bit sRGB after clamping to [0, 1]).
inline Parity compare(const Image& a, const Image& b)
{
    Parity p;
    if (a.width != b.width || a.height != b.height || a.numChannels() < 4 || b.numChannels() < 4) {
        p.pixels = 0;
        p.over2 = std::size_t(-1);
        return p;
    }
    const int ia = a.channelIndex("id"), ib = b.channelIndex("id");
    p.pixels = std::size_t(a.width) * a.height;
    for (std::size_t i = 0; i < p.pixels; ++i) {
        const float* x = &a.data[i * a.numChannels()];
        const float* y = &b.data[i * b.numChannels()];
        bool same = true, far = false;
        for (int c = 0; c < 4; ++c) {
            same = same && x[c] == y[c];
            p.maxAbs = std::max(p.maxAbs, double(std::abs(x[c] - y[c])));
            if (c < 3) {
                const int u = encodeSrgb(std::clamp(x[c], 0.0f, 1.0f), 8), v = encodeSrgb(std::clamp(y[c], 0.0f, 1.0f), 8);
                far = far || std::abs(u - v) > 2;
            }
        }
        p.identical += same;
        p.over2 += far;
        if (ia >= 0 && ib >= 0) p.idDiffer += x[ia] != y[ib];
    }
    return p;
}

} // namespace cubist::test
