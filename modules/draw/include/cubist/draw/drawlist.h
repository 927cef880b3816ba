#pragma once
// What one output frame contains: a list of drawing primitives in linear light, produced by a
// style and drawn by a back end (the CPU rasteriser in cubist::render, later OpenGL). The list
// is the single description of a frame: nothing a back end draws comes from anywhere else.
//
// Coordinates are pixels, x right and y down, pixel (i, j) covering [i, i+1) x [j, j+1) with
// its sample at the centre (i + 0.5, j + 0.5). Colours are linear RGB, not premultiplied;
// back ends composite premultiplied "over" in list order.
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <variant>
#include <vector>

namespace cubist::draw {

using Rgb = std::array<float, 3>;

/// Rec. 709 luma-preserving saturation scale in linear light: L + s (c - L), clamped at 0.
inline Rgb saturate(const Rgb& c, double s)
{
    if (s == 1) return c;
    const double L = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    Rgb o;
    for (int k = 0; k < 3; ++k) {
        const double v = L + s * (c[k] - L);
        o[k] = float(v > 0 ? v : 0);
    }
    return o;
}

/// A texture: `channels` (1 or 3) floats per texel, row 0 at the top, linear light (masks in
/// [0, 1]). Sampled bilinearly with clamp-to-edge, texel (i, j) centred at (i + 0.5, j + 0.5).
struct Texture {
    int width = 0, height = 0, channels = 1;
    std::vector<float> data;
    std::string name;
};
using TexturePtr = std::shared_ptr<const Texture>;

/// A second texture that multiplies a primitive's colour: colour * (1 - strength + strength * m),
/// m the texture's first channel. Modulation textures repeat (wrap) outside their extent.
struct Modulation {
    int texture = -1; ///< index into DrawList::textures; -1: none
    float strength = 0;
};

/// A paint stroke: an opacity mask mapped onto the parallelogram centre +- u +- v (u along the
/// stroke, v across it; half-extents in pixels). Mask coordinate (s, r) in [0, 1]^2 maps to
/// centre + (2s - 1) u + (2r - 1) v; the modulation texture uses the same coordinates.
struct Sprite {
    float cx = 0, cy = 0;
    float ux = 1, uy = 0;
    float vx = 0, vy = 1;
    int mask = -1;        ///< index into DrawList::textures (1 channel); -1: a solid rectangle
    Modulation modulate;
    Rgb colour{0, 0, 0};
    float opacity = 1;
    std::uint32_t id = 0; ///< 1 + the solid's index; 0 is the background
};

/// a x + b y + c > 0 (or >= 0 when inclusive) for points inside.
struct HalfPlane {
    double a = 0, b = 0, c = 0;
    bool inclusive = false;
    bool contains(double x, double y) const
    {
        const double s = a * x + b * y + c;
        return inclusive ? s >= 0 : s > 0;
    }
};

/// A convex polygon, exactly the intersection of its half-planes (a pixel is covered when its
/// centre is inside all of them, so polygons that share an edge through one line with opposite
/// strictness cover every pixel once). `vertices` outline it (for bounds and for back ends that
/// triangulate). Filled with `colour`, or with `texture` (3 channels) sampled at
/// texel = M * (x, y, 1) where M is the 2x3 row-major `texel` matrix, times `colour`.
struct Polygon {
    std::vector<std::array<double, 2>> vertices;
    std::vector<HalfPlane> planes;
    Rgb colour{1, 1, 1};
    float opacity = 1;
    int texture = -1;
    std::array<double, 6> texel{1, 0, 0, 0, 1, 0};
    /// A second texture of the same size blended in: (1 - mix) texture + mix texture2 (the
    /// video between two frames, for fractional times); -1: none. Used only with `texture`.
    int texture2 = -1;
    float mix = 0;
    float saturation = 1; ///< applied to texture samples (see saturate)
    Modulation modulate;
    std::array<double, 6> modTexel{1, 0, 0, 0, 1, 0}; ///< texel of the modulation texture
    std::uint32_t id = 0;
};

/// A Voronoi site (paper section 4.2): the segment a..b (a point when a == b) and its colour.
/// A pixel takes the colour of the nearest site within the layer's radius.
struct Cell {
    float ax = 0, ay = 0, bx = 0, by = 0;
    Rgb colour{0, 0, 0};
    std::uint32_t id = 0;
};

/// A line of `width` pixels between two points, drawn with square caps of half that width.
struct Line {
    float x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    float width = 1;
    Rgb colour{0, 0, 0};
    float opacity = 1;
};

struct SpriteLayer {
    std::vector<Sprite> sprites;
};
struct PolygonLayer {
    std::vector<Polygon> polygons;
};
/// Cells are drawn as one opaque layer: every pixel within `radius` of a site takes the
/// nearest site's colour (ties: the lower index), the others stay as they were. The
/// modulation texture is anchored at each cell's midpoint (a + b) / 2 and scaled by `modScale` (texels per
/// pixel), so it moves with the cell.
struct CellLayer {
    std::vector<Cell> cells;
    double radius = 0; ///< the cone radius in pixels; <= 0: unbounded
    Modulation modulate;
    double modScale = 1;
};
struct LineLayer {
    std::vector<Line> lines;
};
/// A whole-frame image (3 channels), drawn with `opacity`, texel (x, y) at pixel (x, y).
struct ImageLayer {
    int texture = -1;
    float opacity = 1;
};
/// A layer a style computed pixel by pixel: what a cut shows where it is not a polygon or a
/// cell of the frame (a plane at an angle to time cuts shards, kd-cells and Voronoi regions
/// along curves). Pixel (x, y) at index y * width + x, row 0 at the top; its size is the
/// draw list's.
struct PixelLayer {
    std::vector<Rgb> colour;        ///< one per pixel
    std::vector<float> opacity;     ///< one per pixel; empty: every pixel opaque
    std::vector<std::uint32_t> id;  ///< one per pixel (0: nothing there); empty: no ids
};
using Layer = std::variant<ImageLayer, PolygonLayer, CellLayer, SpriteLayer, LineLayer, PixelLayer>;

struct DrawList {
    int width = 0, height = 0;
    Rgb background{1, 1, 1};
    float backgroundAlpha = 1;
    std::vector<TexturePtr> textures;
    std::vector<Layer> layers; ///< drawn first to last
    /// Adds a texture (once: the same pointer gives the same index).
    int addTexture(const TexturePtr&);
    std::size_t primitiveCount() const;
};

} // namespace cubist::draw
