#include <cubist/render/rasteriser.h>

#include <cubist/core/error.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tbb/parallel_for.h>
#include <type_traits>

namespace cubist::render {

using namespace cubist::style;

namespace {

constexpr int kTile = 32;

/// Bilinear sample at continuous texel coordinates (texel (i, j) centred at (i + .5, j + .5)).
template <bool Wrap>
inline void sample(const Texture& t, double x, double y, float* out)
{
    x -= 0.5;
    y -= 0.5;
    const double fx = std::floor(x), fy = std::floor(y);
    const float ax = float(x - fx), ay = float(y - fy);
    int x0 = int(fx), y0 = int(fy), x1 = x0 + 1, y1 = y0 + 1;
    if constexpr (Wrap) {
        auto wrap = [](int v, int n) { v %= n; return v < 0 ? v + n : v; };
        x0 = wrap(x0, t.width);
        x1 = wrap(x1, t.width);
        y0 = wrap(y0, t.height);
        y1 = wrap(y1, t.height);
    } else {
        x0 = std::clamp(x0, 0, t.width - 1);
        x1 = std::clamp(x1, 0, t.width - 1);
        y0 = std::clamp(y0, 0, t.height - 1);
        y1 = std::clamp(y1, 0, t.height - 1);
    }
    const int c = t.channels;
    const float* p00 = &t.data[(std::size_t(y0) * t.width + x0) * c];
    const float* p10 = &t.data[(std::size_t(y0) * t.width + x1) * c];
    const float* p01 = &t.data[(std::size_t(y1) * t.width + x0) * c];
    const float* p11 = &t.data[(std::size_t(y1) * t.width + x1) * c];
    for (int k = 0; k < c; ++k) {
        const float top = p00[k] + ax * (p10[k] - p00[k]);
        const float bot = p01[k] + ax * (p11[k] - p01[k]);
        out[k] = top + ay * (bot - top);
    }
}

inline float modulation(const Texture* t, float strength, double x, double y)
{
    if (!t) return 1.0f;
    float m[3];
    sample<true>(*t, x, y, m);
    return 1 - strength + strength * m[0];
}

/// Squared distance from p to the segment a..b; the one function both the indexed and the
/// brute-force Voronoi use, so that they agree to the bit.
inline float segDist2(const Cell& c, float px, float py)
{
    const float dx = c.bx - c.ax, dy = c.by - c.ay;
    const float L2 = dx * dx + dy * dy;
    float u = 0;
    if (L2 > 0) u = std::clamp(((px - c.ax) * dx + (py - c.ay) * dy) / L2, 0.0f, 1.0f);
    const float qx = c.ax + u * dx - px, qy = c.ay + u * dy - py;
    return qx * qx + qy * qy;
}

/// Distance bounds from a rectangle to a segment, in double, with a margin for float rounding.
double rectSegLower(double x0, double y0, double x1, double y1, const Cell& c)
{
    // zero when the segment meets the rectangle; otherwise the least of the distances from the
    // segment's ends to the rectangle and from the rectangle's corners to the segment
    auto pointRect = [&](double px, double py) {
        const double dx = std::max({x0 - px, 0.0, px - x1}), dy = std::max({y0 - py, 0.0, py - y1});
        return std::sqrt(dx * dx + dy * dy);
    };
    auto pointSeg = [&](double px, double py) {
        const double dx = double(c.bx) - c.ax, dy = double(c.by) - c.ay, L2 = dx * dx + dy * dy;
        double u = L2 > 0 ? std::clamp(((px - c.ax) * dx + (py - c.ay) * dy) / L2, 0.0, 1.0) : 0.0;
        return std::hypot(c.ax + u * dx - px, c.ay + u * dy - py);
    };
    // does the segment cross the rectangle? (Liang-Barsky clip)
    {
        double t0 = 0, t1 = 1;
        const double dx = double(c.bx) - c.ax, dy = double(c.by) - c.ay;
        const double p[4] = {-dx, dx, -dy, dy}, q[4] = {c.ax - x0, x1 - c.ax, c.ay - y0, y1 - c.ay};
        bool hit = true;
        for (int i = 0; i < 4 && hit; ++i) {
            if (p[i] == 0) {
                if (q[i] < 0) hit = false;
            } else {
                const double r = q[i] / p[i];
                if (p[i] < 0) t0 = std::max(t0, r);
                else t1 = std::min(t1, r);
                if (t0 > t1) hit = false;
            }
        }
        if (hit) return 0;
    }
    const double d = std::min({pointRect(c.ax, c.ay), pointRect(c.bx, c.by), pointSeg(x0, y0), pointSeg(x1, y0),
                               pointSeg(x0, y1), pointSeg(x1, y1)});
    return std::max(0.0, d * (1 - 1e-5) - 1e-3);
}
double rectSegUpper(double x0, double y0, double x1, double y1, const Cell& c)
{
    auto pointSeg = [&](double px, double py) {
        const double dx = double(c.bx) - c.ax, dy = double(c.by) - c.ay, L2 = dx * dx + dy * dy;
        double u = L2 > 0 ? std::clamp(((px - c.ax) * dx + (py - c.ay) * dy) / L2, 0.0, 1.0) : 0.0;
        return std::hypot(c.ax + u * dx - px, c.ay + u * dy - py);
    };
    // distance to a convex set is convex: its maximum over the rectangle is at a corner
    return std::max({pointSeg(x0, y0), pointSeg(x1, y0), pointSeg(x0, y1), pointSeg(x1, y1)}) * (1 + 1e-5) + 1e-3;
}

} // namespace

struct Rasteriser::Impl {
    int W = 0, H = 0, tilesX = 0, tilesY = 0;
    std::vector<float> rgba;         // premultiplied
    std::vector<std::uint32_t> ids;
    std::vector<std::vector<std::uint32_t>> bins;
    std::vector<std::vector<std::uint32_t>> gridBins; // cells by grid bin
    std::vector<std::int64_t> tileTests;

    template <class F>
    void forTiles(F&& f)
    {
        tbb::parallel_for(tbb::blocked_range<int>(0, tilesX * tilesY, 1), [&](const tbb::blocked_range<int>& r) {
            for (int i = r.begin(); i != r.end(); ++i) {
                const int tx = i % tilesX, ty = i / tilesX;
                f(i, tx * kTile, ty * kTile, std::min(W, (tx + 1) * kTile), std::min(H, (ty + 1) * kTile));
            }
        });
    }

    void clearBins()
    {
        bins.resize(std::size_t(tilesX) * tilesY);
        for (auto& b : bins) b.clear();
    }
    /// Adds item i to the tiles its pixel bounding box [x0, x1) x [y0, y1) meets.
    void bin(std::uint32_t i, double x0, double y0, double x1, double y1)
    {
        if (!(x1 > 0 && y1 > 0 && x0 < W && y0 < H)) return;
        const int a = std::max(0, int(std::floor(x0)) / kTile), b = std::min(tilesX - 1, int(std::ceil(x1)) / kTile);
        const int c = std::max(0, int(std::floor(y0)) / kTile), d = std::min(tilesY - 1, int(std::ceil(y1)) / kTile);
        for (int ty = c; ty <= d; ++ty)
            for (int tx = a; tx <= b; ++tx) bins[std::size_t(ty) * tilesX + tx].push_back(i);
    }

    inline void over(int x, int y, const float* c, float a, std::uint32_t id, bool withId)
    {
        float* d = &rgba[(std::size_t(y) * W + x) * 4];
        const float k = 1 - a;
        d[0] = c[0] * a + d[0] * k;
        d[1] = c[1] * a + d[1] * k;
        d[2] = c[2] * a + d[2] * k;
        d[3] = a + d[3] * k;
        if (withId && a >= 0.5f) ids[std::size_t(y) * W + x] = id;
    }

    const Texture* tex(const DrawList& d, int i, int channels, const char* what)
    {
        if (i < 0) return nullptr;
        if (i >= int(d.textures.size()) || !d.textures[i])
            throw ValueError(std::string(what) + " names texture " + std::to_string(i) + " but the draw list has " +
                             std::to_string(d.textures.size()));
        const Texture* t = d.textures[i].get();
        if (t->width <= 0 || t->height <= 0 || t->channels < channels ||
            t->data.size() < std::size_t(t->width) * t->height * t->channels)
            throw ValueError(std::string(what) + ": texture " + t->name + " is empty or has too few channels");
        return t;
    }

    void image(const DrawList& d, const ImageLayer& l, bool withId)
    {
        const Texture* t = tex(d, l.texture, 3, "image layer");
        if (!t) return;
        forTiles([&](int, int x0, int y0, int x1, int y1) {
            float c[3];
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    sample<false>(*t, (x + 0.5) * t->width / W, (y + 0.5) * t->height / H, c);
                    over(x, y, c, l.opacity, 0, withId);
                }
        });
    }

    void polygons(const DrawList& d, const PolygonLayer& l, bool withId)
    {
        clearBins();
        std::vector<const Texture*> texs(l.polygons.size()), mods(l.polygons.size());
        for (std::uint32_t i = 0; i < l.polygons.size(); ++i) {
            const auto& p = l.polygons[i];
            texs[i] = tex(d, p.texture, 3, "polygon");
            mods[i] = tex(d, p.modulate.texture, 1, "polygon modulation");
            if (p.vertices.empty()) continue;
            double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
            for (const auto& v : p.vertices) {
                x0 = std::min(x0, v[0]);
                y0 = std::min(y0, v[1]);
                x1 = std::max(x1, v[0]);
                y1 = std::max(y1, v[1]);
            }
            bin(i, x0 - 1, y0 - 1, x1 + 1, y1 + 1);
        }
        forTiles([&](int tile, int tx0, int ty0, int tx1, int ty1) {
            for (std::uint32_t i : bins[tile]) {
                const Polygon& p = l.polygons[i];
                double bx0 = 1e300, by0 = 1e300, bx1 = -1e300, by1 = -1e300;
                for (const auto& v : p.vertices) {
                    bx0 = std::min(bx0, v[0]);
                    by0 = std::min(by0, v[1]);
                    bx1 = std::max(bx1, v[0]);
                    by1 = std::max(by1, v[1]);
                }
                // pixel centres x + 0.5 in [bx0 - 1, bx1 + 1]: a margin for vertices rounded
                // differently from the half-planes, which decide
                const int xa = std::max(tx0, int(std::floor(bx0 - 1))), xb = std::min(tx1, int(std::ceil(bx1 + 1)));
                const int ya = std::max(ty0, int(std::floor(by0 - 1))), yb = std::min(ty1, int(std::ceil(by1 + 1)));
                const auto& M = p.texel;
                const auto& N = p.modTexel;
                const Texture* t = texs[i];
                const Texture* m = mods[i];
                float c[3];
                for (int y = ya; y < yb; ++y) {
                    const double py = y + 0.5;
                    // The row's span from the planes that are not nearly horizontal; pixels
                    // more than a pixel inside every such plane pass it for certain, so only
                    // the span's ends (and nearly horizontal planes) are tested exactly.
                    double lo = -1e300, hi = 1e300;
                    bool weak = false;
                    for (const auto& h : p.planes) {
                        if (std::abs(h.a) < 1e-3) {
                            weak = true;
                            continue;
                        }
                        const double edge = -(h.b * py + h.c) / h.a;
                        if (h.a > 0) lo = std::max(lo, edge);
                        else hi = std::min(hi, edge);
                    }
                    if (lo > hi + 2) continue;
                    const int xs = std::max(xa, int(std::floor(std::max(-1e9, lo) - 0.5)) - 1);
                    const int xe = std::min(xb, int(std::ceil(std::min(1e9, hi) - 0.5)) + 2);
                    const double innerLo = lo + 1, innerHi = hi - 1;
                    for (int x = xs; x < xe; ++x) {
                        const double px = x + 0.5;
                        const bool inner = px > innerLo && px < innerHi;
                        bool in = true;
                        if (!inner || weak)
                            for (const auto& h : p.planes) {
                                if (inner && std::abs(h.a) >= 1e-3) continue;
                                if (!h.contains(px, py)) {
                                    in = false;
                                    break;
                                }
                            }
                        if (!in) continue;
                        if (t) {
                            sample<false>(*t, M[0] * px + M[1] * py + M[2], M[3] * px + M[4] * py + M[5], c);
                            if (p.saturation != 1) {
                                const Rgb s = saturate({c[0], c[1], c[2]}, p.saturation);
                                c[0] = s[0];
                                c[1] = s[1];
                                c[2] = s[2];
                            }
                            for (int k = 0; k < 3; ++k) c[k] *= p.colour[k];
                        } else {
                            c[0] = p.colour[0];
                            c[1] = p.colour[1];
                            c[2] = p.colour[2];
                        }
                        if (m) {
                            const float f = modulation(m, p.modulate.strength, N[0] * px + N[1] * py + N[2],
                                                       N[3] * px + N[4] * py + N[5]);
                            for (float& v : c) v *= f;
                        }
                        over(x, y, c, p.opacity, p.id, withId);
                    }
                }
            }
        });
    }

    void sprites(const DrawList& d, const SpriteLayer& l, bool withId)
    {
        clearBins();
        // each texture checked once, then looked up by index
        std::vector<const Texture*> masks(d.textures.size(), nullptr);
        auto use = [&](int t, const char* what) {
            if (t < 0) return;
            if (t >= int(masks.size()) || !masks[t]) {
                const Texture* p = tex(d, t, 1, what); // throws for a bad index
                masks[t] = p;
            }
        };
        for (std::uint32_t i = 0; i < l.sprites.size(); ++i) {
            const Sprite& s = l.sprites[i];
            use(s.mask, "sprite mask");
            use(s.modulate.texture, "sprite modulation");
            const float ex = std::abs(s.ux) + std::abs(s.vx), ey = std::abs(s.uy) + std::abs(s.vy);
            bin(i, s.cx - ex, s.cy - ey, s.cx + ex, s.cy + ey);
        }
        forTiles([&](int tile, int tx0, int ty0, int tx1, int ty1) {
            for (std::uint32_t i : bins[tile]) {
                const Sprite& s = l.sprites[i];
                const float det = s.ux * s.vy - s.vx * s.uy;
                if (!(std::abs(det) > 1e-12f)) continue;
                // (p - c) = a u + b v  =>  [a b] = inverse([u v]) (p - c)
                const float i00 = s.vy / det, i01 = -s.vx / det, i10 = -s.uy / det, i11 = s.ux / det;
                const float ex = std::abs(s.ux) + std::abs(s.vx), ey = std::abs(s.uy) + std::abs(s.vy);
                const int xa = std::max(tx0, int(std::floor(s.cx - ex))), xb = std::min(tx1, int(std::ceil(s.cx + ex)));
                const int ya = std::max(ty0, int(std::floor(s.cy - ey))), yb = std::min(ty1, int(std::ceil(s.cy + ey)));
                const Texture* m = s.mask >= 0 ? masks[s.mask] : nullptr;
                const Texture* mod = s.modulate.texture >= 0 ? masks[s.modulate.texture] : nullptr;
                for (int y = ya; y < yb; ++y) {
                    const float dy = y + 0.5f - s.cy;
                    for (int x = xa; x < xb; ++x) {
                        const float dx = x + 0.5f - s.cx;
                        const float a = i00 * dx + i01 * dy, b = i10 * dx + i11 * dy;
                        if (a < -1 || a > 1 || b < -1 || b > 1) continue;
                        float cov = 1;
                        const double su = (a + 1) * 0.5, sv = (b + 1) * 0.5;
                        if (m) sample<false>(*m, su * m->width, sv * m->height, &cov);
                        const float alpha = cov * s.opacity;
                        if (alpha <= 0) continue;
                        float c[3] = {s.colour[0], s.colour[1], s.colour[2]};
                        if (mod) {
                            float mv;
                            sample<false>(*mod, su * mod->width, sv * mod->height, &mv);
                            const float f = 1 - s.modulate.strength + s.modulate.strength * mv;
                            for (float& v : c) v *= f;
                        }
                        over(x, y, c, alpha, s.id, withId);
                    }
                }
            }
        });
    }

    void lines(const LineLayer& l, bool withId)
    {
        clearBins();
        for (std::uint32_t i = 0; i < l.lines.size(); ++i) {
            const Line& s = l.lines[i];
            const float h = s.width / 2;
            bin(i, std::min(s.x0, s.x1) - h - 1, std::min(s.y0, s.y1) - h - 1, std::max(s.x0, s.x1) + h + 1,
                std::max(s.y0, s.y1) + h + 1);
        }
        forTiles([&](int tile, int tx0, int ty0, int tx1, int ty1) {
            for (std::uint32_t i : bins[tile]) {
                const Line& s = l.lines[i];
                const double h = s.width / 2.0;
                double dx = double(s.x1) - s.x0, dy = double(s.y1) - s.y0;
                const double len = std::hypot(dx, dy);
                if (len > 0) {
                    dx /= len;
                    dy /= len;
                } else {
                    dx = 1;
                    dy = 0;
                }
                const int xa = std::max(tx0, int(std::floor(std::min(s.x0, s.x1) - h - 1)));
                const int xb = std::min(tx1, int(std::ceil(std::max(s.x0, s.x1) + h + 1)));
                const int ya = std::max(ty0, int(std::floor(std::min(s.y0, s.y1) - h - 1)));
                const int yb = std::min(ty1, int(std::ceil(std::max(s.y0, s.y1) + h + 1)));
                for (int y = ya; y < yb; ++y)
                    for (int x = xa; x < xb; ++x) {
                        const double px = x + 0.5 - s.x0, py = y + 0.5 - s.y0;
                        const double along = px * dx + py * dy, across = -px * dy + py * dx;
                        if (along < -h || along > len + h || across < -h || across >= h) continue;
                        over(x, y, s.colour.data(), s.opacity, 0, false);
                    }
                (void)withId;
            }
        });
    }

    void cells(const DrawList& d, const CellLayer& l, bool withId, RasterStats* stats)
    {
        const auto& cs = l.cells;
        if (cs.empty()) return;
        const Texture* mod = tex(d, l.modulate.texture, 1, "cell modulation");
        const double R = l.radius > 0 ? l.radius : std::numeric_limits<double>::infinity();
        const float R2 = l.radius > 0 ? float(l.radius * l.radius) : std::numeric_limits<float>::infinity();
        // A grid of the cells' bounding boxes, one bin per tile, searched outwards per tile.
        gridBins.resize(std::size_t(tilesX) * tilesY);
        for (auto& b : gridBins) b.clear();
        for (std::uint32_t i = 0; i < cs.size(); ++i) {
            const Cell& c = cs[i];
            const double x0 = std::min(c.ax, c.bx), x1 = std::max(c.ax, c.bx), y0 = std::min(c.ay, c.by), y1 = std::max(c.ay, c.by);
            const int a = std::clamp(int(std::floor(x0 / kTile)), 0, tilesX - 1), b = std::clamp(int(std::floor(x1 / kTile)), 0, tilesX - 1);
            const int e = std::clamp(int(std::floor(y0 / kTile)), 0, tilesY - 1), f = std::clamp(int(std::floor(y1 / kTile)), 0, tilesY - 1);
            for (int ty = e; ty <= f; ++ty)
                for (int tx = a; tx <= b; ++tx) gridBins[std::size_t(ty) * tilesX + tx].push_back(i);
        }
        tileTests.assign(std::size_t(tilesX) * tilesY, 0);
        const double maxRing = std::max(tilesX, tilesY) + 1;
        forTiles([&](int tile, int x0, int y0, int x1, int y1) {
            const int tx = tile % tilesX, ty = tile / tilesX;
            // pixel centres of the tile
            const double rx0 = x0 + 0.5, ry0 = y0 + 0.5, rx1 = x1 - 0.5, ry1 = y1 - 0.5;
            std::vector<std::uint32_t> seen, cand;
            double bound = R; // no candidate farther than this can win any pixel of the tile
            for (int k = 0; k <= maxRing; ++k) {
                // every bin of ring k lies at least (k - 1) tiles away... a cell not yet seen has
                // all of its points in rings >= k, so at least (k - 1) * kTile from the tile
                if ((k - 1) * double(kTile) > bound) break;
                for (int by = ty - k; by <= ty + k; ++by) {
                    if (by < 0 || by >= tilesY) continue;
                    const bool edgeRow = by == ty - k || by == ty + k;
                    for (int bx = tx - k; bx <= tx + k; bx += (edgeRow ? 1 : 2 * k)) {
                        if (bx >= 0 && bx < tilesX)
                            for (std::uint32_t i : gridBins[std::size_t(by) * tilesX + bx]) {
                                seen.push_back(i);
                                bound = std::min(bound, rectSegUpper(rx0, ry0, rx1, ry1, cs[i]));
                            }
                        if (k == 0) break;
                    }
                }
            }
            std::sort(seen.begin(), seen.end());
            seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
            for (std::uint32_t i : seen)
                if (rectSegLower(rx0, ry0, rx1, ry1, cs[i]) <= bound) cand.push_back(i);
            std::int64_t tests = 0;
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    const float px = x + 0.5f, py = y + 0.5f;
                    float best = R2;
                    int bi = -1;
                    for (std::uint32_t i : cand) {
                        const float d2 = segDist2(cs[i], px, py);
                        if (d2 < best || (d2 == best && bi < 0 && d2 <= R2)) {
                            best = d2;
                            bi = int(i);
                        }
                    }
                    tests += std::int64_t(cand.size());
                    if (bi < 0) continue;
                    const Cell& c = cs[bi];
                    float col[3] = {c.colour[0], c.colour[1], c.colour[2]};
                    if (mod) {
                        const double mx = (px - 0.5 * (c.ax + c.bx)) * l.modScale + mod->width / 2.0;
                        const double my = (py - 0.5 * (c.ay + c.by)) * l.modScale + mod->height / 2.0;
                        const float f = modulation(mod, l.modulate.strength, mx, my);
                        for (float& v : col) v *= f;
                    }
                    over(x, y, col, 1.0f, c.id, withId);
                }
            tileTests[tile] = tests;
        });
        if (stats)
            for (auto t : tileTests) stats->tests += t;
    }
};

Rasteriser::Rasteriser() : mImpl(std::make_unique<Impl>()) {}
Rasteriser::~Rasteriser() = default;

void Rasteriser::draw(const DrawList& d, Image& out, const RasterOptions& o, RasterStats* stats)
{
    if (d.width <= 0 || d.height <= 0)
        throw ValueError("draw list of " + std::to_string(d.width) + "x" + std::to_string(d.height) + " pixels (expected a positive size)");
    Impl& m = *mImpl;
    m.W = d.width;
    m.H = d.height;
    m.tilesX = (m.W + kTile - 1) / kTile;
    m.tilesY = (m.H + kTile - 1) / kTile;
    const std::size_t n = std::size_t(m.W) * m.H;
    m.rgba.resize(n * 4);
    const float a = d.backgroundAlpha;
    for (std::size_t i = 0; i < n; ++i) {
        m.rgba[i * 4 + 0] = d.background[0] * a;
        m.rgba[i * 4 + 1] = d.background[1] * a;
        m.rgba[i * 4 + 2] = d.background[2] * a;
        m.rgba[i * 4 + 3] = a;
    }
    if (o.idChannel) m.ids.assign(n, 0);
    if (stats) *stats = {};
    for (const auto& layer : d.layers)
        std::visit(
            [&](const auto& l) {
                using T = std::decay_t<decltype(l)>;
                if constexpr (std::is_same_v<T, ImageLayer>) m.image(d, l, o.idChannel);
                else if constexpr (std::is_same_v<T, PolygonLayer>) m.polygons(d, l, o.idChannel);
                else if constexpr (std::is_same_v<T, CellLayer>) m.cells(d, l, o.idChannel, stats);
                else if constexpr (std::is_same_v<T, SpriteLayer>) m.sprites(d, l, o.idChannel);
                else m.lines(l, o.idChannel);
            },
            layer);
    std::vector<std::string> ch = {"R", "G", "B", "A"};
    if (o.idChannel) ch.push_back("id");
    if (out.width != m.W || out.height != m.H || out.channels != ch) out = Image(m.W, m.H, ch);
    const int nc = out.numChannels();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16384), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            for (int k = 0; k < 4; ++k) out.data[i * nc + k] = m.rgba[i * 4 + k];
            if (o.idChannel) out.data[i * nc + 4] = float(m.ids[i]);
        }
    });
}

std::vector<int> nearestCellsBruteForce(const CellLayer& l, int W, int H)
{
    std::vector<int> out(std::size_t(W) * H, -1);
    const float R2 = l.radius > 0 ? float(l.radius * l.radius) : std::numeric_limits<float>::infinity();
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            float best = R2;
            int bi = -1;
            for (std::size_t i = 0; i < l.cells.size(); ++i) {
                const float d2 = segDist2(l.cells[i], x + 0.5f, y + 0.5f);
                if (d2 < best || (d2 == best && bi < 0 && d2 <= R2)) {
                    best = d2;
                    bi = int(i);
                }
            }
            out[std::size_t(y) * W + x] = bi;
        }
    return out;
}

} // namespace cubist::render
