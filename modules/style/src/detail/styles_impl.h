#pragma once
// The concrete styles, created by makeStyle (styles.cpp).
#include <cubist/style/styles.h>
#include <cubist/style/transfer.h>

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
/// The id that solid `so` (one of *s.solids) draws with: 1 + its index in the whole set
/// (Scene::solidIndex), or in s.solids.
inline std::uint32_t solidId(const Scene& s, const solids::Solid* so)
{
    const std::size_t k = std::size_t(so - s.solids->data());
    return (s.solidIndex ? (*s.solidIndex)[k] : std::uint32_t(k)) + 1;
}

/// The worm solids of a scene; throws ValueError naming the style when there are none.
std::vector<const solids::Solid*> wormsOf(const Scene&, const char* style);

/// data.colour's transfer function for a style that colours its solids by a track of that
/// name (voronoi's worms, tiles' kd-tree cells): null when data.colour.field is empty. Every
/// solid of `solids` must have the track (else ValueError naming the field, the solid and the
/// tracks it has); an unset range is the tracks' control points' range (as paint's).
std::unique_ptr<TransferFunction> trackColour(const StyleParams&, const std::vector<const solids::Solid*>& solids,
                                              const Scene&, const char* style);

/// data.colour's transfer function where the range must be given (shards: the pipeline fills
/// it in from the field): null when data.colour.field is empty; ValueError for an unset range.
std::unique_ptr<TransferFunction> givenColour(const StyleParams&, const char* style);

} // namespace cubist::style::detail
