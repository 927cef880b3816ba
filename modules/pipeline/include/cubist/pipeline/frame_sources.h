#pragma once
// Frame sources (style::FrameSource) from cubes and files, for the styles that texture from
// the video: never the whole video in memory unless it already is.
#include <cubist/style/ring.h>

#include <memory>
#include <string>

namespace cubist::volume {
class Cube;
}

namespace cubist::pipeline {

using style::FrameSource;

/// Frames of a cube already in memory (its default colour field; a scalar field is grey);
/// readRegion copies only the box.
std::unique_ptr<FrameSource> cubeFrames(const volume::Cube&);
/// Frames of any input `cubist ingest` reads, never the whole video in memory: a video is
/// decoded frame by frame (volume::VideoReader; forwards, one decode a frame); a .vdb is
/// opened with delayed loading (each frame's leaves read when it is first asked for; reopened
/// after every 128 MB of frames so what it holds stays bounded); image and EXR sequences are
/// loaded eight frames at a time. Frames holding NaN or Inf are refused, naming the file
/// (readRegion: a box holding them). readRegion reads only the voxels (a .vdb: the leaves)
/// under the box; from a video it decodes the whole frame.
/// Read forwards, they hold one frame (a sequence: one chunk). Once one is asked for again
/// after it was dropped (planes cutting the same frames again: a viewer's, a render's planes
/// in turn), the frames (chunks) read most recently are kept within `cacheBytes` (12 bytes
/// a pixel), so that they are decoded once.
/// Throws like volume::loadCube for unreadable input.
inline constexpr double kFrameCacheBytes = 256e6;
std::unique_ptr<FrameSource> fileFrames(const std::string& path, double scale = 1.0,
                                        double cacheBytes = kFrameCacheBytes);

} // namespace cubist::pipeline
