#include <cubist/core/error.h>
#include <cubist/growth/field.h>
#include <cubist/volume/slice.h>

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

} // namespace cubist::growth
