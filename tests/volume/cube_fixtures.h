#pragma once
// Analytic cubes for the volume tests.
#include <cubist/volume/vdb.h>

#include "detail/grid_builder.h"

#include <functional>

namespace cubist::test {

/// A float field f(x, y, z) sampled at voxel centres into a W x H x D cube named `name`.
inline volume::Cube analyticCube(int W, int H, int D, const std::function<double(double, double, double)>& f,
                                 const std::string& name = "value")
{
    volume::Cube cube;
    cube.info.width = W;
    cube.info.height = H;
    cube.info.depth = cube.info.sourceFrames = D;
    cube.info.source = "analytic";
    volume::detail::SlabBuilder b(W, H, 1, name, "analytic");
    std::vector<float> s(std::size_t(W) * H);
    for (int z = 0; z < D; ++z) {
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) s[std::size_t(y) * W + x] = float(f(x, y, z));
        b.addSlice(s.data());
    }
    auto g = b.finish();
    g->setTransform(volume::cubeTransform(cube.info));
    volume::setGrid(cube, g);
    return cube;
}

} // namespace cubist::test
