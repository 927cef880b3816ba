#include "synthetic_video.h"

#include "bench_env.h"
#include "detail/grid_builder.h"

#include <cubist/core/image.h>
#include <cubist/core/srgb.h>
#include <cubist/output/writers.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <tbb/parallel_for.h>

namespace fs = std::filesystem;

namespace cubist::bench {
namespace {

/// Bump when the picture changes, so that folders from older runs are rewritten.
constexpr const char* kStamp = "complete-v1";

/// Uniform in [-1, 1) from a pixel and frame (a 32-bit integer hash; no state, no threads).
float hashNoise(int x, int y, int t)
{
    std::uint32_t h = std::uint32_t(x) * 0x8da6b343u ^ std::uint32_t(y) * 0xd8163841u ^
                      std::uint32_t(t) * 0xcb1ab31fu;
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return float(h >> 8) * (2.0f / 16777216.0f) - 1.0f;
}

float clamp01(float v) { return std::min(1.0f, std::max(0.0f, v)); }

std::string frameName(const std::string& dir, int t, const char* ext)
{
    char name[32];
    std::snprintf(name, sizeof name, "frame.%05d.%s", t, ext);
    return (fs::path(dir) / name).string();
}

/// Writes frames 0..n-1 into `dir` with writeFrame(t, path) unless its stamp is there.
template <typename WriteFrame>
std::string ensureSequence(const std::string& tag, int w, int h, int n, const char* ext,
                           WriteFrame writeFrame)
{
    const std::string dir = (fs::path(benchDir()) / (tag + "_" + std::to_string(w) + "x" +
                                                     std::to_string(h) + "x" + std::to_string(n)))
                                .string();
    const fs::path stamp = fs::path(dir) / kStamp;
    if (fs::exists(stamp)) return dir;
    fs::remove_all(dir);
    fs::create_directories(dir);
    tbb::parallel_for(0, n, [&](int t) { writeFrame(t, frameName(dir, t, ext)); });
    std::ofstream(stamp) << n << " frames\n";
    if (!fs::exists(stamp)) fail(stamp.string() + ": cannot write (disk full?)");
    return dir;
}

} // namespace

void syntheticFrame(int w, int h, int t, std::vector<std::uint8_t>& rgb)
{
    rgb.resize(std::size_t(w) * h * 3);
    constexpr double kTwoPi = 6.283185307179586;
    // A disc sweeping left and right, and a square drifting down and to the right; sizes
    // follow the frame height so that small frames look the same.
    const double discR = h / 6.0;
    const double discX = w * (0.2 + 0.3 * (1.0 + std::sin(kTwoPi * t / 150.0)));
    const double discY = h * (0.4 + 0.1 * std::cos(kTwoPi * t / 90.0));
    const double side = h / 5.0;
    const double sqX = std::fmod(3.0 * t, w + side) - side;
    const double sqY = h * 0.45 + std::fmod(1.0 * t, h * 0.35);
    std::vector<float> blue(w);
    for (int x = 0; x < w; ++x)
        blue[x] = float(0.45 + 0.3 * std::sin(kTwoPi * (1.5 * x / w + t / 120.0)));
    for (int y = 0; y < h; ++y) {
        const float g0 = 0.25f + 0.45f * float(y) / float(h);
        const double sy = std::min(y + 0.5 - sqY, sqY + side - (y + 0.5));
        for (int x = 0; x < w; ++x) {
            float c[3] = {0.2f + 0.55f * float(x) / float(w), g0, blue[x]};
            const double dx = x + 0.5 - discX, dy = y + 0.5 - discY;
            const float disc = clamp01(float(discR - std::sqrt(dx * dx + dy * dy) + 0.5));
            const double sx = std::min(x + 0.5 - sqX, sqX + side - (x + 0.5));
            const float square = clamp01(float(sx + 0.5)) * clamp01(float(sy + 0.5));
            const float discColor[3] = {0.90f, 0.35f, 0.20f}, squareColor[3] = {0.15f, 0.75f, 0.30f};
            const float noise = 0.006f * hashNoise(x, y, t);
            std::uint8_t* o = &rgb[(std::size_t(y) * w + x) * 3];
            for (int k = 0; k < 3; ++k) {
                float v = c[k] + (discColor[k] - c[k]) * disc;
                v += (squareColor[k] - v) * square;
                v = std::min(0.99f, std::max(0.01f, v + noise));
                o[k] = std::uint8_t(std::lround(v * 255.0f));
            }
        }
    }
}

void syntheticFrameLinear(int w, int h, int t, std::vector<float>& rgb)
{
    std::vector<std::uint8_t> codes;
    syntheticFrame(w, h, t, codes);
    const auto& lut = srgbDecodeTable(8);
    rgb.resize(codes.size());
    for (std::size_t i = 0; i < codes.size(); ++i) rgb[i] = lut[codes[i]];
}

std::string ensurePngSequence(int w, int h, int n)
{
    return ensureSequence("png", w, h, n, "png", [w, h](int t, const std::string& file) {
        std::vector<std::uint8_t> rgb;
        syntheticFrame(w, h, t, rgb);
        cv::Mat bgr(h, w, CV_8UC3);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::uint8_t* p = &rgb[(std::size_t(y) * w + x) * 3];
                bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(p[2], p[1], p[0]);
            }
        if (!cv::imwrite(file, bgr)) fail(file + ": cannot write PNG");
    });
}

std::string ensureExrSequence(int w, int h, int n)
{
    return ensureSequence("exr", w, h, n, "exr", [w, h](int t, const std::string& file) {
        Image img(w, h, {"R", "G", "B"});
        syntheticFrameLinear(w, h, t, img.data);
        output::writeExr(img, file, /*half=*/true);
    });
}

std::int64_t folderBytes(const std::string& dir)
{
    std::int64_t total = 0;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.is_regular_file()) total += std::int64_t(e.file_size());
    return total;
}

volume::Cube syntheticColorCube(int w, int h, int n)
{
    volume::Cube cube;
    volume::CubeInfo& info = cube.info;
    info.kind = "video";
    info.width = w;
    info.height = h;
    info.depth = info.sourceFrames = n;
    info.fps = 24;
    info.colorSpace = "linear-srgb";
    info.source = "synthetic " + std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(n);
    volume::detail::SlabBuilder builder(w, h, 3, volume::kColorField, info.source);
    std::vector<float> rgb;
    for (int t = 0; t < n; ++t) {
        syntheticFrameLinear(w, h, t, rgb);
        builder.addSlice(rgb.data());
    }
    auto grid = builder.finish();
    grid->setTransform(volume::cubeTransform(info));
    volume::setGrid(cube, grid);
    return cube;
}

} // namespace cubist::bench
