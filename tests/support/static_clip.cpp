#include "static_clip.h"

#include "detail/grid_builder.h"

#include <cubist/core/error.h>
#include <cubist/core/srgb.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace cubist::test {
namespace {

/// Uniform in [-1, 1) from up to four integers and the seed (a 32-bit integer hash).
double hashUniform(std::uint32_t seed, std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d = 0)
{
    std::uint32_t h = seed * 0x9e3779b1u ^ a * 0x85ebca77u ^ b * 0xc2b2ae3du ^ c * 0x27d4eb2fu ^ d * 0x165667b1u;
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return double(h >> 8) * (2.0 / 16777216.0) - 1.0;
}

/// Zero mean, unit standard deviation, from four uniforms (Irwin-Hall, nearly Gaussian).
double hashNormal(std::uint32_t seed, int x, int y, int t, int c)
{
    double s = 0;
    for (std::uint32_t k = 0; k < 4; ++k)
        s += hashUniform(seed, std::uint32_t(x), std::uint32_t(y), std::uint32_t(t) * 4u + k, std::uint32_t(c) + 7u);
    return s * (1.0 / 1.1547005383792515); // sum of 4 U(-1, 1): variance 4/3
}

constexpr double kPi = 3.14159265358979323846;

/// One 8x8 block's DCT-like pattern at (x, y) inside it: a DC step and three low-frequency
/// cosine products with amplitudes and frequencies drawn from (block, salt).
double blockPattern(std::uint32_t seed, int bx, int by, std::uint32_t salt, int x, int y)
{
    double v = 0.5 * hashUniform(seed, std::uint32_t(bx), std::uint32_t(by), salt, 101);
    for (std::uint32_t k = 0; k < 3; ++k) {
        const double r = 0.5 * (hashUniform(seed, std::uint32_t(bx), std::uint32_t(by), salt, 200 + k) + 1); // [0, 1)
        const int u = int(r * 4) % 4, w = int(r * 16) % 4;
        const double a = hashUniform(seed, std::uint32_t(bx), std::uint32_t(by), salt, 300 + k);
        v += a * std::cos(kPi * (2 * x + 1) * u / 16.0) * std::cos(kPi * (2 * y + 1) * w / 16.0);
    }
    return v / 2.0; // about [-1, 1]
}

/// The disc's texture in sRGB code fractions, in the disc's own coordinates (it moves with
/// it, sampled continuously: sub-pixel shifts are exact): 16 plane waves of wavelengths from
/// 64 down to 5 pixels, directions and phases drawn from the seed, amplitudes falling with
/// frequency (a cloud-like, non-periodic texture), a little colour on top.
void discColour(std::uint32_t seed, double u, double v, double out[3])
{
    constexpr int kWaves = 16;
    double l = 0.5, r = 0, b = 0;
    for (int k = 0; k < kWaves; ++k) {
        const double wavelength = 64.0 * std::pow(5.0 / 64.0, k / double(kWaves - 1));
        const double dir = kPi * hashUniform(seed, 400, std::uint32_t(k), 0);
        const double phase = kPi * hashUniform(seed, 401, std::uint32_t(k), 0);
        const double w = 2 * kPi / wavelength;
        const double s = std::sin(w * (u * std::cos(dir) + v * std::sin(dir)) + phase);
        l += 0.11 * std::pow(wavelength / 64.0, 0.5) * s;
        if (k % 3 == 0) r += 0.04 * s;
        if (k % 3 == 1) b += 0.04 * s;
    }
    out[0] = l + r;
    out[1] = l;
    out[2] = l + b;
}

void checkOptions(const StaticClipOptions& o)
{
    if (o.width < 1 || o.height < 1 || o.frames < 1)
        throw ValueError("static clip " + std::to_string(o.width) + "x" + std::to_string(o.height) + "x" +
                         std::to_string(o.frames) + ": expected at least 1x1x1");
}

} // namespace

double staticClipRadius(const StaticClipOptions& o) { return o.radius >= 0 ? o.radius : o.height / 6.0; }

void staticClipCentre(const StaticClipOptions& o, double t, double& cx, double& cy)
{
    cx = (o.x0 >= 0 ? o.x0 : 0.3 * o.width) + o.vx * t;
    cy = (o.y0 >= 0 ? o.y0 : 0.45 * o.height) + o.vy * t;
}

Image staticClipFrame(const StaticClipOptions& o, int t)
{
    checkOptions(o);
    if (t < 0 || t >= o.frames)
        throw ValueError("static clip frame " + std::to_string(t) + ": expected 0:" + std::to_string(o.frames - 1));
    const auto& lut = srgbDecodeTable(8);
    Image img(o.width, o.height, {"R", "G", "B"});
    const double r = staticClipRadius(o);
    double cx, cy;
    staticClipCentre(o, t, cx, cy);
    for (int y = 0; y < o.height; ++y)
        for (int x = 0; x < o.width; ++x) {
            const int bx = x / 8, by = y / 8, ix = x % 8, iy = y % 8;
            const double bg = o.background + o.blockNoise * blockPattern(o.seed, bx, by, 0, ix, iy) +
                              o.blockFlicker * blockPattern(o.seed, bx, by, 1 + std::uint32_t(t), ix, iy);
            const double u = x + 0.5 - cx, v = y + 0.5 - cy;
            const double cover = std::clamp(r - std::sqrt(u * u + v * v) + 0.5, 0.0, 1.0);
            double disc[3] = {0, 0, 0};
            if (cover > 0) discColour(o.seed, u, v, disc);
            for (int c = 0; c < 3; ++c) {
                const double level = bg * (1 - cover) + 255.0 * disc[c] * cover +
                                     o.sensorNoise * hashNormal(o.seed, x, y, t, c);
                img.at(x, y, c) = lut[std::size_t(std::clamp(std::lround(level), 0L, 255L))];
            }
        }
    return img;
}

std::vector<Image> staticClipFrames(const StaticClipOptions& o)
{
    checkOptions(o);
    std::vector<Image> frames;
    frames.reserve(o.frames);
    for (int t = 0; t < o.frames; ++t) frames.push_back(staticClipFrame(o, t));
    return frames;
}

volume::Cube staticClipCube(const StaticClipOptions& o)
{
    checkOptions(o);
    volume::Cube cube;
    auto& info = cube.info;
    info.kind = "video";
    info.width = o.width;
    info.height = o.height;
    info.depth = info.sourceFrames = o.frames;
    info.fps = 24;
    info.colorSpace = "linear-srgb";
    info.source = "static clip " + std::to_string(o.width) + "x" + std::to_string(o.height) + "x" +
                  std::to_string(o.frames);
    volume::detail::SlabBuilder b(o.width, o.height, 3, volume::kColorField, info.source);
    for (int t = 0; t < o.frames; ++t) b.addSlice(staticClipFrame(o, t).data.data());
    auto g = b.finish();
    g->setTransform(volume::cubeTransform(info));
    volume::setGrid(cube, g);
    return cube;
}

Image staticClipTrueFlow(const StaticClipOptions& o, int t)
{
    checkOptions(o);
    Image f(o.width, o.height, {"dx", "dy"});
    const double r = staticClipRadius(o);
    double cx, cy;
    staticClipCentre(o, t, cx, cy);
    for (int y = 0; y < o.height; ++y)
        for (int x = 0; x < o.width; ++x) {
            const double u = x + 0.5 - cx, v = y + 0.5 - cy;
            if (u * u + v * v <= r * r) {
                f.at(x, y, 0) = float(o.vx);
                f.at(x, y, 1) = float(o.vy);
            }
        }
    return f;
}

std::vector<std::uint8_t> staticClipTrueStatic(const StaticClipOptions& o, int t, double margin)
{
    checkOptions(o);
    std::vector<std::uint8_t> m(std::size_t(o.width) * o.height, 1);
    const double reach = staticClipRadius(o) + margin;
    for (int k : {t, t + 1}) {
        double cx, cy;
        staticClipCentre(o, k, cx, cy);
        for (int y = 0; y < o.height; ++y)
            for (int x = 0; x < o.width; ++x) {
                const double u = x + 0.5 - cx, v = y + 0.5 - cy;
                if (u * u + v * v <= reach * reach) m[std::size_t(y) * o.width + x] = 0;
            }
    }
    return m;
}

std::vector<std::uint8_t> staticBackgroundMask(const Image& a, const Image& b, int box, double levels)
{
    if (a.width != b.width || a.height != b.height || a.numChannels() < 3 || b.numChannels() < 3)
        throw ValueError("staticBackgroundMask: frames of " + std::to_string(a.width) + "x" + std::to_string(a.height) +
                         " and " + std::to_string(b.width) + "x" + std::to_string(b.height) +
                         ": expected two RGB frames of one size");
    if (box < 1) throw ValueError("staticBackgroundMask: box " + std::to_string(box) + ": expected at least 1");
    const int W = a.width, H = a.height;
    auto luma = [](const Image& im, int x, int y) {
        return 0.2126 * encodeSrgb(im.at(x, y, 0), 8) + 0.7152 * encodeSrgb(im.at(x, y, 1), 8) +
               0.0722 * encodeSrgb(im.at(x, y, 2), 8);
    };
    // Integral image of |luma(b) - luma(a)|: sum[(y) * (W + 1) + x] over [0, x) x [0, y).
    std::vector<double> sum(std::size_t(W + 1) * (H + 1), 0.0);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            sum[std::size_t(y + 1) * (W + 1) + x + 1] = std::fabs(luma(b, x, y) - luma(a, x, y)) +
                                                         sum[std::size_t(y) * (W + 1) + x + 1] +
                                                         sum[std::size_t(y + 1) * (W + 1) + x] -
                                                         sum[std::size_t(y) * (W + 1) + x];
    std::vector<std::uint8_t> m(std::size_t(W) * H);
    const int h = box / 2;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int x0 = std::max(0, x - h), x1 = std::min(W, x - h + box);
            const int y0 = std::max(0, y - h), y1 = std::min(H, y - h + box);
            const double s = sum[std::size_t(y1) * (W + 1) + x1] - sum[std::size_t(y0) * (W + 1) + x1] -
                             sum[std::size_t(y1) * (W + 1) + x0] + sum[std::size_t(y0) * (W + 1) + x0];
            m[std::size_t(y) * W + x] = s / double((x1 - x0) * (y1 - y0)) < levels;
        }
    return m;
}

} // namespace cubist::test
