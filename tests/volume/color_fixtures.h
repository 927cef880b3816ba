#pragma once
// Analytic colour cubes (video-like) for tests.
#include <cubist/volume/vdb.h>

#include "detail/grid_builder.h"

#include <functional>

namespace cubist::test {

/// A grey video W x H x D whose linear value at (x, y, t) is f(x, y, t), in the "color" field.
inline volume::Cube greyVideo(int W, int H, int D, const std::function<double(double, double, double)>& f)
{
    volume::Cube cube;
    cube.info.kind = "video";
    cube.info.width = W;
    cube.info.height = H;
    cube.info.depth = cube.info.sourceFrames = D;
    cube.info.fps = 24;
    cube.info.colorSpace = "linear-srgb";
    cube.info.source = "analytic";
    volume::detail::SlabBuilder b(W, H, 3, volume::kColorField, "analytic");
    std::vector<float> s(std::size_t(W) * H * 3);
    for (int z = 0; z < D; ++z) {
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const float v = float(f(x, y, z));
                for (int c = 0; c < 3; ++c) s[(std::size_t(y) * W + x) * 3 + c] = v;
            }
        b.addSlice(s.data());
    }
    auto g = b.finish();
    g->setTransform(volume::cubeTransform(cube.info));
    volume::setGrid(cube, g);
    return cube;
}

} // namespace cubist::test
