#include "detail/grid_builder.h"

#include <cubist/core/memory.h>
#include <cubist/core/text.h>

#include <cmath>
#include <limits>
#include <openvdb/tools/Prune.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace cubist::volume::detail {

SlabBuilder::SlabBuilder(int width, int height, int comps, std::string name, std::string path, int zStart)
    : mW(width), mH(height), mC(comps), mZStart(zStart), mName(std::move(name)), mPath(std::move(path))
{
    if (comps != 1 && comps != 3) throw ValueError(printable(mPath) + ": fields take 1 or 3 components");
    if (width < 1 || height < 1) throw ValueError(printable(mPath) + ": frames of " + std::to_string(width) + "x" +
                                                  std::to_string(height) + " have no voxels");
    // eight frames are held while a slab of leaves is built
    checkMemory(double(width) * height * comps * 8 * sizeof(float),
                printable(mPath) + ": eight " + std::to_string(width) + "x" + std::to_string(height) + " frames of '" +
                    printable(mName) + "'");
    mSlab.resize(std::size_t(width) * height * comps * 8);
    if (comps == 1) {
        mFloat = openvdb::FloatGrid::create(0.0f);
        mFloat->setName(mName);
    } else {
        mVec = openvdb::Vec3fGrid::create(openvdb::Vec3f(0.0f));
        mVec->setName(mName);
    }
}

void SlabBuilder::addSlice(const float* data)
{
    const std::size_t n = std::size_t(mW) * mH * mC;
    std::copy(data, data + n, mSlab.data() + n * mInSlab);
    ++mInSlab;
    ++mAdded;
    if (mInSlab == 8) flush();
}

namespace {
/// What one leaf column reports back from the parallel pass.
struct BlockResult {
    void* leaf = nullptr;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    long bad = -1; ///< index (z, y, x order) of the first non-finite value, or -1
};
} // namespace

void SlabBuilder::flush()
{
    if (mInSlab == 0) return;
    const int z0 = mZStart + mAdded - mInSlab;
    const int bx = (mW + 7) / 8, by = (mH + 7) / 8;
    const std::size_t sliceSize = std::size_t(mW) * mH * mC;
    using FLeaf = openvdb::FloatTree::LeafNodeType;
    using VLeaf = openvdb::Vec3fTree::LeafNodeType;
    std::vector<BlockResult> blocks(std::size_t(bx) * by);
    tbb::parallel_for(tbb::blocked_range<int>(0, bx * by, 4), [&](const tbb::blocked_range<int>& r) {
        for (int b = r.begin(); b != r.end(); ++b) {
            const int x0 = (b % bx) * 8, y0 = (b / bx) * 8;
            const openvdb::Coord origin(x0, y0, z0);
            BlockResult& res = blocks[b];
            FLeaf* fl = nullptr;
            VLeaf* vl = nullptr;
            for (int z = 0; z < mInSlab; ++z)
                for (int y = y0; y < std::min(y0 + 8, mH); ++y)
                    for (int x = x0; x < std::min(x0 + 8, mW); ++x) {
                        const float* v = mSlab.data() + z * sliceSize + (std::size_t(y) * mW + x) * mC;
                        bool zero = true;
                        for (int c = 0; c < mC; ++c) {
                            if (!std::isfinite(v[c])) {
                                const long at = (long(z) * mH + y) * mW + x;
                                if (res.bad < 0 || at < res.bad) res.bad = at;
                            }
                            res.lo = std::min<double>(res.lo, v[c]);
                            res.hi = std::max<double>(res.hi, v[c]);
                            zero = zero && v[c] == 0.0f;
                        }
                        if (zero) continue;
                        const auto off = FLeaf::coordToOffset(openvdb::Coord(x, y, z0 + z));
                        if (mC == 1) {
                            if (!fl) fl = new FLeaf(origin, 0.0f, false);
                            fl->buffer().setValue(off, v[0]);
                            fl->setActiveState(off, true);
                        } else {
                            if (!vl) vl = new VLeaf(origin, openvdb::Vec3f(0.0f), false);
                            vl->buffer().setValue(off, openvdb::Vec3f(v[0], v[1], v[2]));
                            vl->setActiveState(off, true);
                        }
                    }
            res.leaf = mC == 1 ? static_cast<void*>(fl) : static_cast<void*>(vl);
        }
    });
    // Reduce in block order (deterministic); report the first bad voxel in (z, y, x) order.
    long bad = -1;
    for (const auto& res : blocks) {
        if (res.bad >= 0 && (bad < 0 || res.bad < bad)) bad = res.bad;
        mMin = std::min(mMin, res.lo);
        mMax = std::max(mMax, res.hi);
    }
    if (bad >= 0) {
        for (auto& res : blocks) {
            if (mC == 1) delete static_cast<FLeaf*>(res.leaf);
            else delete static_cast<VLeaf*>(res.leaf);
        }
        const int x = int(bad % mW), y = int((bad / mW) % mH), z = int(bad / (long(mW) * mH));
        const float* v = mSlab.data() + z * sliceSize + (std::size_t(y) * mW + x) * mC;
        bool nan = false;
        for (int c = 0; c < mC; ++c) nan = nan || std::isnan(v[c]);
        throw ValueError(printable(mPath) + ": " + (nan ? "NaN" : "Inf") + " in field '" + mName + "' at voxel (" +
                         std::to_string(x) + ", " + std::to_string(y) + ", " + std::to_string(z0 + z) +
                         "); expected finite values");
    }
    for (auto& res : blocks) {
        if (!res.leaf) continue;
        if (mC == 1) mFloat->tree().addLeaf(static_cast<FLeaf*>(res.leaf));
        else mVec->tree().addLeaf(static_cast<VLeaf*>(res.leaf));
    }
    mInSlab = 0;
}

openvdb::GridBase::Ptr SlabBuilder::finish()
{
    flush();
    openvdb::GridBase::Ptr g;
    if (mFloat) {
        openvdb::tools::prune(mFloat->tree());
        g = mFloat;
    } else {
        openvdb::tools::prune(mVec->tree());
        g = mVec;
    }
    if (mAdded == 0) mMin = mMax = 0;
    g->insertMeta("value_min", openvdb::DoubleMetadata(mMin));
    g->insertMeta("value_max", openvdb::DoubleMetadata(mMax));
    return g;
}

namespace {
template <typename GridT>
openvdb::GridBase::Ptr shiftTyped(const GridT& src, const openvdb::Coord& off)
{
    auto dst = GridT::create(src.background());
    dst->setName(src.getName());
    for (auto it = src.beginMeta(); it != src.endMeta(); ++it)
        dst->insertMeta(it->first, *it->second);
    auto xf = src.transform().copy();
    xf->preTranslate(openvdb::Vec3d(off.x(), off.y(), off.z()));
    dst->setTransform(xf);
    auto acc = dst->getAccessor();
    for (auto it = src.cbeginValueOn(); it; ++it) {
        if (it.isVoxelValue()) {
            acc.setValue(it.getCoord() - off, *it);
        } else {
            openvdb::CoordBBox box;
            it.getBoundingBox(box);
            dst->tree().fill(openvdb::CoordBBox(box.min() - off, box.max() - off), *it, true);
        }
    }
    return dst;
}
} // namespace

openvdb::GridBase::Ptr shiftGrid(const openvdb::GridBase& grid, const openvdb::Coord& offset)
{
    if (auto f = dynamic_cast<const openvdb::FloatGrid*>(&grid)) return shiftTyped(*f, offset);
    if (auto v = dynamic_cast<const openvdb::Vec3fGrid*>(&grid)) return shiftTyped(*v, offset);
    throw ValueError("grid '" + grid.getName() + "' has type " + grid.valueType() +
                     ", expected float or vec3s");
}

} // namespace cubist::volume::detail
