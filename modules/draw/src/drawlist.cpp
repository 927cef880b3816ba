#include <cubist/draw/drawlist.h>

#include <type_traits>

namespace cubist::draw {

int DrawList::addTexture(const TexturePtr& t)
{
    for (std::size_t i = 0; i < textures.size(); ++i)
        if (textures[i] == t) return int(i);
    textures.push_back(t);
    return int(textures.size()) - 1;
}

std::size_t DrawList::primitiveCount() const
{
    std::size_t n = 0;
    for (const auto& l : layers)
        std::visit(
            [&](const auto& x) {
                using T = std::decay_t<decltype(x)>;
                if constexpr (std::is_same_v<T, SpriteLayer>) n += x.sprites.size();
                else if constexpr (std::is_same_v<T, PolygonLayer>) n += x.polygons.size();
                else if constexpr (std::is_same_v<T, CellLayer>) n += x.cells.size();
                else if constexpr (std::is_same_v<T, LineLayer>) n += x.lines.size();
                else if constexpr (std::is_same_v<T, PixelLayer>) n += x.colour.size();
                else n += 1;
            },
            l);
    return n;
}

} // namespace cubist::draw
