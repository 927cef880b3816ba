#pragma once
// The CPU back end: draws a draw::DrawList into a float image, premultiplied "over" in linear
// light, in list order. Multithreaded over 64 x 64 pixel tiles (32 x 32 for Voronoi cell
// layers) (TBB); each pixel is composited by one thread in list order, so a frame is
// bit-identical at any thread count.
#include <cubist/core/image.h>
#include <cubist/draw/drawlist.h>

#include <cstdint>
#include <memory>

namespace cubist::render {

struct RasterOptions {
    bool idChannel = false; ///< add "id": the id of the topmost primitive covering the pixel
                            ///< with opacity >= 0.5 (0 for the background), exact up to 2^24
};

struct RasterStats {
    std::int64_t tests = 0;      ///< cell layers: pixel-to-site distance evaluations
    std::int64_t composites = 0; ///< sprite layers: pixels composited (each row's exact span)
};

/// Keeps per-tile bins between frames so that drawing a sequence allocates once.
class Rasteriser {
public:
    Rasteriser();
    ~Rasteriser();
    /// Channels R, G, B, A (+ id). Throws ValueError for a primitive that names a texture the
    /// list does not have.
    void draw(const draw::DrawList&, Image& out, const RasterOptions& = {}, RasterStats* = nullptr);
    Image draw(const draw::DrawList& d, const RasterOptions& o = {})
    {
        Image img;
        draw(d, img, o);
        return img;
    }

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// The exact nearest-site image of a cell layer by brute force (every pixel against every
/// cell, no index): the reference the tests and the radius trade table compare against.
/// Returns per pixel the index of the nearest cell within the radius, or -1.
std::vector<int> nearestCellsBruteForce(const draw::CellLayer&, int width, int height);

} // namespace cubist::render
