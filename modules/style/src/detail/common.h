#pragma once
// Shared by the styles: stable per-solid random numbers and the per-solid pose.
#include <cubist/core/error.h>
#include <cubist/draw/brushes.h>
#include <cubist/draw/drawlist.h>
#include <cubist/draw/hash.h>
#include <cubist/style/params.h>
#include <cubist/style/styles.h>

#include <cmath>
#include <cstdint>

namespace cubist::style::detail {

using namespace cubist::draw; // the primitives styles draw with

/// The texture a style parameter names: null for "none" (or empty), the built-in "edges" and
/// "stipple", else the image the pipeline loaded into the scene (a style opens no file).
inline TexturePtr sceneTexture(const Scene& s, const std::string& name, const char* key)
{
    if (name.empty() || name == "none") return nullptr;
    if (isBuiltinTexture(name)) return builtinTexture(name);
    const auto it = s.textures.find(name);
    if (it == s.textures.end() || !it->second)
        throw ValueError(std::string(key) + " \"" + name + "\": the image was not loaded into the scene (expected "
                         "pipeline::loadStyleTextures to load every file a style names)");
    return it->second;
}

using draw::unit; // stable per-solid random numbers, shared with the built-in brushes
/// Uniform in [-1, 1).
inline double sym(std::uint64_t id, std::uint64_t salt) { return 2 * unit(id, salt) - 1; }

/// A solid's move: p' = centre + scale * R(angle) (p - centre) + translate, and a time shift.
struct Pose {
    double dt = 0;
    double angle = 0; ///< radians
    double cosA = 1, sinA = 0, scale = 1;
    double cx = 0, cy = 0, tx = 0, ty = 0;
    bool identity = true;
    void apply(double x, double y, double& ox, double& oy) const
    {
        const double dx = x - cx, dy = y - cy;
        ox = cx + scale * (cosA * dx - sinA * dy) + tx;
        oy = cy + scale * (sinA * dx + cosA * dy) + ty;
    }
    /// Applies the linear part only (for velocities and axes).
    void applyVector(double x, double y, double& ox, double& oy) const
    {
        ox = scale * (cosA * x - sinA * y);
        oy = scale * (sinA * x + cosA * y);
    }
    /// The inverse map: pixel of the output to the solid's own frame.
    void invert(double x, double y, double& ox, double& oy) const
    {
        const double dx = (x - tx - cx) / scale, dy = (y - ty - cy) / scale;
        ox = cx + cosA * dx + sinA * dy;
        oy = cy - sinA * dx + cosA * dy;
    }
};

inline Pose poseOf(const TransformParams& p, std::uint64_t id, int W, int H)
{
    Pose o;
    o.cx = W / 2.0;
    o.cy = H / 2.0;
    if (p.identity()) return o;
    const std::uint64_t s = p.seed * 16;
    o.identity = false;
    o.dt = p.timeShift + p.jitterTime * sym(id, s + 1);
    o.angle = (p.rotate + p.jitterRotate * sym(id, s + 2)) * M_PI / 180;
    o.cosA = std::cos(o.angle);
    o.sinA = std::sin(o.angle);
    o.scale = p.scale * (1 + p.jitterScale * sym(id, s + 3));
    o.tx = p.translate[0] + p.jitterOffset * sym(id, s + 4);
    o.ty = p.translate[1] + p.jitterOffset * sym(id, s + 5);
    return o;
}

/// Moves a polygon (vertices, half-planes, texture maps) by a pose.
inline void transform(Polygon& poly, const Pose& P)
{
    if (P.identity) return;
    for (auto& v : poly.vertices) P.apply(v[0], v[1], v[0], v[1]);
    // a point p' of the output came from q = inv(p'): substitute q = A p' + b
    double b0, b1, a00, a01, a10, a11;
    P.invert(0, 0, b0, b1);
    P.invert(1, 0, a00, a10);
    P.invert(0, 1, a01, a11);
    a00 -= b0;
    a10 -= b1;
    a01 -= b0;
    a11 -= b1;
    for (auto& h : poly.planes) {
        const double a = h.a * a00 + h.b * a10, b = h.a * a01 + h.b * a11, c = h.a * b0 + h.b * b1 + h.c;
        h.a = a;
        h.b = b;
        h.c = c;
    }
    for (auto* m : {&poly.texel, &poly.modTexel}) {
        auto& M = *m;
        const std::array<double, 6> o = M;
        M[0] = o[0] * a00 + o[1] * a10;
        M[1] = o[0] * a01 + o[1] * a11;
        M[2] = o[0] * b0 + o[1] * b1 + o[2];
        M[3] = o[3] * a00 + o[4] * a10;
        M[4] = o[3] * a01 + o[4] * a11;
        M[5] = o[3] * b0 + o[4] * b1 + o[5];
    }
}

} // namespace cubist::style::detail
