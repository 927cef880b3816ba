#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/growth/field.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/slice.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

namespace cubist::growth {
namespace {

class Constant : public VectorField {
public:
    Constant(Vec3 v, int W, int H, int D) : mV(v), mExt{W, H, D} {}
    Vec3 at(const Vec3&) override { return mV; }
    std::array<int, 3> extent() const override { return mExt; }

private:
    Vec3 mV;
    std::array<int, 3> mExt;
};

class Function : public VectorField {
public:
    Function(std::function<Vec3(const Vec3&)> f, int W, int H, int D) : mF(std::move(f)), mExt{W, H, D} {}
    Vec3 at(const Vec3& p) override { return mF(p); }
    std::array<int, 3> extent() const override { return mExt; }

private:
    std::function<Vec3(const Vec3&)> mF;
    std::array<int, 3> mExt;
};

class Grid : public VectorField {
public:
    Grid(const volume::Cube& c, const std::string& name)
        : mCube(c), mSampler(c, name, volume::Interp::Linear), mExt{c.info.width, c.info.height, c.info.depth}
    {
        if (c.fieldType(name) != volume::FieldType::Vec3)
            throw ValueError(c.info.source + ": field '" + name + "' is not a vec3 field; growth needs one");
    }
    Vec3 at(const Vec3& p) override
    {
        const auto v = mSampler.at(p);
        return {v[0], v[1], v[2]};
    }
    std::array<int, 3> extent() const override { return mExt; }
    const volume::Cube* cube() const override { return &mCube; }

private:
    const volume::Cube& mCube;
    volume::FieldSampler mSampler;
    std::array<int, 3> mExt;
};

class Projected : public VectorField {
public:
    Projected(const volume::Cube& c, const std::string& name, double speed)
        : mCube(c), mSampler(c, name, volume::Interp::Linear), mExt{c.info.width, c.info.height, c.info.depth},
          mA(c.info.axes[0]), mB(c.info.axes[1])
    {
        const auto what = [&] { return printable(c.info.source) + ": projected:" + printable(name); }; // library errors name no CLI flag
        if (c.fieldType(name) != volume::FieldType::Vec3)
            throw ValueError(what() + ": a float field (expected a vec3 field, a velocity say)");
        if (!(speed > 0 && speed <= 1e6)) {
            std::ostringstream s;
            s << speed;
            throw ValueError(what() + ": speed " + s.str() + " (expected more than 0 and at most 10^6 voxels a slice)");
        }
        const double sx = c.info.spacing.x, sy = c.info.spacing.y;
        if (!(sx > 0 && sy > 0 && std::isfinite(sx) && std::isfinite(sy)))
            throw ValueError(what() + ": the cube's spacing is not positive and finite");
        mSx = 1 / sx;
        mSy = 1 / sy;
        // The fastest in-plane motion over the grid's voxels, in voxels (the trilinear samples
        // lie in their convex hull, so none is faster).
        double peak = 0;
        std::vector<float> f;
        for (int t = 0; t < c.info.depth; ++t) {
            volume::readFrame(c, name, t, f);
            for (std::size_t i = 0; i + 2 < f.size(); i += 3) {
                const double u = f[i + std::size_t(mA)] * mSx, v = f[i + std::size_t(mB)] * mSy;
                if (!std::isfinite(f[i]) || !std::isfinite(f[i + 1]) || !std::isfinite(f[i + 2]))
                    throw ValueError(what() + ": a non-finite value in slice " + std::to_string(t) + " (expected finite vectors)");
                peak = std::max(peak, std::hypot(u, v));
            }
        }
        mK = peak > 0 ? speed / peak : 0;
    }
    Vec3 at(const Vec3& p) override
    {
        const auto v = mSampler.at(p);
        return {mK * v[std::size_t(mA)] * mSx, mK * v[std::size_t(mB)] * mSy, 1.0};
    }
    std::array<int, 3> extent() const override { return mExt; }
    const volume::Cube* cube() const override { return &mCube; }

private:
    const volume::Cube& mCube;
    volume::FieldSampler mSampler;
    std::array<int, 3> mExt;
    int mA, mB;
    double mSx = 1, mSy = 1, mK = 0;
};

class ShardFlow : public VectorField {
public:
    ShardFlow(std::vector<solids::CuttingSurface> lines, int W, int H, int D, double eps)
        : mLines(std::move(lines)), mExt{W, H, D}, mEps(eps)
    {
    }
    Vec3 at(const Vec3& p) override
    {
        if (p.z != mT || mShards.empty()) { // integrators ask for a few times per step
            mT = p.z;
            mShards = solids::shardsAt(mLines, mExt[0], mExt[1], p.z);
        }
        const auto v = solids::shardFlow(mLines, mShards, p.z, {p.x, p.y}, mEps);
        return {v[0], v[1], 1.0};
    }
    std::array<int, 3> extent() const override { return mExt; }

private:
    std::vector<solids::CuttingSurface> mLines;
    std::array<int, 3> mExt;
    double mEps;
    double mT = -1e300;
    std::vector<solids::ShardPolygon> mShards;
};

void checkExtent(int W, int H, int D)
{
    if (W < 1 || H < 1 || D < 1)
        throw ValueError("vector field of " + std::to_string(W) + "x" + std::to_string(H) + "x" +
                         std::to_string(D) + ": every size must be at least 1");
}

} // namespace

std::unique_ptr<VectorField> constantField(Vec3 v, int W, int H, int D)
{
    checkExtent(W, H, D);
    return std::make_unique<Constant>(v, W, H, D);
}

std::unique_ptr<VectorField> functionField(std::function<Vec3(const Vec3&)> f, int W, int H, int D)
{
    checkExtent(W, H, D);
    return std::make_unique<Function>(std::move(f), W, H, D);
}

std::unique_ptr<VectorField> shardFlowField(std::vector<solids::CuttingSurface> lines, int W, int H, int D, double eps)
{
    checkExtent(W, H, D);
    if (lines.empty()) throw ValueError("shard flow: no cutting lines");
    if (!(eps > 0)) throw ValueError("shard flow: epsilon must be positive");
    return std::make_unique<ShardFlow>(std::move(lines), W, H, D, eps);
}

std::unique_ptr<VectorField> gridField(const volume::Cube& c, const std::string& name)
{
    return std::make_unique<Grid>(c, name);
}

std::unique_ptr<VectorField> projectedField(const volume::Cube& c, const std::string& name, double speed)
{
    return std::make_unique<Projected>(c, name, speed);
}

} // namespace cubist::growth
