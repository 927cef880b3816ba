#pragma once
// Analytic colour cubes (video-like) for tests.
#include <cubist/volume/vdb.h>

#include "detail/grid_builder.h"

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace cubist::test {

/// An integer hash in [0, 1): noise that is the same in every run.
inline double hash01(int x, int y, int t, int salt = 0)
{
    std::uint32_t h = std::uint32_t(x) * 0x9e3779b1u ^ std::uint32_t(y) * 0x85ebca77u ^ std::uint32_t(t) * 0xc2b2ae3du ^
                      std::uint32_t(salt) * 0x27d4eb2fu;
    h ^= h >> 15;
    h *= 0x2c1b3c6du;
    h ^= h >> 12;
    h *= 0x297a2d39u;
    h ^= h >> 15;
    return double(h >> 8) / 16777216.0;
}

/// The vec3 grid `name` of f(x, y, t) at the voxels of a W x H x D cube (info: `info`'s).
inline openvdb::GridBase::Ptr vec3Grid(const volume::CubeInfo& info,
                                       const std::function<std::array<double, 3>(int, int, int)>& f,
                                       const std::string& name)
{
    const int W = info.width, H = info.height, D = info.depth;
    volume::detail::SlabBuilder b(W, H, 3, name, "analytic");
    std::vector<float> s(std::size_t(W) * H * 3);
    for (int z = 0; z < D; ++z) {
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const auto v = f(x, y, z);
                for (int c = 0; c < 3; ++c) s[(std::size_t(y) * W + x) * 3 + c] = float(v[std::size_t(c)]);
            }
        b.addSlice(s.data());
    }
    auto g = b.finish();
    g->setTransform(volume::cubeTransform(info));
    return g;
}

/// The info of a W x H x D linear-sRGB video at 24 frames/s from `source`.
inline volume::CubeInfo videoInfo(int W, int H, int D, const std::string& source = "analytic")
{
    volume::CubeInfo info;
    info.kind = "video";
    info.width = W;
    info.height = H;
    info.depth = info.sourceFrames = D;
    info.fps = 24;
    info.colorSpace = "linear-srgb";
    info.source = source;
    return info;
}

/// A colour video W x H x D whose linear RGB at (x, y, t) is f(x, y, t), in the "color" field.
inline volume::Cube colourVideo(int W, int H, int D, const std::function<std::array<double, 3>(int, int, int)>& f)
{
    volume::Cube cube;
    cube.info = videoInfo(W, H, D);
    volume::setGrid(cube, vec3Grid(cube.info, f, volume::kColorField));
    return cube;
}

/// A grey video W x H x D whose linear value at (x, y, t) is f(x, y, t), in the "color" field.
inline volume::Cube greyVideo(int W, int H, int D, const std::function<double(double, double, double)>& f)
{
    return colourVideo(W, H, D, [&](int x, int y, int t) -> std::array<double, 3> {
        const double v = float(f(x, y, t));
        return {v, v, v};
    });
}

} // namespace cubist::test
