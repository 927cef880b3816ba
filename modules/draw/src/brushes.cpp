#include <cubist/draw/brushes.h>
#include <cubist/draw/hash.h>

#include <cubist/core/error.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace cubist::draw {

namespace {

double smoothstep(double e0, double e1, double x)
{
    const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
    return t * t * (3 - 2 * t);
}

/// Smooth 1D value noise over rows: bristle streaks across the stroke.
double streak(double r, int cells, std::uint64_t seed)
{
    const double x = r * cells;
    const int i = int(std::floor(x));
    const double f = x - i, w = f * f * (3 - 2 * f);
    return (1 - w) * unit(seed * 1000 + i, 0) + w * unit(seed * 1000 + i + 1, 0);
}

TexturePtr make(int W, int H, const std::string& name, double (*f)(double, double))
{
    auto t = std::make_shared<Texture>();
    t->width = W;
    t->height = H;
    t->channels = 1;
    t->name = name;
    t->data.resize(std::size_t(W) * H);
    for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i) {
            const double u = 2 * (i + 0.5) / W - 1, v = 2 * (j + 0.5) / H - 1; // [-1, 1]
            t->data[std::size_t(j) * W + i] = float(std::clamp(f(u, v), 0.0, 1.0));
        }
    return t;
}

double roundBrush(double u, double v) { return 1 - smoothstep(0.75, 1.0, std::hypot(u, v)); }
double flatBrush(double u, double v)
{
    const double r = std::pow(std::pow(std::abs(u), 6) + std::pow(std::abs(v), 6), 1.0 / 6);
    return (1 - smoothstep(0.8, 1.0, r)) * (0.8 + 0.2 * streak((v + 1) / 2, 12, 3));
}
double bristleBrush(double u, double v)
{
    // tapers towards the tail (u = -1), streaked across
    const double half = 0.55 + 0.45 * smoothstep(-1.0, 0.2, u);
    const double r = std::hypot(u, v / half);
    return (1 - smoothstep(0.7, 1.0, r)) * (0.45 + 0.55 * streak((v + 1) / 2, 16, 5));
}
double dryBrush(double u, double v)
{
    const double r = std::hypot(u, v);
    const double s = streak((v + 1) / 2, 20, 9);
    const double gaps = smoothstep(0.25, 0.45, s + 0.3 * (u + 1) / 2); // dries out towards the head
    return (1 - smoothstep(0.7, 1.0, r)) * gaps;
}
double edgesTexture(double u, double v) { return 1 - 0.85 * std::pow(std::min(1.0, std::hypot(u, v)), 3); }
double stippleTexture(double u, double v)
{
    // dots on a jittered 8 x 8 lattice
    const double x = (u + 1) * 4, y = (v + 1) * 4;
    const int i = int(std::floor(x)), j = int(std::floor(y));
    const std::uint64_t k = std::uint64_t(j * 8 + i);
    const double cx = i + 0.25 + 0.5 * unit(k * 2 + 11, 0), cy = j + 0.25 + 0.5 * unit(k * 2 + 12, 0);
    const double d = std::hypot(x - cx, y - cy);
    return 1 - 0.7 * (1 - smoothstep(0.12, 0.22, d));
}

} // namespace

std::vector<TexturePtr> builtinBrushes()
{
    static const std::vector<TexturePtr> b = {make(64, 32, "round", roundBrush), make(64, 32, "flat", flatBrush),
                                              make(64, 32, "bristle", bristleBrush), make(64, 32, "dry", dryBrush)};
    return b;
}

TexturePtr builtinTexture(const std::string& name)
{
    static const TexturePtr edges = make(64, 64, "edges", edgesTexture);
    static const TexturePtr stipple = make(64, 64, "stipple", stippleTexture);
    if (name == "edges") return edges;
    if (name == "stipple") return stipple;
    throw ValueError("texture " + name + ": expected edges or stipple");
}

} // namespace cubist::draw
