// Frame sources read from cubes and files (pipeline/frame_sources.h).
#include <cubist/pipeline/frame_sources.h>

#include <cubist/core/error.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>
#include <cubist/volume/vdb.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <list>
#include <set>
#include <utility>

namespace cubist::pipeline {

using draw::Texture;
using draw::TexturePtr;
using style::FrameSource;

namespace {

TexturePtr toTexture(const std::vector<float>& frame, int comps, int W, int H, std::string name)
{
    auto t = std::make_shared<Texture>();
    t->width = W;
    t->height = H;
    t->channels = 3;
    t->name = std::move(name);
    t->data.resize(std::size_t(W) * H * 3);
    const std::size_t n = std::size_t(W) * H;
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) t->data[i * 3 + c] = frame[i * comps + (comps == 3 ? c : 0)];
    return t;
}

void checkRegion(const FrameSource& s, int t, int x0, int y0, int x1, int y1)
{
    if (t < 0 || t >= s.frameCount())
        throw ValueError(s.name() + ": frame " + std::to_string(t) + " is outside 0.." + std::to_string(s.frameCount() - 1));
    if (!(0 <= x0 && x0 < x1 && x1 <= s.width() && 0 <= y0 && y0 < y1 && y1 <= s.height()))
        throw ValueError(s.name() + ": region [" + std::to_string(x0) + ", " + std::to_string(x1) + ") x [" +
                         std::to_string(y0) + ", " + std::to_string(y1) + ") of frame " + std::to_string(t) +
                         " (expected a non-empty box inside " + std::to_string(s.width()) + "x" +
                         std::to_string(s.height()) + ")");
}

/// readFrame's voxels of frame t inside the box, leaf by leaf (8 x 8 columns of a leaf at a
/// time, parallel over them), as 3 channels (a scalar field repeated, as toTexture does). A
/// leaf's values are read from its buffer, loaded once per leaf, not voxel by voxel through
/// getValue; where there is no leaf, its whole 8 x 8 x 8 block holds one value (a tile's or
/// the background).
template <typename GridT, int C>
void copyRegion(const GridT& grid, int t, int x0, int y0, int x1, int y1, float* out)
{
    using LeafT = typename GridT::TreeType::LeafNodeType;
    using ValueT = typename GridT::ValueType;
    const int w = x1 - x0, bx0 = x0 >> 3, by0 = y0 >> 3, nbx = ((x1 - 1) >> 3) - bx0 + 1,
              nby = ((y1 - 1) >> 3) - by0 + 1;
    tbb::parallel_for(tbb::blocked_range<int>(0, nbx * nby, 16), [&](const tbb::blocked_range<int>& r) {
        auto acc = grid.getConstAccessor();
        for (int b = r.begin(); b != r.end(); ++b) {
            const int X0 = (bx0 + b % nbx) * 8, Y0 = (by0 + b / nbx) * 8;
            const LeafT* leaf = acc.probeConstLeaf(openvdb::Coord(X0, Y0, t));
            const ValueT* values = nullptr;
            ValueT tile = openvdb::zeroVal<ValueT>(); // what getValue reads from an unallocated buffer
            if (leaf) {
                (void)leaf->getValue(0); // loads a delayed-loading leaf's values
                if (!leaf->buffer().empty()) values = leaf->buffer().data();
            } else {
                tile = acc.getValue(openvdb::Coord(X0, Y0, t));
            }
            const int ya = std::max(Y0, y0), yb = std::min(Y0 + 8, y1);
            for (int x = std::max(X0, x0); x < std::min(X0 + 8, x1); ++x) { // a leaf's values in memory order
                // voxel (x, y, t) of the leaf at offset coordToOffset: x, y and t's low 3 bits, x slowest
                const ValueT* column = values ? values + LeafT::coordToOffset(openvdb::Coord(x, ya, t)) : &tile;
                const std::size_t step = values ? std::size_t(1) << LeafT::LOG2DIM : 0;
                float* d = out + (std::size_t(ya - y0) * w + (x - x0)) * 3;
                for (int y = ya; y < yb; ++y, column += step, d += std::size_t(w) * 3) {
                    const ValueT& v = *column;
                    if constexpr (C == 1) {
                        d[0] = d[1] = d[2] = v;
                    } else {
                        d[0] = v[0];
                        d[1] = v[1];
                        d[2] = v[2];
                    }
                }
            }
        }
    });
}

void cubeRegion(const volume::Cube& cube, const std::string& field, int t, int x0, int y0, int x1, int y1,
                std::vector<float>& out)
{
    out.resize(std::size_t(x1 - x0) * (y1 - y0) * 3);
    if (cube.fieldType(field) == volume::FieldType::Vec3)
        copyRegion<openvdb::Vec3fGrid, 3>(*volume::vec3Grid(cube, field), t, x0, y0, x1, y1, out.data());
    else
        copyRegion<openvdb::FloatGrid, 1>(*volume::floatGrid(cube, field), t, x0, y0, x1, y1, out.data());
}

class CubeSource final : public FrameSource {
public:
    explicit CubeSource(const volume::Cube& c) : mCube(c), mField(c.defaultField()) {}
    int width() const override { return mCube.info.width; }
    int height() const override { return mCube.info.height; }
    int frameCount() const override { return mCube.info.depth; }
    std::string name() const override { return mCube.info.source; }
    TexturePtr read(int t) override
    {
        if (t < 0 || t >= frameCount())
            throw ValueError(name() + ": frame " + std::to_string(t) + " is outside 0.." + std::to_string(frameCount() - 1));
        const int comps = volume::readFrame(mCube, mField, t, mBuf);
        return toTexture(mBuf, comps, width(), height(), name() + " frame " + std::to_string(t));
    }
    void readRegion(int t, int x0, int y0, int x1, int y1, std::vector<float>& out) override
    {
        checkRegion(*this, t, x0, y0, x1, y1);
        cubeRegion(mCube, mField, t, x0, y0, x1, y1, out);
    }

private:
    const volume::Cube& mCube;
    std::string mField;
    std::vector<float> mBuf;
};

/// Loads chunks of kChunk frames through loadCube and holds the last one read; once a chunk
/// is asked for again after it was dropped (planes that cut the same frames again, as a
/// viewer's do), it keeps the chunks read most recently within `cacheBytes`, so that they
/// are decoded once. Reading forwards, as a render along time does, holds one. A .vdb is opened once with delayed loading instead
/// (topology only, each leaf's voxels read when a frame first needs them) and reopened after
/// every kVdbBudget bytes of frames read, so that what it holds stays bounded.
class FileSource final : public FrameSource {
public:
    static constexpr int kChunk = 8;
    static constexpr double kVdbBudget = 128e6;
    FileSource(std::string path, double scale, double cacheBytes)
        : mPath(std::move(path)), mScale(scale), mBudget(cacheBytes)
    {
        mVdb = volume::detectSource(mPath) == volume::SourceKind::Vdb && scale == 1.0;
        if (mVdb) {
            openVdb();
            mW = mVdbCube->info.width;
            mH = mVdbCube->info.height;
            mD = mVdbCube->info.depth;
            return;
        }
        // The first chunk tells the frame size and the source's frame count.
        volume::LoadOptions o;
        o.scale = mScale;
        o.frames.last = kChunk - 1;
        std::unique_ptr<volume::Cube> first;
        try {
            first = std::make_unique<volume::Cube>(volume::loadCube(mPath, o));
        } catch (const ValueError&) { // fewer than kChunk frames
            o.frames.last = -1;
            first = std::make_unique<volume::Cube>(volume::loadCube(mPath, o));
        }
        mW = first->info.width;
        mH = first->info.height;
        mD = std::max(first->info.depth, first->info.sourceFrames); // a sequence's file count
        keep(0, std::move(first));
    }
    int width() const override { return mW; }
    int height() const override { return mH; }
    int frameCount() const override { return mD; }
    std::string name() const override { return mPath; }
    TexturePtr read(int t) override
    {
        if (t < 0 || t >= mD)
            throw ValueError(mPath + ": frame " + std::to_string(t) + " is outside 0.." + std::to_string(mD - 1));
        const auto [cube, local] = select(t, double(mW) * mH * 12);
        const int comps = volume::readFrame(*cube, cube->defaultField(), local, mBuf);
        checkFinite(mBuf, t);
        return toTexture(mBuf, comps, mW, mH, mPath + " frame " + std::to_string(t));
    }
    /// Reads only the box (a .vdb: only the leaves under it); refuses NaN or Inf in the box.
    void readRegion(int t, int x0, int y0, int x1, int y1, std::vector<float>& out) override
    {
        checkRegion(*this, t, x0, y0, x1, y1);
        const auto [cube, local] = select(t, double(x1 - x0) * (y1 - y0) * 12);
        cubeRegion(*cube, cube->defaultField(), local, x0, y0, x1, y1, out);
        checkFinite(out, t);
    }

private:
    struct Chunk {
        int start;
        std::unique_ptr<volume::Cube> cube;
        double bytes;
    };
    /// The cube that holds frame t (a .vdb reopened once `bytes` more would pass the budget;
    /// else the chunk of t, loaded if it is not held) and t's index in it.
    std::pair<const volume::Cube*, int> select(int t, double bytes)
    {
        if (mVdb) {
            if ((mRead += bytes) > kVdbBudget) { // drop the leaves read so far
                openVdb();
                mRead = bytes;
            }
            return {mVdbCube.get(), t};
        }
        const int c0 = t / kChunk * kChunk;
        auto it = std::find_if(mChunks.begin(), mChunks.end(), [c0](const Chunk& c) { return c.start == c0; });
        if (it == mChunks.end()) {
            if (mSeen.count(c0)) mRetain = true; // read before: the frames are revisited (keep notes it)
            volume::LoadOptions o;
            o.scale = mScale;
            o.frames.first = c0;
            o.frames.last = std::min(mD, c0 + kChunk) - 1;
            keep(c0, std::make_unique<volume::Cube>(volume::loadCube(mPath, o)));
        } else if (it != mChunks.begin()) {
            mChunks.splice(mChunks.begin(), mChunks, it); // the most recent first
        }
        return {mChunks.front().cube.get(), t - c0};
    }
    /// Holds a loaded chunk as the most recent, then drops the least recent ones while those
    /// held pass the budget (0 until frames are revisited; never the one just loaded).
    void keep(int start, std::unique_ptr<volume::Cube> cube)
    {
        const double bytes = double(cube->info.width) * cube->info.height * cube->info.depth * 12;
        mSeen.insert(start);
        mChunks.push_front({start, std::move(cube), bytes});
        mHeld += bytes;
        while (mHeld > (mRetain ? mBudget : 0) && mChunks.size() > 1) {
            mHeld -= mChunks.back().bytes;
            mChunks.pop_back();
        }
    }
    void checkFinite(const std::vector<float>& v, int t) const
    {
        for (float x : v)
            if (!std::isfinite(x))
                throw ValueError(mPath + ": frame " + std::to_string(t) + " holds NaN or Inf (expected finite colour)");
    }
    void openVdb()
    {
        mVdbCube.reset();
        volume::LoadOptions o;
        o.delayLoad = true;
        mVdbCube = std::make_unique<volume::Cube>(volume::loadCube(mPath, o));
    }
    std::string mPath;
    double mScale, mBudget;
    bool mVdb = false;
    int mW = 0, mH = 0, mD = 0;
    std::unique_ptr<volume::Cube> mVdbCube;
    std::list<Chunk> mChunks; ///< the most recently read first
    std::set<int> mSeen;      ///< the chunks ever loaded
    bool mRetain = false;     ///< a chunk was loaded again: keep them within the budget
    double mHeld = 0, mRead = 0;
    std::vector<float> mBuf;
};

/// A video decoded frame by frame (forwards one decode each), never as a whole cube; once a
/// frame is asked for again, the frames read most recently are kept within `cacheBytes`.
class VideoSource final : public FrameSource {
public:
    VideoSource(const std::string& path, double cacheBytes) : mPath(path), mReader(path), mBudget(cacheBytes) {}
    int width() const override { return mReader.width(); }
    int height() const override { return mReader.height(); }
    int frameCount() const override { return mReader.frameCount(); }
    std::string name() const override { return mPath; }
    TexturePtr read(int t) override
    {
        auto it = std::find_if(mFrames.begin(), mFrames.end(), [t](const auto& f) { return f.first == t; });
        if (it != mFrames.end()) {
            mFrames.splice(mFrames.begin(), mFrames, it);
            return mFrames.front().second;
        }
        if (!mSeen.insert(t).second) mRetain = true;
        mReader.read(t, mBuf);
        TexturePtr tex = toTexture(mBuf, 3, width(), height(), mPath + " frame " + std::to_string(t));
        const double bytes = double(tex->data.size()) * sizeof(float);
        mFrames.emplace_front(t, tex);
        while (double(mFrames.size()) * bytes > (mRetain ? mBudget : 0) && mFrames.size() > 1) mFrames.pop_back();
        return tex;
    }

private:
    std::string mPath;
    volume::VideoReader mReader;
    double mBudget;
    std::list<std::pair<int, TexturePtr>> mFrames; ///< the most recently read first
    std::set<int> mSeen;                           ///< the frames ever decoded
    bool mRetain = false;                          ///< a frame was decoded again
    std::vector<float> mBuf;
};

} // namespace

std::unique_ptr<FrameSource> cubeFrames(const volume::Cube& c) { return std::make_unique<CubeSource>(c); }
std::unique_ptr<FrameSource> fileFrames(const std::string& path, double scale, double cacheBytes)
{
    if (!(cacheBytes >= 0))
        throw ValueError(path + ": frame cache of " + std::to_string(cacheBytes) + " bytes (expected 0 or more)");
    if (scale == 1.0 && volume::detectSource(path) == volume::SourceKind::Video)
        return std::make_unique<VideoSource>(path, cacheBytes);
    return std::make_unique<FileSource>(path, scale, cacheBytes);
}

} // namespace cubist::pipeline
