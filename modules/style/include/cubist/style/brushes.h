#pragma once
// Brush opacity masks and modulation textures for paint strokes and cells (paper section 4.1):
// a few generated procedurally (the same pixels as data-samples/brushes/), or read from
// image files (grey or RGB; values are coverage, not sRGB-encoded colour).
#include <cubist/style/drawlist.h>

#include <string>
#include <vector>

namespace cubist::style {

/// The built-in masks, 64 x 32 texels (s along the stroke, r across), named round, flat,
/// bristle and dry. Deterministic.
std::vector<TexturePtr> builtinBrushes();
/// "edges" (1 in the middle, darker towards the mask's rim) or "stipple" (dots), 64 x 64.
/// Throws ValueError for another name.
TexturePtr builtinTexture(const std::string& name);
/// A 1-channel texture from an image file (8/16-bit: code / max code; a colour image's mean
/// of its channels). Throws IoError naming the file when it is missing or not an image.
TexturePtr loadMask(const std::string& path);
/// builtinTexture for "edges"/"stipple", loadMask otherwise; null for "none".
TexturePtr textureByName(const std::string& nameOrFile);

} // namespace cubist::style
