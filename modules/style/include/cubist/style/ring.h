#pragma once
// Video frames for styles that texture from the video (shards, mosaics; paper section 4.3):
// a source of frames as linear RGB textures and a ring buffer that holds only the frames
// t - N .. t + N around the current time, so memory does not grow with the video's length.
#include <cubist/style/drawlist.h>

#include <deque>
#include <memory>
#include <string>
#include <utility>

namespace cubist::volume {
class Cube;
}

namespace cubist::style {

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
};

/// Frames of a cube already in memory (its default colour field; a scalar field is grey).
std::unique_ptr<FrameSource> cubeFrames(const volume::Cube&);
/// Frames of any input `cubist ingest` reads, never the whole video in memory: a video is
/// decoded frame by frame (volume::VideoReader; forwards, one decode a frame); a .vdb is
/// opened with delayed loading (each frame's leaves read when it is first asked for; reopened
/// after every 128 MB of frames so what it holds stays bounded); image and EXR sequences are
/// loaded eight frames at a time. Frames holding NaN or Inf are refused, naming the file.
/// Throws like volume::loadCube for unreadable input.
std::unique_ptr<FrameSource> fileFrames(const std::string& path, double scale = 1.0);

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
