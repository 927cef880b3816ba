#include "detail/grid_builder.h"

#include <cubist/core/error.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/vdb.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace cubist::volume {
namespace {

template <typename GridT, int C>
void copyFrame(const GridT& grid, int W, int H, int t, float* out)
{
    using LeafT = typename GridT::TreeType::LeafNodeType;
    const int bx = (W + 7) / 8, by = (H + 7) / 8;
    tbb::parallel_for(tbb::blocked_range<int>(0, bx * by, 16), [&](const tbb::blocked_range<int>& r) {
        auto acc = grid.getConstAccessor();
        for (int b = r.begin(); b != r.end(); ++b) {
            const int x0 = (b % bx) * 8, y0 = (b / bx) * 8;
            const openvdb::Coord origin(x0, y0, t);
            const LeafT* leaf = acc.probeConstLeaf(origin);
            for (int y = y0; y < std::min(y0 + 8, H); ++y)
                for (int x = x0; x < std::min(x0 + 8, W); ++x) {
                    const openvdb::Coord c(x, y, t);
                    // A leaf holds its voxels; elsewhere a tile or the background does.
                    const auto v = leaf ? leaf->getValue(c) : acc.getValue(c);
                    float* o = out + (std::size_t(y) * W + x) * C;
                    if constexpr (C == 1) {
                        o[0] = v;
                    } else {
                        o[0] = v[0];
                        o[1] = v[1];
                        o[2] = v[2];
                    }
                }
        }
    });
}

} // namespace

int readFrame(const Cube& cube, const std::string& field, int t, std::vector<float>& out)
{
    const auto& i = cube.info;
    if (t < 0 || t >= i.depth)
        throw ValueError(i.source + ": frame " + std::to_string(t) + " is outside 0:" +
                         std::to_string(i.depth - 1));
    const std::size_t n = std::size_t(i.width) * i.height;
    if (cube.fieldType(field) == FieldType::Vec3) {
        out.resize(n * 3);
        copyFrame<openvdb::Vec3fGrid, 3>(*vec3Grid(cube, field), i.width, i.height, t, out.data());
        return 3;
    }
    out.resize(n);
    copyFrame<openvdb::FloatGrid, 1>(*floatGrid(cube, field), i.width, i.height, t, out.data());
    return 1;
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
