#pragma once
// Video frames for styles that texture from the video (shards, mosaics; paper section 4.3):
// a source of frames as linear RGB textures (implemented by pipeline/frame_sources.h) and a
// ring buffer that holds only the frames t - N .. t + N around the current time, so memory
// does not grow with the video's length.
#include <cubist/draw/drawlist.h>

#include <deque>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace cubist::style {

using draw::TexturePtr;

/// Frames 0 .. frameCount() - 1 of a video as 3-channel linear textures.
class FrameSource {
public:
    virtual ~FrameSource() = default;
    virtual int width() const = 0;
    virtual int height() const = 0;
    virtual int frameCount() const = 0;
    virtual std::string name() const = 0;
    /// Frame t (0 <= t < frameCount()). Throws ValueError for t out of range.
    virtual TexturePtr read(int t) = 0;
    /// The texels x0 <= x < x1, y0 <= y < y1 of frame t, exactly what read(t) holds there:
    /// 3 channels interleaved, row by row, into `out` (resized to (x1 - x0) (y1 - y0) 3). For
    /// cuts by planes that need a thin part of many frames. The default reads the whole frame;
    /// sources that can read less override it. Throws ValueError for t out of range or a box
    /// that is empty or not inside the frame.
    virtual void readRegion(int t, int x0, int y0, int x1, int y1, std::vector<float>& out);
};

/// The frames t - N .. t + N (clipped to the video) around a centre. centre(c) drops frames
/// that leave the window before at() loads new ones, so at most 2N + 1 frames are held.
class FrameRing {
public:
    /// Throws ValueError when 2N + 1 frames exceed the source's frame count or N < 0.
    FrameRing(FrameSource&, int N);
    int radius() const { return mN; }
    FrameSource& source() { return mSource; }
    void centre(int c);
    int centreFrame() const { return mCentre; }
    /// Frame t clamped into the window around the centre and into the video.
    TexturePtr at(int t);
    int held() const { return int(mFrames.size()); }
    int peakHeld() const { return mPeak; }
    std::int64_t loads() const { return mLoads; }

private:
    FrameSource& mSource;
    int mN;
    int mCentre = 0;
    std::deque<std::pair<int, TexturePtr>> mFrames;
    int mPeak = 0;
    std::int64_t mLoads = 0;
};

} // namespace cubist::style
