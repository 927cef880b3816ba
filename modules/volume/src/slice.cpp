#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <array>
#include <map>
#include <mutex>
#include <optional>
#include <type_traits>
#include <cmath>
#include <cstring>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "slice_sampler.h"
#include "slice_tile.h"

namespace cubist::volume {

Interp parseInterp(const std::string& s)
{
    if (s == "nearest") return Interp::Nearest;
    if (s == "linear" || s == "trilinear") return Interp::Linear;
    if (s == "cubic" || s == "tricubic") return Interp::Cubic;
    throw ValueError("SliceOptions::interp '" + s + "': expected nearest, linear or cubic");
}

const char* toString(Interp i)
{
    switch (i) {
    case Interp::Nearest: return "nearest";
    case Interp::Linear: return "linear";
    case Interp::Cubic: return "cubic";
    }
    return "?";
}

int interpRadius(Interp i) { return i == Interp::Nearest ? 0 : (i == Interp::Linear ? 1 : 2); }

namespace {

using namespace detail;

/// Writes the samples of one field into channels c0.. of `img` (one for a float grid, three
/// for a Vec3 grid).
template <Interp M, typename GridT>
void sliceGridAs(const GridT& grid, const LeafIndex<GridT>* index, const CubeInfo& info, const SliceGeometry& g,
                 Image& img, int c0)
{
    const int W = info.width, H = info.height, D = info.depth;
    // 16x16-pixel tiles: the leaves a tile reads stay in cache while it is sampled.
    constexpr int kTile = 16;
    const int tx = (g.width + kTile - 1) / kTile, ty = (g.height + kTile - 1) / kTile;
    const bool avx2 = sliceAvx2();
    tbb::parallel_for(tbb::blocked_range<int>(0, tx * ty, 4), [&](const tbb::blocked_range<int>& r) {
        TileSampler<GridT> ts(grid, W, H, D, index, avx2);
        GridSampler<GridT>& s = ts.sampler();
        for (int tile = r.begin(); tile != r.end(); ++tile) {
            const int i0 = (tile % tx) * kTile, j0 = (tile / tx) * kTile;
            const int nc = img.numChannels();
            const int i1 = std::min(i0 + kTile, g.width), j1 = std::min(j0 + kTile, g.height);
            Vec3 lo = g.pixelCenter(i0, j0), hi = lo;
            for (const Vec3& c : {g.pixelCenter(i1 - 1, j0), g.pixelCenter(i0, j1 - 1), g.pixelCenter(i1 - 1, j1 - 1)})
                for (int k = 0; k < 3; ++k) {
                    lo[k] = std::min(lo[k], c[k]);
                    hi[k] = std::max(hi[k], c[k]);
                }
            const auto kind = ts.begin(lo, hi);
            if (kind == TileSampler<GridT>::Tile::Outside) continue; // every pixel stays 0
            if (kind == TileSampler<GridT>::Tile::Table) {
                ts.template tile<M>(g, i0, i1, j0, j1, img, c0); // the plane rows walk the tile's leaves by index
                continue;
            }
            s.warm(lo, hi, M);
            for (int j = j0; j < j1; ++j) {
                float* out = &img.data[(std::size_t(j) * g.width + i0) * nc + c0];
                if constexpr (M == Interp::Nearest) {
                    const typename GridT::ValueType* src[kTile];
                    typename GridT::ValueType cst[kTile];
                    s.nearestRow(g.pixelCenter(i0, j), g.du, i1 - i0, src, cst);
                    for (int k = 0; k < i1 - i0; ++k, out += nc) {
                        if (!src[k]) continue; // stays 0
                        if constexpr (std::is_same_v<typename GridT::ValueType, float>) {
                            out[0] = *src[k];
                        } else {
                            out[0] = (*src[k])[0];
                            out[1] = (*src[k])[1];
                            out[2] = (*src[k])[2];
                        }
                    }
                    continue;
                }
                // Step along the row instead of recomputing each pixel centre.
                Vec3 p = g.pixelCenter(i0, j);
                for (int i = i0; i < i1; ++i, p = p + g.du)
                    if (inside(p, W, H, D)) s.template prefetch<M>(p);
                p = g.pixelCenter(i0, j);
                for (int i = i0; i < i1; ++i, p = p + g.du, out += nc) {
                    if (!inside(p, W, H, D)) continue; // stays 0
                    const auto v = s.template sample<M>(p);
                    if constexpr (std::is_same_v<typename GridT::ValueType, float>) {
                        out[0] = v;
                    } else {
                        out[0] = v[0];
                        out[1] = v[1];
                        out[2] = v[2];
                    }
                }
            }
        }
    });
}

template <typename GridT>
void sliceGrid(const GridT& grid, const LeafIndex<GridT>* index, const CubeInfo& info, const SliceGeometry& g,
               Interp mode, Image& img, int c0)
{
    switch (mode) {
    case Interp::Nearest: return sliceGridAs<Interp::Nearest>(grid, index, info, g, img, c0);
    case Interp::Linear: return sliceGridAs<Interp::Linear>(grid, index, info, g, img, c0);
    case Interp::Cubic: return sliceGridAs<Interp::Cubic>(grid, index, info, g, img, c0);
    }
}

/// CubeSlicer's leaf indices, one a field, each built at its field's first slice.
struct Indices {
    std::mutex mutex;
    std::map<std::string, std::unique_ptr<LeafIndex<openvdb::FloatGrid>>> flt;
    std::map<std::string, std::unique_ptr<LeafIndex<openvdb::Vec3fGrid>>> vec;

    template <typename GridT>
    const LeafIndex<GridT>* get(const std::string& field, const GridT& grid, const CubeInfo& d)
    {
        const int n[3] = {d.width, d.height, d.depth};
        if (!LeafIndex<GridT>::fits(n)) return nullptr;
        std::lock_guard<std::mutex> lock(mutex);
        auto& map = [&]() -> auto& {
            if constexpr (std::is_same_v<GridT, openvdb::FloatGrid>) return flt;
            else return vec;
        }();
        auto& slot = map[field];
        // Isolated: a thread waiting in the build's parallel_for must not take up another
        // slice of the same slicer (it would wait on this lock).
        if (!slot) tbb::this_task_arena::isolate([&] { slot = std::make_unique<LeafIndex<GridT>>(grid, n); });
        return slot.get();
    }
};

void addChannels(const Cube& cube, const std::string& field, bool primary, std::vector<std::string>& names)
{
    const FieldType t = cube.fieldType(field);
    if (t == FieldType::Vec3) {
        for (const char* c : {"R", "G", "B"}) names.push_back(primary ? std::string(c) : field + "." + c);
    } else {
        names.push_back(field);
    }
}

void sampleField(const Cube& cube, const std::string& field, const SliceGeometry& g, Interp mode,
                 Image& img, int c0, Indices* indices)
{
    if (cube.fieldType(field) == FieldType::Vec3) {
        const auto grid = vec3Grid(cube, field);
        sliceGrid(*grid, indices ? indices->get(field, *grid, cube.info) : nullptr, cube.info, g, mode, img, c0);
    } else {
        const auto grid = floatGrid(cube, field);
        sliceGrid(*grid, indices ? indices->get(field, *grid, cube.info) : nullptr, cube.info, g, mode, img, c0);
    }
}

} // namespace

namespace {
std::string sizeText(const SliceGeometry& g) { return std::to_string(g.width) + "x" + std::to_string(g.height); }
} // namespace

VoxelBox sliceWindow(const std::vector<SliceGeometry>& geoms, const CubeInfo& d, Interp mode)
{
    // Each plane becomes an image: refuse one past the memory budget before walking its
    // pixels (RGBA floats: the widest a slice takes without extra fields).
    for (const auto& g : geoms)
        checkMemory(double(g.width) * double(g.height) * 4 * sizeof(float), "a " + sizeText(g) + " slice image");
    const int r = interpRadius(mode);
    VoxelBox box;
    box.min = {d.width, d.height, d.depth};
    box.max = {-1, -1, -1};
    bool any = false;
    for (const auto& g : geoms) {
        for (int j = 0; j < g.height; ++j)
            for (int i = 0; i < g.width; ++i) {
                const Vec3 p = g.pixelCenter(i, j);
                if (!inside(p, d.width, d.height, d.depth)) continue;
                any = true;
                for (int a = 0; a < 3; ++a) {
                    // nearest reads floor or floor+1; linear floor..floor+1; cubic floor-1..floor+2
                    const int lo = int(std::floor(p[a])) - (r == 2 ? 1 : 0);
                    const int hi = int(std::floor(p[a])) + std::max(r, 1);
                    box.min[a] = std::min(box.min[a], lo);
                    box.max[a] = std::max(box.max[a], hi);
                }
            }
    }
    if (!any) throw ValueError(printable(d.source) + ": the cutting plane misses the volume (" +
                               std::to_string(d.width) + "x" + std::to_string(d.height) + "x" +
                               std::to_string(d.depth) + " voxels)");
    const int dims[3] = {d.width, d.height, d.depth};
    for (int a = 0; a < 3; ++a) {
        box.min[a] = std::clamp(box.min[a], 0, dims[a] - 1);
        box.max[a] = std::clamp(box.max[a], 0, dims[a] - 1);
    }
    return box;
}

namespace {

/// The slice into `img`: a new image when `reuse` is false; else img's storage is kept where
/// it is large enough and every value is written.
void sliceWith(const Cube& cube, const SliceGeometry& g, const SliceOptions& opts, Indices* indices, Image& img,
               bool reuse)
{
    if (g.width <= 0 || g.height <= 0) throw ValueError("slice has no pixels");
    const std::string field = opts.field.empty() ? cube.defaultField() : opts.field;
    std::vector<std::string> names;
    addChannels(cube, field, true, names);
    std::vector<int> starts{0};
    for (const auto& e : opts.extra) {
        starts.push_back(int(names.size()));
        addChannels(cube, e, false, names);
    }
    const int alphaChannel = opts.alpha ? int(names.size()) : -1;
    if (opts.alpha) names.push_back("A");
    checkMemory(double(g.width) * double(g.height) * sizeof(float) * double(names.size() + (opts.alpha ? 1 : 0)),
                "a " + sizeText(g) + " slice image of " + std::to_string(names.size()) + " channels");
    if (reuse) {
        img.width = g.width;
        img.height = g.height;
        img.channels = std::move(names);
        img.data.resize(std::size_t(g.width) * std::size_t(g.height) * img.channels.size());
        // Zeroed in parallel, in bands of 16 rows (the tiles'): the samples then overwrite
        // lines already in cache. (Writing only the pixels outside the cube instead, in the
        // tiles' pass, left each tile's stores to miss one after another: slower.)
        const std::size_t row = std::size_t(g.width) * img.channels.size();
        float* data = img.data.data();
        tbb::parallel_for(tbb::blocked_range<int>(0, (g.height + 15) / 16), [&](const tbb::blocked_range<int>& r) {
            const std::size_t j0 = std::size_t(r.begin()) * 16, j1 = std::min(std::size_t(r.end()) * 16, std::size_t(g.height));
            std::memset(data + j0 * row, 0, (j1 - j0) * row * sizeof(float));
        });
    } else {
        img = Image(g.width, g.height, std::move(names));
    }
    sampleField(cube, field, g, opts.interp, img, 0, indices);
    for (std::size_t k = 0; k < opts.extra.size(); ++k)
        sampleField(cube, opts.extra[k], g, opts.interp, img, starts[k + 1], indices);
    if (alphaChannel >= 0) {
        const auto& d = cube.info;
        const bool own = cube.hasField(kAlphaField) && cube.fieldType(kAlphaField) == FieldType::Float;
        Image a(g.width, g.height, {"A"});
        if (own) sampleField(cube, kAlphaField, g, opts.interp, a, 0, indices);
        for (int j = 0; j < g.height; ++j)
            for (int i = 0; i < g.width; ++i)
                img.at(i, j, alphaChannel) = inside(g.pixelCenter(i, j), d.width, d.height, d.depth)
                                                 ? (own ? a.at(i, j, 0) : 1.0f)
                                                 : 0.0f;
    }
}

} // namespace

Image sliceCube(const Cube& cube, const SliceGeometry& g, const SliceOptions& opts)
{
    Image img;
    sliceWith(cube, g, opts, nullptr, img, false);
    return img;
}

void sliceCube(const Cube& cube, const SliceGeometry& g, const SliceOptions& opts, Image& out)
{
    sliceWith(cube, g, opts, nullptr, out, true);
}

struct CubeSlicer::Impl {
    const Cube* cube;
    Indices indices;
};

CubeSlicer::CubeSlicer(const Cube& cube) : mImpl(std::make_unique<Impl>())
{
    mImpl->cube = &cube;
}
CubeSlicer::~CubeSlicer() = default;
CubeSlicer::CubeSlicer(CubeSlicer&&) noexcept = default;
CubeSlicer& CubeSlicer::operator=(CubeSlicer&&) noexcept = default;

Image CubeSlicer::slice(const SliceGeometry& g, const SliceOptions& opts) const
{
    Image img;
    sliceWith(*mImpl->cube, g, opts, &mImpl->indices, img, false);
    return img;
}

void CubeSlicer::slice(const SliceGeometry& g, const SliceOptions& opts, Image& out) const
{
    sliceWith(*mImpl->cube, g, opts, &mImpl->indices, out, true);
}

struct FieldSampler::Impl {
    CubeInfo info;
    Interp mode;
    std::optional<GridSampler<openvdb::Vec3fGrid>> vec;
    std::optional<GridSampler<openvdb::FloatGrid>> flt;
    openvdb::GridBase::ConstPtr keep; // the grid outlives the accessor
};

FieldSampler::FieldSampler(const Cube& cube, const std::string& field, Interp mode)
    : mImpl(std::make_unique<Impl>())
{
    const auto& d = cube.info;
    mImpl->info = d;
    mImpl->mode = mode;
    if (cube.fieldType(field) == FieldType::Vec3) {
        auto g = vec3Grid(cube, field);
        mImpl->keep = g;
        mImpl->vec.emplace(*g, d.width, d.height, d.depth);
    } else {
        auto g = floatGrid(cube, field);
        mImpl->keep = g;
        mImpl->flt.emplace(*g, d.width, d.height, d.depth);
    }
}

FieldSampler::~FieldSampler() = default;
FieldSampler::FieldSampler(FieldSampler&&) noexcept = default;
FieldSampler& FieldSampler::operator=(FieldSampler&&) noexcept = default;

int FieldSampler::components() const { return mImpl->vec ? 3 : 1; }

std::array<float, 3> FieldSampler::at(Vec3 p)
{
    const auto& d = mImpl->info;
    if (!inside(p, d.width, d.height, d.depth)) return {0, 0, 0};
    if (mImpl->vec) {
        const auto v = mImpl->vec->sample(p, mImpl->mode);
        return {v[0], v[1], v[2]};
    }
    return {mImpl->flt->sample(p, mImpl->mode), 0, 0};
}

std::array<float, 3> sampleAt(const Cube& cube, const std::string& field, Vec3 p, Interp mode)
{
    return FieldSampler(cube, field, mode).at(p);
}

} // namespace cubist::volume
