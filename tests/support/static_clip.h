#pragma once
// A generated clip whose true optical flow is known (issue 12): a textureless static
// background, flat grey with compression-like noise (8x8-block DCT patterns, mostly fixed,
// partly re-drawn every frame, as requantisation does) and per-frame sensor noise, before a
// moving textured disc that translates at a known sub-pixel velocity. Frames are 8-bit sRGB
// codes decoded to linear RGB, as loadCube decodes a PNG. Deterministic: the same options give
// the same frames in every run and program (integer hashes, no state).
//
// Used by the analysis tests and by the benches (compiled into cubist_test_support and
// cubist_bench_common).
#include <cubist/core/image.h>
#include <cubist/volume/cube.h>

#include <cstdint>
#include <vector>

namespace cubist::test {

struct StaticClipOptions {
    int width = 640, height = 480, frames = 20;
    /// The disc's velocity in pixels per frame (x right, y down) and its centre at frame 0;
    /// a radius or centre below 0 means the default: height / 6, (0.3 width, 0.45 height).
    double vx = 1.37, vy = 0.61;
    double radius = -1, x0 = -1, y0 = -1;
    /// The background's sRGB level (0-255) and its noise, in 8-bit sRGB levels: the fixed
    /// block pattern's amplitude, the per-frame block pattern's, and the per-pixel, per-frame
    /// sensor noise's standard deviation (on every channel and pixel, the disc's too).
    double background = 128, blockNoise = 1.5, blockFlicker = 0.5, sensorNoise = 1.0;
    std::uint32_t seed = 12;
};

/// The disc's centre and radius at frame t (it moves on, out of the frame, in a long clip).
double staticClipRadius(const StaticClipOptions&);
void staticClipCentre(const StaticClipOptions&, double t, double& cx, double& cy);

/// Frame t as linear RGB (channels R, G, B), and all frames.
Image staticClipFrame(const StaticClipOptions&, int t);
std::vector<Image> staticClipFrames(const StaticClipOptions&);

/// The clip as a cube: a Vec3 "color" grid in linear light, info of a 24 fps video (as
/// loadCube of its PNG frames would give).
volume::Cube staticClipCube(const StaticClipOptions&);

/// The true forward flow from frame t to t + 1: channels "dx", "dy" in pixels; the velocity
/// at the pixels whose centre lies inside the disc at frame t, 0 elsewhere (the background
/// does not move, also where the disc will cover it).
Image staticClipTrueFlow(const StaticClipOptions&, int t);

/// 1 where the background is truly static between frames t and t + 1: pixel centres farther
/// than radius + margin from the disc's centre at t and at t + 1 (outside its anti-aliased edge).
std::vector<std::uint8_t> staticClipTrueStatic(const StaticClipOptions&, int t, double margin = 2);

/// The "static background" between two frames of any video: 1 where the mean over a
/// box x box window (clipped at the frame's edges) of |luma(b) - luma(a)| is below `levels`,
/// luma being Rec.709 weights of the sRGB-encoded channels in 8-bit levels (0-255).
/// Frames are linear RGB of the same size.
std::vector<std::uint8_t> staticBackgroundMask(const Image& a, const Image& b, int box = 15, double levels = 2);

} // namespace cubist::test
