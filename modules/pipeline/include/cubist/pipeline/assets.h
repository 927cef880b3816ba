#pragma once
// Textures read from image files for styles: brush masks (paint.atlas) and modulation images
// (paint/voronoi/shards.texture naming a file). Values are coverage, not sRGB colour.
#include <cubist/draw/drawlist.h>
#include <cubist/style/params.h>

#include <map>
#include <string>

namespace cubist::pipeline {

/// A 1-channel texture from an image file (8/16-bit: code / max code; a colour image's mean
/// of its channels). Throws IoError naming the file when it is missing or not an image.
draw::TexturePtr loadMask(const std::string& path);
/// builtinTexture for "edges"/"stipple", loadMask otherwise; null for "none".
draw::TexturePtr textureByName(const std::string& nameOrFile);
/// Every image file the chosen style's parameters name (paint.atlas masks, its texture file),
/// loaded: what style::Scene::textures holds.
std::map<std::string, draw::TexturePtr> loadStyleTextures(const style::StyleParams&);

} // namespace cubist::pipeline
