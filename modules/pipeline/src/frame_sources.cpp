// Frame sources read from cubes and files (pipeline/frame_sources.h).
#include <cubist/pipeline/frame_sources.h>

#include <cubist/core/error.h>
#include <cubist/volume/cube.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/io.h>

#include <algorithm>
#include <cmath>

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

private:
    const volume::Cube& mCube;
    std::string mField;
    std::vector<float> mBuf;
};

/// Loads chunks of kChunk frames through loadCube and keeps only the last chunk; a .vdb is
/// opened once with delayed loading instead (topology only, each leaf's voxels read when a
/// frame first needs them) and reopened after every kVdbBudget bytes of frames read, so that
/// what it holds stays bounded.
class FileSource final : public FrameSource {
public:
    static constexpr int kChunk = 8;
    static constexpr double kVdbBudget = 128e6;
    FileSource(std::string path, double scale) : mPath(std::move(path)), mScale(scale)
    {
        mVdb = volume::detectSource(mPath) == volume::SourceKind::Vdb && scale == 1.0;
        if (mVdb) {
            openVdb();
            mW = mChunk->info.width;
            mH = mChunk->info.height;
            mD = mChunk->info.depth;
            return;
        }
        // The first chunk tells the frame size and the source's frame count.
        volume::LoadOptions o;
        o.scale = mScale;
        o.frames.last = kChunk - 1;
        try {
            mChunk = std::make_unique<volume::Cube>(volume::loadCube(mPath, o));
        } catch (const ValueError&) { // fewer than kChunk frames
            o.frames.last = -1;
            mChunk = std::make_unique<volume::Cube>(volume::loadCube(mPath, o));
        }
        mChunkStart = 0;
        mW = mChunk->info.width;
        mH = mChunk->info.height;
        mD = std::max(mChunk->info.depth, mChunk->info.sourceFrames); // a sequence's file count
    }
    int width() const override { return mW; }
    int height() const override { return mH; }
    int frameCount() const override { return mD; }
    std::string name() const override { return mPath; }
    TexturePtr read(int t) override
    {
        if (t < 0 || t >= mD)
            throw ValueError(mPath + ": frame " + std::to_string(t) + " is outside 0.." + std::to_string(mD - 1));
        int local = t;
        if (mVdb) {
            const double frameBytes = double(mW) * mH * 12;
            if ((mRead += frameBytes) > kVdbBudget) { // drop the leaves read so far
                openVdb();
                mRead = frameBytes;
            }
        } else {
            const int c0 = t / kChunk * kChunk;
            if (!mChunk || c0 != mChunkStart) {
                volume::LoadOptions o;
                o.scale = mScale;
                o.frames.first = c0;
                o.frames.last = std::min(mD, c0 + kChunk) - 1;
                mChunk = std::make_unique<volume::Cube>(volume::loadCube(mPath, o));
                mChunkStart = c0;
            }
            local = t - c0;
        }
        const int comps = volume::readFrame(*mChunk, mChunk->defaultField(), local, mBuf);
        for (float v : mBuf)
            if (!std::isfinite(v))
                throw ValueError(mPath + ": frame " + std::to_string(t) + " holds NaN or Inf (expected finite colour)");
        return toTexture(mBuf, comps, mW, mH, mPath + " frame " + std::to_string(t));
    }

private:
    void openVdb()
    {
        mChunk.reset();
        volume::LoadOptions o;
        o.delayLoad = true;
        mChunk = std::make_unique<volume::Cube>(volume::loadCube(mPath, o));
    }
    std::string mPath;
    double mScale;
    bool mVdb = false;
    int mW = 0, mH = 0, mD = 0;
    std::unique_ptr<volume::Cube> mChunk;
    int mChunkStart = -1;
    double mRead = 0;
    std::vector<float> mBuf;
};

/// A video decoded frame by frame (forwards one decode each), never as a whole cube.
class VideoSource final : public FrameSource {
public:
    explicit VideoSource(const std::string& path) : mPath(path), mReader(path) {}
    int width() const override { return mReader.width(); }
    int height() const override { return mReader.height(); }
    int frameCount() const override { return mReader.frameCount(); }
    std::string name() const override { return mPath; }
    TexturePtr read(int t) override
    {
        mReader.read(t, mBuf);
        return toTexture(mBuf, 3, width(), height(), mPath + " frame " + std::to_string(t));
    }

private:
    std::string mPath;
    volume::VideoReader mReader;
    std::vector<float> mBuf;
};

} // namespace

std::unique_ptr<FrameSource> cubeFrames(const volume::Cube& c) { return std::make_unique<CubeSource>(c); }
std::unique_ptr<FrameSource> fileFrames(const std::string& path, double scale)
{
    if (scale == 1.0 && volume::detectSource(path) == volume::SourceKind::Video) return std::make_unique<VideoSource>(path);
    return std::make_unique<FileSource>(path, scale);
}

} // namespace cubist::pipeline
