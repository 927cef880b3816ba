// sliceCube and FieldSampler against a plain reference sampler: every tap read through the
// grid accessor's getValue with clamp-to-edge coordinates, the interpolation written out as
// sliceCube has always done it (same float operations in the same order, pixel centres
// stepped along 16-pixel tile rows from pixelCenter). Results must be the same bits, on
// sparse grids with absent leaves, leaf- and node-sized tiles of many values, a background
// that is not 0, voxels stored beyond the cube's sides (never to be read), odd sizes,
// one-voxel-thick cubes, planes grazing the cube's faces and planes wholly outside.
#include <cubist/volume/slice.h>
#include <cubist/volume/vdb.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <gtest/gtest.h>
#include <random>
#include <tbb/parallel_for.h>

using namespace cubist;
using namespace cubist::volume;

namespace {

template <typename GridT>
class Reference {
public:
    using V = typename GridT::ValueType;
    Reference(const GridT& g, const CubeInfo& d) : mAcc(g.getConstAccessor()), mW(d.width), mH(d.height), mD(d.depth) {}

    V sample(const Vec3& p, Interp mode)
    {
        if (mode == Interp::Nearest)
            return fetch(int(std::floor(p.x + 0.5)), int(std::floor(p.y + 0.5)), int(std::floor(p.z + 0.5)));
        const double fx0 = std::floor(p.x), fy0 = std::floor(p.y), fz0 = std::floor(p.z);
        const int x = int(fx0), y = int(fy0), z = int(fz0);
        if (mode == Interp::Linear) {
            const float fx = float(p.x - fx0), fy = float(p.y - fy0), fz = float(p.z - fz0);
            const V c000 = fetch(x, y, z), c100 = fetch(x + 1, y, z);
            const V c010 = fetch(x, y + 1, z), c110 = fetch(x + 1, y + 1, z);
            const V c001 = fetch(x, y, z + 1), c101 = fetch(x + 1, y, z + 1);
            const V c011 = fetch(x, y + 1, z + 1), c111 = fetch(x + 1, y + 1, z + 1);
            const V a = c000 + (c100 - c000) * fx, b = c010 + (c110 - c010) * fx;
            const V c = c001 + (c101 - c001) * fx, d = c011 + (c111 - c011) * fx;
            const V e = a + (b - a) * fy, f = c + (d - c) * fy;
            return e + (f - e) * fz;
        }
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

private:
    typename GridT::ConstAccessor mAcc;
    int mW, mH, mD;

    V fetch(int x, int y, int z)
    {
        return mAcc.getValue(openvdb::Coord(std::clamp(x, 0, mW - 1), std::clamp(y, 0, mH - 1), std::clamp(z, 0, mD - 1)));
    }
    static void catmullRom(float t, float w[4])
    {
        const float t2 = t * t, t3 = t2 * t;
        w[0] = 0.5f * (-t3 + 2 * t2 - t);
        w[1] = 0.5f * (3 * t3 - 5 * t2 + 2);
        w[2] = 0.5f * (-3 * t3 + 4 * t2 + t);
        w[3] = 0.5f * (t3 - t2);
    }
};

bool insideCube(const Vec3& p, const CubeInfo& d)
{
    return p.x >= -0.5 && p.x <= d.width - 0.5 && p.y >= -0.5 && p.y <= d.height - 0.5 && p.z >= -0.5 &&
           p.z <= d.depth - 0.5;
}

float component(float v, int) { return v; }
float component(const openvdb::Vec3f& v, int c) { return v[c]; }

template <typename GridT>
Image referenceSlice(const GridT& grid, const CubeInfo& d, const SliceGeometry& g, Interp mode, int comps)
{
    Reference<GridT> ref(grid, d);
    Image img(g.width, g.height, std::vector<std::string>(std::size_t(comps), "c"));
    for (int j = 0; j < g.height; ++j)
        for (int i0 = 0; i0 < g.width; i0 += 16) {
            Vec3 p = g.pixelCenter(i0, j);
            for (int i = i0; i < std::min(i0 + 16, g.width); ++i, p = p + g.du) {
                if (!insideCube(p, d)) continue;
                const auto v = ref.sample(p, mode);
                for (int c = 0; c < comps; ++c) img.at(i, j, c) = component(v, c);
            }
        }
    return img;
}

/// Bit-for-bit equality; names the first pixel that differs.
void expectSameBits(const Image& a, const Image& b, const std::string& what)
{
    ASSERT_EQ(a.data.size(), b.data.size()) << what;
    for (std::size_t k = 0; k < a.data.size(); ++k) {
        std::uint32_t x, y;
        std::memcpy(&x, &a.data[k], 4);
        std::memcpy(&y, &b.data[k], 4);
        if (x != y) {
            const std::size_t px = k / a.channels.size();
            FAIL() << what << ": pixel (" << px % a.width << ", " << px / a.width << ") channel "
                   << k % a.channels.size() << ": " << a.data[k] << " against the reference's " << b.data[k];
        }
    }
}

float randomValue(std::mt19937& rng) { return std::uniform_real_distribution<float>(-2, 2)(rng); }
openvdb::Vec3f randomValue3(std::mt19937& rng) { return {randomValue(rng), randomValue(rng), randomValue(rng)}; }

/// A sparse W x H x D cube: per 8^3 block at random, absent (the background), dense random
/// voxels, a leaf-sized tile of its own value, or a few voxels set in a leaf; blocks reach
/// past the cube's sides (voxels there hold values that the edge clamp must never read). With
/// `nodeTile`, a 128^3 tile of one value first, partly overwritten by the blocks.
template <typename GridT, typename Rand>
Cube sparseCube(int W, int H, int D, typename GridT::ValueType background, unsigned seed, Rand rand, bool nodeTile = false)
{
    Cube c;
    c.info.width = W;
    c.info.height = H;
    c.info.depth = c.info.sourceFrames = D;
    c.info.source = "sparse";
    auto grid = GridT::create(background);
    grid->setName("value");
    auto& tree = grid->tree();
    std::mt19937 rng(seed);
    if (nodeTile) tree.addTile(2, openvdb::Coord(0, 0, 0), rand(rng), true);
    for (int bz = 0; bz < D + 8; bz += 8)
        for (int by = 0; by < H + 8; by += 8)
            for (int bx = 0; bx < W + 8; bx += 8) {
                const int kind = int(rng() % 4);
                if (kind == 0) continue;
                if (kind == 2) {
                    tree.addTile(1, openvdb::Coord(bx, by, bz), rand(rng), true);
                    continue;
                }
                for (int z = bz; z < bz + 8; ++z)
                    for (int y = by; y < by + 8; ++y)
                        for (int x = bx; x < bx + 8; ++x)
                            if (kind == 1 || rng() % 16 == 0) tree.setValue(openvdb::Coord(x, y, z), rand(rng));
            }
    grid->setTransform(cubeTransform(c.info));
    setGrid(c, grid);
    return c;
}

Cube floatCube(int W, int H, int D, unsigned seed, bool nodeTile = false)
{
    return sparseCube<openvdb::FloatGrid>(W, H, D, 0.25f, seed, randomValue, nodeTile);
}
Cube vec3Cube(int W, int H, int D, unsigned seed)
{
    return sparseCube<openvdb::Vec3fGrid>(W, H, D, openvdb::Vec3f(0.25f, -0.5f, 1.0f), seed, randomValue3);
}

SliceGeometry lattice(Vec3 origin, Vec3 du, Vec3 dv, int w, int h)
{
    SliceGeometry g;
    g.origin = origin;
    g.du = du;
    g.dv = dv;
    g.width = w;
    g.height = h;
    return g;
}

/// Planes through and around a W x H x D cube: oblique ones at several angles and scales,
/// larger than the cube; the six faces' grazing planes (pixel centres exactly on x = -0.5,
/// x = W - 0.5, ...), and just inside them; and one wholly outside.
std::vector<SliceGeometry> planes(const CubeInfo& d)
{
    std::vector<SliceGeometry> out;
    const double W = d.width, H = d.height, D = d.depth;
    const Vec3 c{W / 2, H / 2, D / 2};
    for (const Vec3 n : {Vec3{1, 0, 1}, Vec3{0.3, -0.2, 1}, Vec3{1, 1, 2}, Vec3{-0.7, 0.4, 0.1}, Vec3{0, 1, 0.01}})
        out.push_back(resolvePlane(PlaneSpec::pointNormal(c, n), d, 97, 61));
    PlaneSpec big = PlaneSpec::pointNormal({W / 3, H / 3, D / 3}, {0.2, 0.5, -1});
    big.extentW = 2 * W + 9;
    big.extentH = 2 * H + 7;
    out.push_back(resolvePlane(big, d, 131, 89));
    // Pixel centres on the faces: origin + (i + 0.5) du + (j + 0.5) dv lands exactly on them.
    const Vec3 du{0.7, 0, 0}, dv{0, 0.55, 0};
    for (double z : {-0.5, -0.4999, 0.0, D - 1, D - 0.5, D - 0.5001})
        out.push_back(lattice(Vec3{-1.35, -1.275, z}, du, dv, int((W + 2) / 0.7), int((H + 2) / 0.55)));
    for (double x : {-0.5, W - 0.5, W - 1.0})
        out.push_back(lattice(Vec3{x, -1.25, -1.25}, Vec3{0, 0.5, 0}, Vec3{0, 0, 0.5}, int(2 * H + 4), int(2 * D + 4)));
    for (double y : {-0.5, H - 0.5})
        out.push_back(lattice(Vec3{-1.25, y, -1.25}, Vec3{0.5, 0, 0}, Vec3{0, 0, 0.5}, int(2 * W + 4), int(2 * D + 4)));
    // Sample points on leaf boundaries and voxel centres (fractions exactly 0 and 0.5).
    out.push_back(lattice(Vec3{-0.75, -0.75, 3.5}, Vec3{0.5, 0.5, 0}, Vec3{0, 0.5, 0.25}, int(2 * W + 2), int(2 * H + 2)));
    // Wholly outside: every pixel 0.
    out.push_back(lattice(Vec3{W + 3, 0, 0}, Vec3{0.5, 0.25, 0}, Vec3{0, 0.25, 0.5}, 40, 30));
    return out;
}

/// An image that a slice into it must overwrite wholly: other channels, NaN at every value,
/// at least `values` of them (more than a slice needs, so that its storage is reused).
void spoil(Image& img, std::size_t values)
{
    img.width = 3;
    img.height = 1;
    img.channels = {"old"};
    img.data.assign(std::max(img.data.size(), values + 7), std::nanf(""));
}

/// sliceCube's slices and CubeSlicer's (its leaf index built at the first) against the
/// reference, each also into a reused image that held other values.
template <typename GridT>
void expectSlicesExact(const Cube& c, int comps, const std::string& name)
{
    const auto grid = openvdb::gridPtrCast<GridT>(findGrid(c, "value"));
    const CubeSlicer slicer(c);
    Image into; // kept across planes and modes, as a viewer's frame is
    int k = 0;
    for (const auto& g : planes(c.info)) {
        for (Interp mode : {Interp::Nearest, Interp::Linear, Interp::Cubic}) {
            SliceOptions o;
            o.interp = mode;
            const Image want = referenceSlice(*grid, c.info, g, mode, comps);
            const std::string what = name + ", plane " + std::to_string(k) + ", " + toString(mode);
            const Image fresh = sliceCube(c, g, o);
            expectSameBits(fresh, want, what);
            expectSameBits(slicer.slice(g, o), want, what + ", CubeSlicer");
            spoil(into, want.data.size());
            sliceCube(c, g, o, into);
            expectSameBits(into, want, what + ", into a reused image");
            EXPECT_EQ(into.width, fresh.width);
            EXPECT_EQ(into.height, fresh.height);
            EXPECT_EQ(into.channels, fresh.channels) << what;
            spoil(into, want.data.size());
            slicer.slice(g, o, into);
            expectSameBits(into, want, what + ", CubeSlicer into a reused image");
        }
        ++k;
    }
}

/// Sets an environment variable for one scope.
class ScopedEnv {
public:
    ScopedEnv(const char* name, const char* value) : mName(name)
    {
        if (const char* old = std::getenv(name)) mOld = old;
        setenv(name, value, 1);
    }
    ~ScopedEnv()
    {
        if (mOld.empty()) unsetenv(mName);
        else setenv(mName, mOld.c_str(), 1);
    }

private:
    const char* mName;
    std::string mOld;
};

template <typename GridT>
void expectSamplerExact(const Cube& c, unsigned seed)
{
    const auto grid = openvdb::gridPtrCast<GridT>(findGrid(c, "value"));
    const auto& d = c.info;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(-1.5, d.width + 0.5), uy(-1.5, d.height + 0.5), uz(-1.5, d.depth + 0.5);
    for (Interp mode : {Interp::Nearest, Interp::Linear, Interp::Cubic}) {
        FieldSampler s(c, "value", mode);
        Reference<GridT> ref(*grid, d);
        for (int n = 0; n < 3000; ++n) {
            const Vec3 p{ux(rng), uy(rng), uz(rng)};
            const auto got = s.at(p);
            for (int comp = 0; comp < s.components(); ++comp) {
                const float want = insideCube(p, d) ? component(ref.sample(p, mode), comp) : 0.0f;
                ASSERT_EQ(std::memcmp(&got[comp], &want, 4), 0)
                    << toString(mode) << " at " << p.x << "," << p.y << "," << p.z << ": " << got[comp]
                    << " against the reference's " << want;
            }
        }
    }
}

} // namespace

TEST(SliceExact, SparseFloatCubeOfOddSize)
{
    const Cube c = floatCube(37, 29, 19, 1);
    expectSlicesExact<openvdb::FloatGrid>(c, 1, "37x29x19 float");
    expectSamplerExact<openvdb::FloatGrid>(c, 2);
}

TEST(SliceExact, SparseVec3Cube)
{
    const Cube c = vec3Cube(34, 21, 17, 3);
    expectSlicesExact<openvdb::Vec3fGrid>(c, 3, "34x21x17 Vec3");
    expectSamplerExact<openvdb::Vec3fGrid>(c, 4);
}

TEST(SliceExact, NodeSizedTileAndLeafTilesOfManyValues)
{
    // 140 wide: the 128^3 tile ends inside the cube; more distinct tile values than a block has slots.
    const Cube c = floatCube(140, 12, 10, 5, true);
    expectSlicesExact<openvdb::FloatGrid>(c, 1, "140x12x10 float with a node tile");
    expectSamplerExact<openvdb::FloatGrid>(c, 6);
}

TEST(SliceExact, OneVoxelThickCubes)
{
    for (const auto& [w, h, d] : {std::array<int, 3>{23, 17, 1}, {1, 17, 11}, {9, 1, 1}, {1, 1, 1}}) {
        const Cube c = floatCube(w, h, d, unsigned(7 + w + h + d));
        const std::string name = std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(d);
        expectSlicesExact<openvdb::FloatGrid>(c, 1, name + " float");
        expectSamplerExact<openvdb::FloatGrid>(c, 8);
        const Cube v = vec3Cube(w, h, d, unsigned(9 + w));
        expectSlicesExact<openvdb::Vec3fGrid>(v, 3, name + " Vec3");
    }
}

TEST(SliceExact, Sse2PathsMatchTheReferenceToo)
{
    // CUBIST_SIMD=sse2: the paths a CPU without AVX2 takes (nearest's addresses one row at a
    // time); the tests above take the AVX2 ones where the CPU has them.
    const ScopedEnv env("CUBIST_SIMD", "sse2");
    expectSlicesExact<openvdb::FloatGrid>(floatCube(37, 29, 19, 21), 1, "37x29x19 float, sse2");
    expectSlicesExact<openvdb::Vec3fGrid>(vec3Cube(34, 21, 17, 23), 3, "34x21x17 Vec3, sse2");
}

TEST(SliceExact, CubeSlicerSlicesExtraFieldsAndAlphaAsSliceCube)
{
    Cube c = vec3Cube(30, 22, 18, 31);
    const Cube f = floatCube(30, 22, 18, 33);
    auto other = openvdb::gridPtrCast<openvdb::FloatGrid>(findGrid(f, "value"))->deepCopy();
    other->setName("other");
    setGrid(c, other);
    const CubeSlicer slicer(c);
    for (const auto& g : planes(c.info))
        for (Interp mode : {Interp::Nearest, Interp::Linear, Interp::Cubic}) {
            SliceOptions o;
            o.interp = mode;
            o.field = "value";
            o.extra = {"other"};
            o.alpha = true;
            const Image want = sliceCube(c, g, o);
            expectSameBits(slicer.slice(g, o), want, std::string("extra and alpha, ") + toString(mode));
            Image into;
            spoil(into, want.data.size());
            slicer.slice(g, o, into);
            expectSameBits(into, want, std::string("extra and alpha into a reused image, ") + toString(mode));
            EXPECT_EQ(into.channels, want.channels);
            spoil(into, want.data.size());
            sliceCube(c, g, o, into);
            expectSameBits(into, want, std::string("sliceCube, extra and alpha into a reused image, ") + toString(mode));
        }
}

TEST(SliceExact, CubeSlicerFromManyThreadsAtOnce)
{
    // The first slices race to build the index (inside TBB tasks, as a viewer's might).
    const Cube c = vec3Cube(41, 27, 23, 41);
    const CubeSlicer slicer(c);
    const auto ps = planes(c.info);
    std::vector<Image> got(16);
    tbb::parallel_for(0, 16, [&](int k) {
        SliceOptions o;
        o.interp = Interp(k % 3);
        got[std::size_t(k)] = slicer.slice(ps[std::size_t(k) % ps.size()], o);
    });
    for (int k = 0; k < 16; ++k) {
        SliceOptions o;
        o.interp = Interp(k % 3);
        expectSameBits(got[std::size_t(k)], sliceCube(c, ps[std::size_t(k) % ps.size()], o), "task " + std::to_string(k));
    }
}

TEST(SliceExact, PlaneWhollyOutsideIsZero)
{
    const Cube c = vec3Cube(16, 16, 16, 11);
    const auto g = lattice(Vec3{-40, -40, -40}, Vec3{0.5, 0, 0}, Vec3{0, 0.5, 0}, 20, 20);
    for (Interp mode : {Interp::Nearest, Interp::Linear, Interp::Cubic}) {
        SliceOptions o;
        o.interp = mode;
        const Image img = sliceCube(c, g, o);
        EXPECT_TRUE(std::all_of(img.data.begin(), img.data.end(), [](float v) { return v == 0.0f; })) << toString(mode);
    }
}
