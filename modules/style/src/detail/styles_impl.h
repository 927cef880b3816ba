#pragma once
// The concrete styles, created by makeStyle (styles.cpp).
#include <cubist/style/styles.h>

#include <memory>

namespace cubist::style::detail {

std::unique_ptr<Style> makePaint(const StyleParams&, const Scene&);
std::unique_ptr<Style> makeVoronoi(const StyleParams&, const Scene&);
std::unique_ptr<Style> makeShards(const StyleParams&, const Scene&);
std::unique_ptr<Style> makeMosaic(const StyleParams&, const Scene&);
std::unique_ptr<Style> makeTiles(const StyleParams&, const Scene&);
std::unique_ptr<Style> makeSlice(const StyleParams&, const Scene&);

/// "PATH: " of the scene's solids file, or nothing.
std::string solidsPrefix(const Scene&);

/// The worm solids of a scene; throws ValueError naming the style when there are none.
std::vector<const solids::Solid*> wormsOf(const Scene&, const char* style);

} // namespace cubist::style::detail
