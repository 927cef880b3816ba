#pragma once
// A synthetic clip that looks enough like video for codecs and grids to behave as they do on
// footage: smooth gradients, two moving anti-aliased shapes and mild noise, no exact black.
// Deterministic: frame t is the same in every run and program.
#include <cubist/volume/cube.h>

#include <cstdint>
#include <string>
#include <vector>

namespace cubist::bench {

/// Frame t of a w x h clip as 8-bit sRGB codes, interleaved R,G,B, row 0 at the top.
void syntheticFrame(int w, int h, int t, std::vector<std::uint8_t>& rgb);

/// The same frame in linear light, decoded exactly as loadCube decodes a PNG of it.
void syntheticFrameLinear(int w, int h, int t, std::vector<float>& rgb);

/// Folder holding frames 0..n-1 as frame.NNNNN.png (8-bit RGB). Written (frames in parallel)
/// unless a complete set from an earlier program of the run is there. Returns the folder.
std::string ensurePngSequence(int w, int h, int n);

/// As ensurePngSequence, as frame.NNNNN.exr: half R,G,B in linear light, ZIP compression,
/// holding the PNG frames' decoded values.
std::string ensureExrSequence(int w, int h, int n);

/// Total size in bytes of the regular files in a folder.
std::int64_t folderBytes(const std::string& dir);

/// The colour cube of the clip built in memory, without files: the grid that loadCube of the
/// PNG sequence gives (a Vec3 "color" grid in linear light), info of a 24 fps video.
volume::Cube syntheticColorCube(int w, int h, int n);

} // namespace cubist::bench
