#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/core/text.h>
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <array>
#include <optional>
#include <cmath>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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

inline bool inside(const Vec3& p, int W, int H, int D)
{
    return p.x >= -0.5 && p.x <= W - 0.5 && p.y >= -0.5 && p.y <= H - 0.5 && p.z >= -0.5 &&
           p.z <= D - 0.5;
}

inline double value(float v, int) { return v; }
inline double value(const openvdb::Vec3f& v, int c) { return v[c]; }

/// Samples one grid with clamp-to-edge taps. Cheap to copy: one per thread chunk.
template <typename GridT>
class GridSampler {
public:
    using V = typename GridT::ValueType;
    using LeafT = typename GridT::TreeType::LeafNodeType;
    GridSampler(const GridT& g, int W, int H, int D) : mAcc(g.getConstAccessor()), mW(W), mH(H), mD(D) {}

    __attribute__((always_inline)) V fetch(int x, int y, int z)
    {
        x = std::clamp(x, 0, mW - 1);
        y = std::clamp(y, 0, mH - 1);
        z = std::clamp(z, 0, mD - 1);
        // Taps that straddle leaves alternate between up to eight of them, which defeats the
        // accessor's one-leaf cache: keep a small direct-mapped cache of leaf pointers.
        const openvdb::Coord origin(x & ~7, y & ~7, z & ~7);
        Slot& s = mSlots[((x >> 3) * 73856093u ^ (y >> 3) * 19349663u ^ (z >> 3) * 83492791u) & (kSlots - 1)];
        if (!s.valid || s.origin != origin) {
            s.origin = origin;
            s.leaf = mAcc.probeConstLeaf(origin);
            s.valid = true;
        }
        if (s.leaf) return s.leaf->buffer().data()[LeafT::coordToOffset(openvdb::Coord(x, y, z))];
        return mAcc.getValue(openvdb::Coord(x, y, z)); // a tile or the background
    }

    V sample(const Vec3& p, Interp mode)
    {
        switch (mode) {
        case Interp::Nearest:
            return fetch(int(std::floor(p.x + 0.5)), int(std::floor(p.y + 0.5)), int(std::floor(p.z + 0.5)));
        case Interp::Linear: return linear(p);
        case Interp::Cubic: return cubic(p);
        }
        return V(0);
    }

private:
    struct Slot {
        openvdb::Coord origin;
        const LeafT* leaf = nullptr;
        bool valid = false;
    };
    static constexpr unsigned kSlots = 64;
    typename GridT::ConstAccessor mAcc;
    int mW, mH, mD;
    std::array<Slot, kSlots> mSlots{};

    __attribute__((always_inline)) V linear(const Vec3& p)
    {
        const double fx0 = std::floor(p.x), fy0 = std::floor(p.y), fz0 = std::floor(p.z);
        const int x = int(fx0), y = int(fy0), z = int(fz0);
        const float fx = float(p.x - fx0), fy = float(p.y - fy0), fz = float(p.z - fz0);
        // Fast path: all eight taps inside one leaf (two thirds of samples), read from its
        // buffer by offset (z fastest: +1 in z is +1, in y +8, in x +64).
        if (x >= 0 && y >= 0 && z >= 0 && x + 1 < mW && y + 1 < mH && z + 1 < mD && (x & 7) != 7 &&
            (y & 7) != 7 && (z & 7) != 7) {
            if (const auto* leaf = mAcc.probeConstLeaf(openvdb::Coord(x, y, z))) {
                const auto o = LeafT::coordToOffset(openvdb::Coord(x, y, z));
                const V* d = leaf->buffer().data();
                const V a = d[o] + (d[o + 64] - d[o]) * fx, b = d[o + 8] + (d[o + 72] - d[o + 8]) * fx;
                const V c = d[o + 1] + (d[o + 65] - d[o + 1]) * fx, e = d[o + 9] + (d[o + 73] - d[o + 9]) * fx;
                const V f0 = a + (b - a) * fy, f1 = c + (e - c) * fy;
                return f0 + (f1 - f0) * fz;
            }
        }
        const V c000 = fetch(x, y, z), c100 = fetch(x + 1, y, z);
        const V c010 = fetch(x, y + 1, z), c110 = fetch(x + 1, y + 1, z);
        const V c001 = fetch(x, y, z + 1), c101 = fetch(x + 1, y, z + 1);
        const V c011 = fetch(x, y + 1, z + 1), c111 = fetch(x + 1, y + 1, z + 1);
        const V a = c000 + (c100 - c000) * fx, b = c010 + (c110 - c010) * fx;
        const V c = c001 + (c101 - c001) * fx, d = c011 + (c111 - c011) * fx;
        const V e = a + (b - a) * fy, f = c + (d - c) * fy;
        return e + (f - e) * fz;
    }

    static void catmullRom(float t, float w[4])
    {
        const float t2 = t * t, t3 = t2 * t;
        w[0] = 0.5f * (-t3 + 2 * t2 - t);
        w[1] = 0.5f * (3 * t3 - 5 * t2 + 2);
        w[2] = 0.5f * (-3 * t3 + 4 * t2 + t);
        w[3] = 0.5f * (t3 - t2);
    }

    V cubic(const Vec3& p)
    {
        const double fx0 = std::floor(p.x), fy0 = std::floor(p.y), fz0 = std::floor(p.z);
        const int x = int(fx0), y = int(fy0), z = int(fz0);
        float wx[4], wy[4], wz[4];
        catmullRom(float(p.x - fx0), wx);
        catmullRom(float(p.y - fy0), wy);
        catmullRom(float(p.z - fz0), wz);
        V sum = V(0);
        for (int k = 0; k < 4; ++k) {
            V plane = V(0);
            for (int j = 0; j < 4; ++j) {
                V row = V(0);
                for (int i = 0; i < 4; ++i) row = row + fetch(x - 1 + i, y - 1 + j, z - 1 + k) * wx[i];
                plane = plane + row * wy[j];
            }
            sum = sum + plane * wz[k];
        }
        return sum;
    }
};

/// Writes the samples of one field into channels [c0, c0 + comps) of `img`.
template <typename GridT>
void sliceGrid(const GridT& grid, const CubeInfo& info, const SliceGeometry& g, Interp mode,
               Image& img, int c0, int comps)
{
    const int W = info.width, H = info.height, D = info.depth;
    // 16x16-pixel tiles: the leaves a tile reads stay in cache while it is sampled.
    constexpr int kTile = 16;
    const int tx = (g.width + kTile - 1) / kTile, ty = (g.height + kTile - 1) / kTile;
    tbb::parallel_for(tbb::blocked_range<int>(0, tx * ty, 4), [&](const tbb::blocked_range<int>& r) {
        GridSampler<GridT> s(grid, W, H, D);
        for (int tile = r.begin(); tile != r.end(); ++tile) {
            const int i0 = (tile % tx) * kTile, j0 = (tile / tx) * kTile;
            const int nc = img.numChannels();
            for (int j = j0; j < std::min(j0 + kTile, g.height); ++j) {
                // Step along the row instead of recomputing each pixel centre.
                Vec3 p = g.pixelCenter(i0, j);
                float* out = &img.data[(std::size_t(j) * g.width + i0) * nc + c0];
                for (int i = i0; i < std::min(i0 + kTile, g.width); ++i, p = p + g.du, out += nc) {
                    if (!inside(p, W, H, D)) continue; // stays 0
                    const auto v = s.sample(p, mode);
                    for (int c = 0; c < comps; ++c) out[c] = float(value(v, c));
                }
            }
        }
    });
}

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
                 Image& img, int c0)
{
    if (cube.fieldType(field) == FieldType::Vec3)
        sliceGrid(*vec3Grid(cube, field), cube.info, g, mode, img, c0, 3);
    else
        sliceGrid(*floatGrid(cube, field), cube.info, g, mode, img, c0, 1);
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

Image sliceCube(const Cube& cube, const SliceGeometry& g, const SliceOptions& opts)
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
    Image img(g.width, g.height, names);
    sampleField(cube, field, g, opts.interp, img, 0);
    for (std::size_t k = 0; k < opts.extra.size(); ++k)
        sampleField(cube, opts.extra[k], g, opts.interp, img, starts[k + 1]);
    if (alphaChannel >= 0) {
        const auto& d = cube.info;
        const bool own = cube.hasField(kAlphaField) && cube.fieldType(kAlphaField) == FieldType::Float;
        Image a(g.width, g.height, {"A"});
        if (own) sampleField(cube, kAlphaField, g, opts.interp, a, 0);
        for (int j = 0; j < g.height; ++j)
            for (int i = 0; i < g.width; ++i)
                img.at(i, j, alphaChannel) = inside(g.pixelCenter(i, j), d.width, d.height, d.depth)
                                                 ? (own ? a.at(i, j, 0) : 1.0f)
                                                 : 0.0f;
    }
    return img;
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
