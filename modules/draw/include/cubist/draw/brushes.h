#pragma once
// Brush opacity masks and modulation textures for paint strokes and cells (paper section 4.1),
// generated procedurally: the same pixels as data-samples/brushes/. Pure: no files (the
// pipeline reads image files into textures, pipeline/assets.h).
#include <cubist/draw/drawlist.h>

#include <string>
#include <vector>

namespace cubist::draw {

/// The built-in masks, 64 x 32 texels (s along the stroke, r across), named round, flat,
/// bristle and dry. Deterministic.
std::vector<TexturePtr> builtinBrushes();
/// "edges" (1 in the middle, darker towards the mask's rim) or "stipple" (dots), 64 x 64.
/// Throws ValueError for another name.
TexturePtr builtinTexture(const std::string& name);
/// True for the names builtinTexture knows.
inline bool isBuiltinTexture(const std::string& name) { return name == "edges" || name == "stipple"; }

} // namespace cubist::draw
