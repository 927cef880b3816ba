#include "detail/grid_builder.h"

#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace cubist::volume {
namespace {

/// Copies frames [t0, t1] into `out` (frame-major), visiting each 8x8 column of leaves once
/// per leaf depth and reading leaf buffers directly (z is the fastest index inside a leaf).
template <typename GridT, int C>
void copyFrames(const GridT& grid, int W, int H, int t0, int t1, float* out)
{
    using LeafT = typename GridT::TreeType::LeafNodeType;
    const int bx = (W + 7) / 8, by = (H + 7) / 8;
    const std::size_t frameSize = std::size_t(W) * H * C;
    tbb::parallel_for(tbb::blocked_range<int>(0, bx * by, 8), [&](const tbb::blocked_range<int>& r) {
        auto acc = grid.getConstAccessor();
        for (int b = r.begin(); b != r.end(); ++b) {
            const int x0 = (b % bx) * 8, y0 = (b / bx) * 8;
            const int xe = std::min(x0 + 8, W), ye = std::min(y0 + 8, H);
            for (int z0 = t0 & ~7; z0 <= t1; z0 += 8) {
                const int za = std::max(z0, t0), zb = std::min(z0 + 7, t1);
                const LeafT* leaf = acc.probeConstLeaf(openvdb::Coord(x0, y0, z0));
                for (int x = x0; x < xe; ++x)
                    for (int y = y0; y < ye; ++y) {
                        float* o = out + (std::size_t(y) * W + x) * C;
                        for (int z = za; z <= zb; ++z) {
                            const openvdb::Coord c(x, y, z);
                            // A leaf holds its voxels; elsewhere a tile or the background does.
                            const auto v = leaf ? leaf->getValue(LeafT::coordToOffset(c)) : acc.getValue(c);
                            float* d = o + std::size_t(z - t0) * frameSize;
                            if constexpr (C == 1) {
                                d[0] = v;
                            } else {
                                d[0] = v[0];
                                d[1] = v[1];
                                d[2] = v[2];
                            }
                        }
                    }
            }
        }
    });
}

} // namespace

int readFrames(const Cube& cube, const std::string& field, int t0, int count, std::vector<float>& out)
{
    const auto& i = cube.info;
    if (t0 < 0 || t0 >= i.depth || count < 1)
        throw ValueError(printable(i.source) + ": frame " + std::to_string(t0) + " is outside 0:" +
                         std::to_string(i.depth - 1));
    const int t1 = std::min(i.depth - 1, t0 + count - 1);
    const std::size_t n = std::size_t(i.width) * i.height * std::size_t(t1 - t0 + 1);
    checkMemory(double(n) * (cube.fieldType(field) == FieldType::Vec3 ? 3 : 1) * sizeof(float),
                printable(i.source) + ": " + std::to_string(t1 - t0 + 1) + " dense frame(s) of " +
                    std::to_string(i.width) + "x" + std::to_string(i.height));
    if (cube.fieldType(field) == FieldType::Vec3) {
        out.resize(n * 3);
        copyFrames<openvdb::Vec3fGrid, 3>(*vec3Grid(cube, field), i.width, i.height, t0, t1, out.data());
        return 3;
    }
    out.resize(n);
    copyFrames<openvdb::FloatGrid, 1>(*floatGrid(cube, field), i.width, i.height, t0, t1, out.data());
    return 1;
}

int readFrame(const Cube& cube, const std::string& field, int t, std::vector<float>& out)
{
    return readFrames(cube, field, t, 1, out);
}

struct FieldWriter::Impl {
    CubeInfo info;
    detail::SlabBuilder builder;
    Impl(const CubeInfo& i, int comps, std::string name)
        : info(i), builder(i.width, i.height, comps, name, i.source)
    {
    }
};

FieldWriter::FieldWriter(const CubeInfo& info, int comps, std::string name)
    : mImpl(std::make_unique<Impl>(info, comps, std::move(name)))
{
}

FieldWriter::~FieldWriter() = default;

void FieldWriter::add(const float* frame) { mImpl->builder.addSlice(frame); }

void FieldWriter::finishInto(Cube& cube)
{
    auto g = mImpl->builder.finish();
    g->setTransform(cubeTransform(mImpl->info));
    setGrid(cube, g);
}

} // namespace cubist::volume
