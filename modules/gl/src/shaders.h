#pragma once
// The GLSL 4.30 programs of the OpenGL back end. Every test and every colour is computed as
// the CPU rasteriser computes it (modules/render/src/rasteriser.cpp), in the same precision
// (double where it uses double) and the same order of operations, with `precise` so that no
// multiply-add is fused; textures are sampled by texelFetch with draw/sample.h's bilinear
// rule, not by the texture units' filtering. Pixel (x, y) is counted from the top, as in the
// draw list: GL's window rows run upwards, so y = H - 1 - row.

namespace cubist::gl::detail {

inline const char* kCommon = R"(#version 430 core
uniform ivec2 uSize;
vec4 corner(int x, int y) { return vec4(float(x) / float(uSize.x) * 2.0 - 1.0, 1.0 - float(y) / float(uSize.y) * 2.0, 0.0, 1.0); }
)";

/// Fragment shaders: the pixel (x, y) counted from the top.
inline const char* kPixel = R"(
ivec2 pixel() { return ivec2(int(gl_FragCoord.x), uSize.y - 1 - int(gl_FragCoord.y)); }
)";

/// Texture pools (arrays of same-sized textures) on units 0..5, and draw/sample.h's bilinear
/// sample of layer `layer` of pool `unit` at texel coordinates p, clamped or wrapped.
inline const char* kSampling = R"(
uniform sampler2DArray uPool[6];
vec4 poolFetch(int unit, ivec3 p)
{
    if (unit == 0) return texelFetch(uPool[0], p, 0);
    if (unit == 1) return texelFetch(uPool[1], p, 0);
    if (unit == 2) return texelFetch(uPool[2], p, 0);
    if (unit == 3) return texelFetch(uPool[3], p, 0);
    if (unit == 4) return texelFetch(uPool[4], p, 0);
    return texelFetch(uPool[5], p, 0);
}
ivec2 poolSize(int unit)
{
    if (unit == 0) return textureSize(uPool[0], 0).xy;
    if (unit == 1) return textureSize(uPool[1], 0).xy;
    if (unit == 2) return textureSize(uPool[2], 0).xy;
    if (unit == 3) return textureSize(uPool[3], 0).xy;
    if (unit == 4) return textureSize(uPool[4], 0).xy;
    return textureSize(uPool[5], 0).xy;
}
int wrapIndex(int v, int n)
{
    int m = v - int(floor(double(v) / double(n))) * n;
    if (m < 0) m += n;
    if (m >= n) m -= n;
    return m;
}
vec4 bilinear(int unit, int layer, dvec2 p, bool wrap)
{
    ivec2 n = poolSize(unit);
    double x = clamp(p.x - 0.5LF, -1e9LF, 1e9LF), y = clamp(p.y - 0.5LF, -1e9LF, 1e9LF);
    double fx = floor(x), fy = floor(y);
    int x0 = int(fx), y0 = int(fy), x1 = x0 + 1, y1 = y0 + 1;
    precise float ax = float(x - fx), ay = float(y - fy);
    if (wrap) {
        x0 = wrapIndex(x0, n.x); x1 = wrapIndex(x1, n.x);
        y0 = wrapIndex(y0, n.y); y1 = wrapIndex(y1, n.y);
    } else {
        x0 = clamp(x0, 0, n.x - 1); x1 = clamp(x1, 0, n.x - 1);
        y0 = clamp(y0, 0, n.y - 1); y1 = clamp(y1, 0, n.y - 1);
    }
    vec4 p00 = poolFetch(unit, ivec3(x0, y0, layer)), p10 = poolFetch(unit, ivec3(x1, y0, layer));
    vec4 p01 = poolFetch(unit, ivec3(x0, y1, layer)), p11 = poolFetch(unit, ivec3(x1, y1, layer));
    precise vec4 top = p00 + ax * (p10 - p00);
    precise vec4 bot = p01 + ax * (p11 - p01);
    precise vec4 r = top + ay * (bot - top);
    return r;
}
/// A modulation factor: 1 - strength + strength * m (m the first channel, wrapped).
float modulation(int unit, int layer, float strength, dvec2 p)
{
    float m = bilinear(unit, layer, p, true).r;
    precise float f = 1.0 - strength + strength * m;
    return f;
}
)";

/// Outputs: premultiplied colour (blended ONE, ONE_MINUS_SRC_ALPHA) and (id, 0, 0, w), blended
/// SRC_ALPHA, ONE_MINUS_SRC_ALPHA with w 0 or 1: the id is replaced exactly where w is 1.
inline const char* kOutputs = R"(
layout(location = 0) out vec4 oColour;
layout(location = 1) out vec4 oId;
void emit(vec3 c, float a, float id, bool withId)
{
    precise vec3 pc = c * a;
    oColour = vec4(pc, a);
    oId = vec4(id, 0.0, 0.0, withId && a >= 0.5 ? 1.0 : 0.0);
}
)";

// --- Polygons: one instance per polygon of a batch --------------------------------------------
// polyI (12 ints each): quad x0 y0 x1 y1, first plane, plane count, texture unit and layer,
// second texture's, modulation's (unit -1: none). polyD (12 doubles): texel, modTexel.
// polyF (8 floats): colour, opacity, mix, saturation, modulation strength, id.
inline const char* kPolygonVertex = R"(
layout(std430, binding = 0) readonly buffer PolyI { int polyI[]; };
uniform int uFirst;
flat out int vIndex;
void main()
{
    int i = uFirst + gl_InstanceID, b = i * 12;
    gl_Position = corner((gl_VertexID & 1) != 0 ? polyI[b + 2] : polyI[b], (gl_VertexID & 2) != 0 ? polyI[b + 3] : polyI[b + 1]);
    vIndex = i;
}
)";
inline const char* kPolygonFragment = R"(
layout(std430, binding = 0) readonly buffer PolyI { int polyI[]; };
layout(std430, binding = 1) readonly buffer PolyD { double polyD[]; };
layout(std430, binding = 2) readonly buffer PolyF { float polyF[]; };
layout(std430, binding = 3) readonly buffer Planes { double planes[]; };
flat in int vIndex;
void main()
{
    ivec2 p = pixel();
    double px = double(p.x) + 0.5LF, py = double(p.y) + 0.5LF;
    int bi = vIndex * 12, bd = vIndex * 12, bf = vIndex * 8;
    int first = polyI[bi + 4], count = polyI[bi + 5];
    for (int k = 0; k < count; ++k) {
        int o = (first + k) * 4;
        precise double s = planes[o] * px + planes[o + 1] * py + planes[o + 2];
        if (planes[o + 3] != 0.0LF ? !(s >= 0.0LF) : !(s > 0.0LF)) discard;
    }
    vec3 colour = vec3(polyF[bf], polyF[bf + 1], polyF[bf + 2]);
    float opacity = polyF[bf + 3], mixw = polyF[bf + 4], sat = polyF[bf + 5], strength = polyF[bf + 6];
    precise vec3 c;
    int tu = polyI[bi + 6];
    if (tu >= 0) {
        precise double u = polyD[bd] * px + polyD[bd + 1] * py + polyD[bd + 2];
        precise double v = polyD[bd + 3] * px + polyD[bd + 4] * py + polyD[bd + 5];
        c = bilinear(tu, polyI[bi + 7], dvec2(u, v), false).rgb;
        if (polyI[bi + 8] >= 0) {
            vec3 c2 = bilinear(polyI[bi + 8], polyI[bi + 9], dvec2(u, v), false).rgb;
            c = c + mixw * (c2 - c);
        }
        if (sat != 1.0) {
            precise double L = 0.2126LF * double(c.r) + 0.7152LF * double(c.g) + 0.0722LF * double(c.b);
            precise dvec3 s = dvec3(L) + double(sat) * (dvec3(c) - dvec3(L));
            c = vec3(s.r > 0.0LF ? float(s.r) : 0.0, s.g > 0.0LF ? float(s.g) : 0.0, s.b > 0.0LF ? float(s.b) : 0.0);
        }
        c = c * colour;
    } else {
        c = colour;
    }
    if (polyI[bi + 10] >= 0) {
        precise double mx = polyD[bd + 6] * px + polyD[bd + 7] * py + polyD[bd + 8];
        precise double my = polyD[bd + 9] * px + polyD[bd + 10] * py + polyD[bd + 11];
        c = c * modulation(polyI[bi + 10], polyI[bi + 11], strength, dvec2(mx, my));
    }
    emit(c, opacity, polyF[bf + 7], true);
}
)";

// --- Sprites: one instance per stroke; the rasteriser's per-row span and texel walk ----------
// spriteI (8 ints): quad x0 y0 x1 y1 (y0, y1 the rows the CPU scans), atlas origin of the
// level (its border texel), pad. spriteF (20 floats): cx cy i00 i01 i10 i11 r00 r10 su sv dU dV
// opacity strength r g b id pad pad.
inline const char* kSpriteVertex = R"(
layout(std430, binding = 0) readonly buffer SpriteI { int spriteI[]; };
flat out int vIndex;
void main()
{
    int i = gl_InstanceID, b = i * 8;
    gl_Position = corner((gl_VertexID & 1) != 0 ? spriteI[b + 2] : spriteI[b], (gl_VertexID & 2) != 0 ? spriteI[b + 3] : spriteI[b + 1]);
    vIndex = i;
}
)";
inline const char* kSpriteFragment = R"(
layout(std430, binding = 0) readonly buffer SpriteI { int spriteI[]; };
layout(std430, binding = 1) readonly buffer SpriteF { float spriteF[]; };
uniform sampler2D uAtlas;
flat in int vIndex;
float gLo, gHi;
void clipSpan(float k, float rk, float c0)
{
    if (k == 0.0) {
        if (c0 < -1.0 || c0 > 1.0) gHi = -1e30;
        return;
    }
    precise float e0 = (-1.0 - c0) * rk, e1 = (1.0 - c0) * rk;
    if (e0 > e1) { float t = e0; e0 = e1; e1 = t; }
    gLo = max(gLo, e0);
    gHi = min(gHi, e1);
}
void main()
{
    ivec2 p = pixel();
    int bi = vIndex * 8, b = vIndex * 20;
    if (p.y < spriteI[bi + 1] || p.y >= spriteI[bi + 3]) discard;
    float cx = spriteF[b], cy = spriteF[b + 1], i00 = spriteF[b + 2], i01 = spriteF[b + 3], i10 = spriteF[b + 4],
          i11 = spriteF[b + 5], r00 = spriteF[b + 6], r10 = spriteF[b + 7], su = spriteF[b + 8], sv = spriteF[b + 9],
          dU = spriteF[b + 10], dV = spriteF[b + 11];
    precise float dy = float(p.y) + 0.5 - cy;
    gLo = -1e30;
    gHi = 1e30;
    precise float c0 = i01 * dy, c1 = i11 * dy;
    clipSpan(i00, r00, c0);
    clipSpan(i10, r10, c1);
    if (!(gHi >= gLo)) discard;
    precise float xa = ceil(cx + gLo - 0.5), xb = floor(cx + gHi - 0.5) + 1.0;
    if (float(p.x) < xa || float(p.x) >= xb) discard;
    precise float Ub = (0.5 - cx) * dU + c0 * su + su + 0.5;
    precise float Vb = (0.5 - cx) * dV + c1 * sv + sv + 0.5;
    precise float U = max(0.0, Ub + float(p.x) * dU), V = max(0.0, Vb + float(p.x) * dV);
    int iu = int(U), iv = int(V);
    precise float wu = U - float(iu), wv = V - float(iv);
    ivec2 o = ivec2(spriteI[bi + 4] + iu, spriteI[bi + 5] + iv);
    vec2 p00 = texelFetch(uAtlas, o, 0).rg, p10 = texelFetch(uAtlas, o + ivec2(1, 0), 0).rg;
    vec2 p01 = texelFetch(uAtlas, o + ivec2(0, 1), 0).rg, p11 = texelFetch(uAtlas, o + ivec2(1, 1), 0).rg;
    precise float t0 = p00.r + wu * (p10.r - p00.r), t1 = p01.r + wu * (p11.r - p01.r);
    precise float m0 = p00.g + wu * (p10.g - p00.g), m1 = p01.g + wu * (p11.g - p01.g);
    float opacity = spriteF[b + 12], strength = spriteF[b + 13];
    precise float alpha = (t0 + wv * (t1 - t0)) * opacity;
    precise float f = (1.0 - strength + strength * (m0 + wv * (m1 - m0))) * alpha;
    precise vec3 c = vec3(spriteF[b + 14], spriteF[b + 15], spriteF[b + 16]) * f;
    oColour = vec4(c, alpha);
    oId = vec4(spriteF[b + 17], 0.0, 0.0, alpha >= 0.5 ? 1.0 : 0.0);
}
)";

// --- Voronoi cells: one instance per (cell, tile) pair, sorted by cell; the squared distance to
// the segment in double as the CPU's segDist2, into the depth buffer (LESS: on equal depth the
// lower index, drawn first, stays). cellD (8 doubles): ax ay dx dy invL2 midx midy pad;
// cellF (4 floats): r g b id; pairs (2 ints): cell, tile.
inline const char* kCellVertex = R"(
layout(std430, binding = 0) readonly buffer Pairs { int pairs[]; };
uniform int uTile, uTilesX;
flat out int vCell;
void main()
{
    int cell = pairs[gl_InstanceID * 2], tile = pairs[gl_InstanceID * 2 + 1];
    int tx = tile % uTilesX, ty = tile / uTilesX;
    int x0 = tx * uTile, y0 = ty * uTile, x1 = min(uSize.x, x0 + uTile), y1 = min(uSize.y, y0 + uTile);
    gl_Position = corner((gl_VertexID & 1) != 0 ? x1 : x0, (gl_VertexID & 2) != 0 ? y1 : y0);
    vCell = cell;
}
)";
inline const char* kCellFragment = R"(
layout(std430, binding = 1) readonly buffer CellD { double cellD[]; };
layout(std430, binding = 2) readonly buffer CellF { float cellF[]; };
uniform double uR2, uScale, uModScale;
uniform int uModUnit, uModLayer;
uniform float uStrength;
flat in int vCell;
void main()
{
    ivec2 p = pixel();
    double px = double(p.x) + 0.5LF, py = double(p.y) + 0.5LF;
    int b = vCell * 8;
    double ax = cellD[b], ay = cellD[b + 1], dx = cellD[b + 2], dy = cellD[b + 3];
    precise double u = clamp(((px - ax) * dx + (py - ay) * dy) * cellD[b + 4], 0.0LF, 1.0LF);
    precise double qx = ax + u * dx - px, qy = ay + u * dy - py;
    precise double d2 = qx * qx + qy * qy;
    if (d2 > uR2) discard;
    gl_FragDepth = float(1.0LF - uScale / (d2 + uScale));
    precise vec3 c = vec3(cellF[vCell * 4], cellF[vCell * 4 + 1], cellF[vCell * 4 + 2]);
    if (uModUnit >= 0) {
        ivec2 n = poolSize(uModUnit);
        precise double mx = (px - cellD[b + 5]) * uModScale + double(n.x) / 2.0LF;
        precise double my = (py - cellD[b + 6]) * uModScale + double(n.y) / 2.0LF;
        c = c * modulation(uModUnit, uModLayer, uStrength, dvec2(mx, my));
    }
    oColour = vec4(c, 1.0);
    oId = vec4(cellF[vCell * 4 + 3], 0.0, 0.0, 1.0);
}
)";

// --- Lines: one instance per line. lineI (4 ints): quad; lineD (8 doubles): x0 y0 dx dy len h;
// lineF (4 floats): r g b opacity. No id (the CPU writes none for lines).
inline const char* kLineVertex = R"(
layout(std430, binding = 0) readonly buffer LineI { int lineI[]; };
flat out int vIndex;
void main()
{
    int b = gl_InstanceID * 4;
    gl_Position = corner((gl_VertexID & 1) != 0 ? lineI[b + 2] : lineI[b], (gl_VertexID & 2) != 0 ? lineI[b + 3] : lineI[b + 1]);
    vIndex = gl_InstanceID;
}
)";
inline const char* kLineFragment = R"(
layout(std430, binding = 1) readonly buffer LineD { double lineD[]; };
layout(std430, binding = 2) readonly buffer LineF { float lineF[]; };
flat in int vIndex;
void main()
{
    ivec2 p = pixel();
    int b = vIndex * 8, f = vIndex * 4;
    double h = lineD[b + 5], len = lineD[b + 4], dx = lineD[b + 2], dy = lineD[b + 3];
    precise double px = double(p.x) + 0.5LF - lineD[b], py = double(p.y) + 0.5LF - lineD[b + 1];
    precise double along = px * dx + py * dy, across = -px * dy + py * dx;
    if (along < -h || along > len + h || across < -h || across >= h) discard;
    emit(vec3(lineF[f], lineF[f + 1], lineF[f + 2]), lineF[f + 3], 0.0, false);
}
)";

// --- Whole-frame layers: a quad over the frame --------------------------------------------------
inline const char* kFrameVertex = R"(
void main() { gl_Position = corner((gl_VertexID & 1) != 0 ? uSize.x : 0, (gl_VertexID & 2) != 0 ? uSize.y : 0); }
)";
/// An image layer: texel ((x + 0.5) w / W, (y + 0.5) h / H), clamped.
inline const char* kImageFragment = R"(
uniform int uUnit, uLayer;
uniform float uOpacity;
void main()
{
    ivec2 p = pixel();
    ivec2 n = poolSize(uUnit);
    precise double u = (double(p.x) + 0.5LF) * double(n.x) / double(uSize.x);
    precise double v = (double(p.y) + 0.5LF) * double(n.y) / double(uSize.y);
    emit(bilinear(uUnit, uLayer, dvec2(u, v), false).rgb, uOpacity, 0.0, true);
}
)";
/// A pixel layer: colour, opacity (or 1) and id (or 0) per pixel, row 0 at the top.
inline const char* kPixelFragment = R"(
uniform sampler2D uColour;
uniform sampler2D uOpacityTex;
uniform usampler2D uIdTex;
uniform bool uHasOpacity, uHasId;
void main()
{
    ivec2 p = pixel();
    vec3 c = texelFetch(uColour, p, 0).rgb;
    float a = uHasOpacity ? texelFetch(uOpacityTex, p, 0).r : 1.0;
    float id = uHasId ? float(texelFetch(uIdTex, p, 0).r) : 0.0;
    emit(c, a, id, true);
}
)";

} // namespace cubist::gl::detail
