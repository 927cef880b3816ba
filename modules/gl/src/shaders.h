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

/// Texture pools (arrays of same-sized textures): one bound per role, texture (A), second
/// texture (B) and modulation (M), on units 0, 1, 2; and draw/sample.h's bilinear sample of
/// layer `layer` at texel coordinates p, clamped or wrapped.
inline const char* kSampling = R"(
uniform sampler2DArray uTexA, uTexB, uTexM;
int wrapIndex(int v, int n)
{
    int m = v - int(floor(double(v) / double(n))) * n;
    if (m < 0) m += n;
    if (m >= n) m -= n;
    return m;
}
vec4 bilinear(sampler2DArray t, int layer, dvec2 p, bool wrap)
{
    ivec2 n = textureSize(t, 0).xy;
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
    vec4 p00 = texelFetch(t, ivec3(x0, y0, layer), 0), p10 = texelFetch(t, ivec3(x1, y0, layer), 0);
    vec4 p01 = texelFetch(t, ivec3(x0, y1, layer), 0), p11 = texelFetch(t, ivec3(x1, y1, layer), 0);
    precise vec4 top = p00 + ax * (p10 - p00);
    precise vec4 bot = p01 + ax * (p11 - p01);
    precise vec4 r = top + ay * (bot - top);
    return r;
}
/// A modulation factor: 1 - strength + strength * m (m the first channel, wrapped).
float modulation(int layer, float strength, dvec2 p)
{
    float m = bilinear(uTexM, layer, p, true).r;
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

// Per-primitive constants travel as flat varyings from the vertex shader, which reads them from
// the storage buffers once per vertex (on llvmpipe a storage-buffer read per fragment costs
// several times the rest of the shader).

// --- Polygons: one instance per polygon of a batch --------------------------------------------
// polyI (12 ints each): quad x0 y0 x1 y1, first plane, plane count, texture (1: present) and
// its layer in uTexA's pool, second texture's (uTexB), modulation's (uTexM). polyD (12
// doubles): texel, modTexel. polyF (8 floats): colour, opacity, mix, saturation, modulation
// strength, id. planes (4 doubles): a b c inclusive. The first FLAT_PLANES (8) planes are flat
// varyings; a polygon with more reads the rest from the buffer.
inline const char* kPolygonVertex = R"(
#define FLAT_PLANES 8
layout(std430, binding = 0) readonly buffer PolyI { int polyI[]; };
layout(std430, binding = 1) readonly buffer PolyD { double polyD[]; };
layout(std430, binding = 2) readonly buffer PolyF { float polyF[]; };
layout(std430, binding = 3) readonly buffer Planes { double planes[]; };
uniform int uFirst;
flat out dvec4 vPlane[FLAT_PLANES];
flat out dvec3 vTexU, vTexV, vModU, vModV;
flat out vec4 vColour, vParams;
flat out ivec4 vTex, vMisc;
void main()
{
    int i = uFirst + gl_InstanceID, b = i * 12, bd = i * 12, bf = i * 8;
    gl_Position = corner((gl_VertexID & 1) != 0 ? polyI[b + 2] : polyI[b], (gl_VertexID & 2) != 0 ? polyI[b + 3] : polyI[b + 1]);
    int first = polyI[b + 4], count = polyI[b + 5];
    for (int k = 0; k < FLAT_PLANES; ++k) {
        int o = (first + k) * 4;
        vPlane[k] = k < count ? dvec4(planes[o], planes[o + 1], planes[o + 2], planes[o + 3]) : dvec4(0.0LF, 0.0LF, 1.0LF, 1.0LF);
    }
    vTexU = dvec3(polyD[bd], polyD[bd + 1], polyD[bd + 2]);
    vTexV = dvec3(polyD[bd + 3], polyD[bd + 4], polyD[bd + 5]);
    vModU = dvec3(polyD[bd + 6], polyD[bd + 7], polyD[bd + 8]);
    vModV = dvec3(polyD[bd + 9], polyD[bd + 10], polyD[bd + 11]);
    vColour = vec4(polyF[bf], polyF[bf + 1], polyF[bf + 2], polyF[bf + 3]);
    vParams = vec4(polyF[bf + 4], polyF[bf + 5], polyF[bf + 6], polyF[bf + 7]);
    vTex = ivec4(polyI[b + 6], polyI[b + 7], polyI[b + 8], polyI[b + 9]);
    vMisc = ivec4(polyI[b + 10], polyI[b + 11], first, count);
}
)";
inline const char* kPolygonFragment = R"(
#define FLAT_PLANES 8
layout(std430, binding = 3) readonly buffer Planes { double planes[]; };
flat in dvec4 vPlane[FLAT_PLANES];
flat in dvec3 vTexU, vTexV, vModU, vModV;
flat in vec4 vColour, vParams;
flat in ivec4 vTex, vMisc;
bool outside(dvec4 h, double px, double py)
{
    precise double s = h.x * px + h.y * py + h.z;
    return h.w != 0.0LF ? !(s >= 0.0LF) : !(s > 0.0LF);
}
void main()
{
    ivec2 p = pixel();
    double px = double(p.x) + 0.5LF, py = double(p.y) + 0.5LF;
    // constant indices (an indexed varying array is a gather on llvmpipe); planes past the
    // count are skipped, not tested
    int n = vMisc.w;
    if (n > 0 && outside(vPlane[0], px, py)) discard;
    if (n > 1 && outside(vPlane[1], px, py)) discard;
    if (n > 2 && outside(vPlane[2], px, py)) discard;
    if (n > 3 && outside(vPlane[3], px, py)) discard;
    if (n > 4 && outside(vPlane[4], px, py)) discard;
    if (n > 5 && outside(vPlane[5], px, py)) discard;
    if (n > 6 && outside(vPlane[6], px, py)) discard;
    if (n > 7 && outside(vPlane[7], px, py)) discard;
    for (int k = FLAT_PLANES; k < vMisc.w; ++k) {
        int o = (vMisc.z + k) * 4;
        if (outside(dvec4(planes[o], planes[o + 1], planes[o + 2], planes[o + 3]), px, py)) discard;
    }
    float mixw = vParams.x, sat = vParams.y, strength = vParams.z;
    precise vec3 c;
    if (vTex.x >= 0) {
        precise double u = vTexU.x * px + vTexU.y * py + vTexU.z;
        precise double v = vTexV.x * px + vTexV.y * py + vTexV.z;
        c = bilinear(uTexA, vTex.y, dvec2(u, v), false).rgb;
        if (vTex.z >= 0) {
            vec3 c2 = bilinear(uTexB, vTex.w, dvec2(u, v), false).rgb;
            c = c + mixw * (c2 - c);
        }
        if (sat != 1.0) {
            precise double L = 0.2126LF * double(c.r) + 0.7152LF * double(c.g) + 0.0722LF * double(c.b);
            precise dvec3 s = dvec3(L) + double(sat) * (dvec3(c) - dvec3(L));
            c = vec3(s.r > 0.0LF ? float(s.r) : 0.0, s.g > 0.0LF ? float(s.g) : 0.0, s.b > 0.0LF ? float(s.b) : 0.0);
        }
        c = c * vColour.rgb;
    } else {
        c = vColour.rgb;
    }
    if (vMisc.x >= 0) {
        precise double mx = vModU.x * px + vModU.y * py + vModU.z;
        precise double my = vModV.x * px + vModV.y * py + vModV.z;
        c = c * modulation(vMisc.y, strength, dvec2(mx, my));
    }
    emit(c, vColour.a, vParams.w, true);
}
)";

// --- Sprites: one instance per stroke; the rasteriser's per-row span and texel walk ----------
// The quad is the stroke's parallelogram centre +- u' +- v', u and v lengthened so that its
// sides lie a pixel outside the stroke's (the fragments the span test may accept, and a margin).
// spriteI (4 ints): the rows the CPU scans (y0, y1), atlas origin of the level (its border
// texel). spriteF (24 floats): cx cy i00 i01 i10 i11 r00 r10 su sv dU dV opacity strength
// r g b id u'x u'y v'x v'y pad pad.
inline const char* kSpriteVertex = R"(
layout(std430, binding = 0) readonly buffer SpriteI { int spriteI[]; };
layout(std430, binding = 1) readonly buffer SpriteF { float spriteF[]; };
flat out vec4 vA, vB, vC, vD, vE;
flat out ivec4 vI;
void main()
{
    int i = gl_InstanceID, b = i * 24, bi = i * 4;
    vec2 u = vec2(spriteF[b + 18], spriteF[b + 19]), v = vec2(spriteF[b + 20], spriteF[b + 21]);
    vec2 p = vec2(spriteF[b], spriteF[b + 1]) + ((gl_VertexID & 1) != 0 ? u : -u) + ((gl_VertexID & 2) != 0 ? v : -v);
    gl_Position = vec4(p.x / float(uSize.x) * 2.0 - 1.0, 1.0 - p.y / float(uSize.y) * 2.0, 0.0, 1.0);
    vA = vec4(spriteF[b], spriteF[b + 1], spriteF[b + 2], spriteF[b + 3]);
    vB = vec4(spriteF[b + 4], spriteF[b + 5], spriteF[b + 6], spriteF[b + 7]);
    vC = vec4(spriteF[b + 8], spriteF[b + 9], spriteF[b + 10], spriteF[b + 11]);
    vD = vec4(spriteF[b + 12], spriteF[b + 13], spriteF[b + 14], spriteF[b + 15]);
    vE = vec4(spriteF[b + 16], spriteF[b + 17], 0.0, 0.0);
    vI = ivec4(spriteI[bi], spriteI[bi + 1], spriteI[bi + 2], spriteI[bi + 3]);
}
)";
inline const char* kSpriteFragment = R"(
uniform sampler2D uAtlas;
flat in vec4 vA, vB, vC, vD, vE;
flat in ivec4 vI;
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
    if (p.y < vI.x || p.y >= vI.y) discard;
    float cx = vA.x, cy = vA.y, i00 = vA.z, i01 = vA.w, i10 = vB.x, i11 = vB.y, r00 = vB.z, r10 = vB.w;
    float su = vC.x, sv = vC.y, dU = vC.z, dV = vC.w;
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
    ivec2 o = ivec2(vI.z + iu, vI.w + iv);
    vec2 p00 = texelFetch(uAtlas, o, 0).rg, p10 = texelFetch(uAtlas, o + ivec2(1, 0), 0).rg;
    vec2 p01 = texelFetch(uAtlas, o + ivec2(0, 1), 0).rg, p11 = texelFetch(uAtlas, o + ivec2(1, 1), 0).rg;
    precise float t0 = p00.r + wu * (p10.r - p00.r), t1 = p01.r + wu * (p11.r - p01.r);
    precise float m0 = p00.g + wu * (p10.g - p00.g), m1 = p01.g + wu * (p11.g - p01.g);
    float opacity = vD.x, strength = vD.y;
    precise float alpha = (t0 + wv * (t1 - t0)) * opacity;
    precise float f = (1.0 - strength + strength * (m0 + wv * (m1 - m0))) * alpha;
    precise vec3 c = vec3(vD.z, vD.w, vE.x) * f;
    oColour = vec4(c, alpha);
    oId = vec4(vE.y, 0.0, 0.0, alpha >= 0.5 ? 1.0 : 0.0);
}
)";

// --- Voronoi cells: one instance per run of (cell, tile) pairs along a row of tiles, sorted by
// cell; the squared distance to
// the segment in double as the CPU's segDist2, into the depth buffer scaled so that every
// possible winner is at most 0.5 (LESS: on equal depth the lower index, drawn first, stays).
// cellD (8 doubles): ax ay dx dy invL2 midx midy pad; cellF (4 floats): r g b id; runs (3
// ints): cell, first tile, tiles.
inline const char* kCellVertex = R"(
layout(std430, binding = 0) readonly buffer Pairs { int pairs[]; };
layout(std430, binding = 1) readonly buffer CellD { double cellD[]; };
layout(std430, binding = 2) readonly buffer CellF { float cellF[]; };
uniform int uTile, uTilesX;
flat out dvec4 vSeg;
flat out dvec3 vMid;
flat out vec4 vColour;
void main()
{
    int cell = pairs[gl_InstanceID * 3], tile = pairs[gl_InstanceID * 3 + 1], run = pairs[gl_InstanceID * 3 + 2];
    int tx = tile % uTilesX, ty = tile / uTilesX;
    int x0 = tx * uTile, y0 = ty * uTile, x1 = min(uSize.x, x0 + run * uTile), y1 = min(uSize.y, y0 + uTile);
    gl_Position = corner((gl_VertexID & 1) != 0 ? x1 : x0, (gl_VertexID & 2) != 0 ? y1 : y0);
    int b = cell * 8;
    vSeg = dvec4(cellD[b], cellD[b + 1], cellD[b + 2], cellD[b + 3]);
    vMid = dvec3(cellD[b + 4], cellD[b + 5], cellD[b + 6]);
    vColour = vec4(cellF[cell * 4], cellF[cell * 4 + 1], cellF[cell * 4 + 2], cellF[cell * 4 + 3]);
}
)";
inline const char* kCellFragment = R"(
uniform double uR2, uDepthScale, uModScale;
uniform int uModLayer;
uniform float uStrength;
flat in dvec4 vSeg;
flat in dvec3 vMid;
flat in vec4 vColour;
void main()
{
    ivec2 p = pixel();
    double px = double(p.x) + 0.5LF, py = double(p.y) + 0.5LF;
    double ax = vSeg.x, ay = vSeg.y, dx = vSeg.z, dy = vSeg.w;
    precise double u = clamp(((px - ax) * dx + (py - ay) * dy) * vMid.x, 0.0LF, 1.0LF);
    precise double qx = ax + u * dx - px, qy = ay + u * dy - py;
    precise double d2 = qx * qx + qy * qy;
    if (d2 > uR2) discard;
    gl_FragDepth = float(min(d2 * uDepthScale, 1.0LF));
    precise vec3 c = vColour.rgb;
    if (uModLayer >= 0) {
        ivec2 n = textureSize(uTexM, 0).xy;
        precise double mx = (px - vMid.y) * uModScale + double(n.x) / 2.0LF;
        precise double my = (py - vMid.z) * uModScale + double(n.y) / 2.0LF;
        c = c * modulation(uModLayer, uStrength, dvec2(mx, my));
    }
    oColour = vec4(c, 1.0);
    oId = vec4(vColour.a, 0.0, 0.0, 1.0);
}
)";

// --- Lines: one instance per line. lineI (4 ints): quad; lineD (8 doubles): x0 y0 dx dy len h;
// lineF (4 floats): r g b opacity. No id (the CPU writes none for lines).
inline const char* kLineVertex = R"(
layout(std430, binding = 0) readonly buffer LineI { int lineI[]; };
layout(std430, binding = 1) readonly buffer LineD { double lineD[]; };
layout(std430, binding = 2) readonly buffer LineF { float lineF[]; };
flat out dvec4 vLine;
flat out dvec2 vLenH;
flat out vec4 vColour;
void main()
{
    int b = gl_InstanceID * 4, d = gl_InstanceID * 8;
    gl_Position = corner((gl_VertexID & 1) != 0 ? lineI[b + 2] : lineI[b], (gl_VertexID & 2) != 0 ? lineI[b + 3] : lineI[b + 1]);
    vLine = dvec4(lineD[d], lineD[d + 1], lineD[d + 2], lineD[d + 3]);
    vLenH = dvec2(lineD[d + 4], lineD[d + 5]);
    vColour = vec4(lineF[b], lineF[b + 1], lineF[b + 2], lineF[b + 3]);
}
)";
inline const char* kLineFragment = R"(
flat in dvec4 vLine;
flat in dvec2 vLenH;
flat in vec4 vColour;
void main()
{
    ivec2 p = pixel();
    double h = vLenH.y, len = vLenH.x, dx = vLine.z, dy = vLine.w;
    precise double px = double(p.x) + 0.5LF - vLine.x, py = double(p.y) + 0.5LF - vLine.y;
    precise double along = px * dx + py * dy, across = -px * dy + py * dx;
    if (along < -h || along > len + h || across < -h || across >= h) discard;
    emit(vColour.rgb, vColour.a, 0.0, false);
}
)";

// --- Whole-frame layers: a quad over the frame --------------------------------------------------
inline const char* kFrameVertex = R"(
void main() { gl_Position = corner((gl_VertexID & 1) != 0 ? uSize.x : 0, (gl_VertexID & 2) != 0 ? uSize.y : 0); }
)";
/// An image layer: texel ((x + 0.5) w / W, (y + 0.5) h / H), clamped.
inline const char* kImageFragment = R"(
uniform int uLayer;
uniform float uOpacity;
void main()
{
    ivec2 p = pixel();
    ivec2 n = textureSize(uTexA, 0).xy;
    precise double u = (double(p.x) + 0.5LF) * double(n.x) / double(uSize.x);
    precise double v = (double(p.y) + 0.5LF) * double(n.y) / double(uSize.y);
    emit(bilinear(uTexA, uLayer, dvec2(u, v), false).rgb, uOpacity, 0.0, true);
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
