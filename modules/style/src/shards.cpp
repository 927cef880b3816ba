// Shards and Hockney-like mosaics (Klein et al. 2002, section 4.3, @cite klein2002): the
// cross-sections of the cutting surfaces at t, each textured from the video with its own zoom,
// time offset and, optionally, a second video or a multiplying texture.
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>
#include <cubist/draw/brushes.h>
#include <cubist/draw/sample.h>
#include <cubist/style/ring.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

namespace cubist::style::detail {

namespace {

using solids::CuttingSurface;
using solids::Point2;

/// The exact polygon of a shard: the half-planes of the lines its edges lie on, on the side
/// its bit code names (strict on the left, inclusive on the right, as shardIdAt decides).
Polygon shardPolygon(const solids::ShardPolygon& sp, const std::vector<std::array<double, 3>>& lineEq)
{
    Polygon p;
    p.id = 0;
    p.vertices.assign(sp.vertices.begin(), sp.vertices.end());
    std::uint64_t used = 0;
    for (int line : sp.edgeLine) {
        if (line < 0 || (used >> line & 1)) continue;
        used |= std::uint64_t(1) << line;
        const auto& e = lineEq[line];
        if (sp.id >> line & 1)
            p.planes.push_back({e[0], e[1], e[2], false});
        else
            p.planes.push_back({-e[0], -e[1], -e[2], true});
    }
    return p;
}

/// cross(d, p - c) = -dy x + dx y + (dy cx - dx cy) for each line at t.
std::vector<std::array<double, 3>> lineEquations(const std::vector<CuttingSurface>& lines, double t)
{
    std::vector<std::array<double, 3>> eq;
    for (const auto& l : lines) {
        Point2 c, d;
        l.at(t, c, d);
        eq.push_back({-d[1], d[0], d[1] * c[0] - d[0] * c[1]});
    }
    return eq;
}

std::array<double, 2> centroid(const std::vector<Point2>& v)
{
    double a = 0, cx = 0, cy = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
        const auto& p = v[i];
        const auto& q = v[(i + 1) % v.size()];
        const double w = p[0] * q[1] - q[0] * p[1];
        a += w;
        cx += (p[0] + q[0]) * w;
        cy += (p[1] + q[1]) * w;
    }
    if (std::abs(a) < 1e-12) return v.empty() ? std::array<double, 2>{0, 0} : v[0];
    return {cx / (3 * a), cy / (3 * a)};
}

/// texel = c + (1 / zoom) R(-angle) (p - c)
std::array<double, 6> zoomAbout(std::array<double, 2> c, double zoom, double angle)
{
    const double k = 1 / zoom, co = std::cos(angle) * k, si = std::sin(angle) * k;
    const double l00 = co, l01 = si, l10 = -si, l11 = co;
    return {l00, l01, c[0] - (l00 * c[0] + l01 * c[1]), l10, l11, c[1] - (l10 * c[0] + l11 * c[1])};
}

/// The video at a fractional time: the two frames around it, blended linearly.
void setFrames(Polygon& poly, DrawList& d, FrameRing& ring, double time)
{
    const double f0 = std::floor(time), w = time - f0;
    poly.texture = d.addTexture(ring.at(int(f0)));
    if (w > 1e-6) {
        poly.texture2 = d.addTexture(ring.at(int(f0) + 1));
        poly.mix = float(w);
    }
}

std::array<double, 6> repeatAt(std::array<double, 2> c) { return {1, 0, -c[0] + 32, 0, 1, -c[1] + 32}; }

// --- Shards and mosaics cut by any plane ------------------------------------------------------

/// Bilinear sample at continuous texel coordinates, the rasteriser's rule (texel (i, j)
/// centred at (i + .5, j + .5); clamp to edge, or wrap for modulation textures), so that a
/// pixel of a cut reads the video as a polygon of the time path does.

/// A shard's cross-section at a section's time: what its offsets need.
struct ShardInfo {
    std::uint64_t id;
    double cx, cy, area;
};

/// What the time path gives a shard: its texture map about the centroid, the time it reads
/// and the video it reads from.
struct ShardLook {
    double zoom = 1, angle = 0, offset = 0;
    int source = 0;
};

/// A shard at a section's time with its look and texel map, computed once per section.
struct ShardAt {
    ShardInfo info;
    ShardLook look;
    std::array<double, 6> map;
};

/// Lines at one time: centre and unit direction, as CuttingSurface::at gives them.
using LineAt = std::array<double, 4>;

void linesAt(const std::vector<CuttingSurface>& lines, double t, LineAt* out)
{
    for (std::size_t i = 0; i < lines.size(); ++i) {
        Point2 c, d;
        lines[i].at(t, c, d);
        out[i] = {c[0], c[1], d[0], d[1]};
    }
}

/// shardIdAt's arithmetic on lines evaluated once: bit-identical to it.
std::uint64_t idAt(const LineAt* l, std::size_t n, double x, double y)
{
    std::uint64_t id = 0;
    for (std::size_t i = 0; i < n; ++i)
        if (l[i][2] * (y - l[i][1]) - l[i][3] * (x - l[i][0]) > 0) id |= std::uint64_t(1) << i;
    return id;
}

/// What a style hands the cut: the rules of its time path, per shard.
struct CutRules {
    int W = 0, H = 0;
    double timeShift = 0;
    const std::vector<CuttingSurface>* lines = nullptr;
    bool staticLines = false;                          ///< lines without motion (mosaic): one arrangement
    std::function<ShardLook(const ShardInfo&)> look;   ///< per shard, from its id and area
    std::function<Pose(std::uint64_t id)> pose;        ///< per shard; dt is not used
    bool identityPose = true;
    float saturation = 1;
    TexturePtr modulate;                               ///< shards.texture, anchored at the centroid
    float modStrength = 0;
    double outline = 0;                                ///< shards: width along every cutting line
    Rgb outlineColour{0, 0, 0};
    double border = 0;                                 ///< mosaic: width of the grid lines
    int cols = 0, rows = 0;
    Rgb borderColour{0, 0, 0};
};

/// A video source a cut reads from.
struct FrameWindow {
    FrameSource* source = nullptr;
    int ring = 0; ///< N: frames are read within the ring's reach of each pixel's t, as the time path reads
};

/// The texels [x0, x1) x [y0, y1) of one frame (FrameSource::readRegion).
struct FrameRegion {
    int frame = -1;
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    std::vector<float> data;
};

/// draw::sampleBilinear's texels along one axis: the two around x, clamped to 0 .. n - 1, and the weight.
inline void texelPair(double x, int n, int& i0, int& i1, float& a)
{
    x = std::clamp(x - 0.5, -1e9, 1e9);
    const int f = int(std::floor(x));
    a = float(x - f);
    i0 = std::clamp(f, 0, n - 1);
    i1 = std::clamp(f + 1, 0, n - 1);
}

/// draw::sampleBilinear<false> (clamp to edge) on a region holding every texel the sample touches:
/// the same texels and arithmetic, so the same value.
void sampleRegion(const FrameRegion& r, int W, int H, double x, double y, float* out)
{
    int x0, x1, y0, y1;
    float ax, ay;
    texelPair(x, W, x0, x1, ax);
    texelPair(y, H, y0, y1, ay);
    const int w = r.x1 - r.x0;
    auto at = [&](int i, int j) { return &r.data[(std::size_t(j - r.y0) * w + (i - r.x0)) * 3]; };
    const float *p00 = at(x0, y0), *p10 = at(x1, y0), *p01 = at(x0, y1), *p11 = at(x1, y1);
    for (int k = 0; k < 3; ++k) {
        const float top = p00[k] + ax * (p10[k] - p00[k]);
        const float bot = p01[k] + ax * (p11[k] - p01[k]);
        out[k] = top + ay * (bot - top);
    }
}

/// One pixel of a cut: where it reads the video.
struct CutSample {
    double u = 0, v = 0, mu = 0, mv = 0; ///< texel of the video and of the modulation texture
    int a = -1, b = -1;                  ///< frames around the time it reads (b: -1 or a + 1)
    float mix = 0;
    std::uint32_t id = 0;
    std::uint8_t source = 0;
    bool covered = false, line = false;
};

/// The cut of shards (or a mosaic's tiles) by a plane that is not a time plane: per pixel, its
/// point (x, y, t); the shard is the bit code of which side of each cutting line at t the point
/// lies on (exact: shardIdAt's arithmetic, the lines evaluated once per row or column where t
/// is constant along them); its centroid and area come from the arrangement at t rounded to a
/// step of max(1/64, span / 64) frames (a shard absent there: its own point, area 0); the colour is the video at the point through the
/// shard's map about that centroid, at t plus the shard's time offset, bilinear in x, y and
/// linear between the two frames around that time, the frames limited to the ring's reach of
/// t as in the time path. Frames are read in increasing order, each once per plane.
class ShardCut {
public:
    void draw(const volume::SliceGeometry& g, const CutRules& R, FrameWindow* windows, int nWindows, Rgb background,
              DrawList& out)
    {
        const int PW = g.width, PH = g.height;
        const std::size_t n = std::size_t(PW) * PH;
        const std::size_t L = R.lines->size();
        const int D = windows[0].source->frameCount();
        // How t varies: along columns only, along rows only, not at all, or both.
        enum { Constant, Column, Row, General } mode;
        if (R.staticLines || (g.du[2] == 0 && g.dv[2] == 0)) mode = Constant;
        else if (g.dv[2] == 0) mode = Column;
        else if (g.du[2] == 0) mode = Row;
        else mode = General;
        auto tAt = [&](int i, int j) { return g.pixelCenter(i, j)[2] + R.timeShift; };
        double tmin = 1e300, tmax = -1e300;
        for (int j : {0, PH - 1})
            for (int i : {0, PW - 1}) {
                tmin = std::min(tmin, tAt(i, j));
                tmax = std::max(tmax, tAt(i, j));
            }
        // The cross-sections (for centroids and areas) at t rounded to `step`, at most 66 times a
        // plane (an arrangement of 32 lines costs about a millisecond); the ids stay exact.
        const double step = std::max(1.0 / 64, (tmax - tmin) / 64);
        const int sections = mode == Constant ? 1 : int(std::floor((tmax - tmin) / step)) + 2;
        auto sectionT = [&](int s) { return mode == Constant ? tAt(0, 0) : tmin + s * step; };
        // The lines at each row's or column's exact t (General: at each pixel's).
        const int lineSections = mode == Column ? PW : mode == Row ? PH : mode == Constant ? 1 : 0;
        mShards.assign(sections, {});
        mLines.assign(std::size_t(lineSections) * L, {});
        tbb::parallel_for(0, lineSections, [&](int s) {
            const double ts = mode == Column ? tAt(s, 0) : mode == Row ? tAt(0, s) : tAt(0, 0);
            linesAt(*R.lines, ts, &mLines[std::size_t(s) * L]);
        });
        auto sectionOf = [&](double t) { return mode == Constant ? 0 : std::clamp(int(std::lround((t - tmin) / step)), 0, sections - 1); };
        // The lines at a pixel: its row's or column's, or (General) evaluated at its own t into `own`.
        auto linesOf = [&](int i, int j, double t, LineAt* own) -> const LineAt* {
            if (mode == General) { // the lines at the pixel's own t: the id stays exact
                linesAt(*R.lines, t, own);
                return own;
            }
            const int ls = mode == Column ? i : mode == Row ? j : 0;
            return &mLines[std::size_t(ls) * L];
        };
        auto inFrame = [&](double qx, double qy) { return qx >= 0 && qx <= R.W && qy >= 0 && qy <= R.H; };
        // First pass: each pixel's shard id (idAt's arithmetic at its point, when unposed) and
        // whether it lies on an outline or the mosaic's grid (not moved by the pose, as the
        // time path draws them).
        mSamples.assign(n, {});
        mIds.assign(n, 0);
        const double h = double(float(R.outline)) / 2, hb = double(float(R.border)) / 2; // the widths a Line stores
        tbb::parallel_for(0, PH, [&](int j) {
            std::vector<LineAt> own(L);
            for (int i = 0; i < PW; ++i) {
                CutSample& S = mSamples[std::size_t(j) * PW + i];
                const Vec3 P = g.pixelCenter(i, j);
                const double x = P[0], y = P[1], t = P[2] + R.timeShift;
                const LineAt* lines = linesOf(i, j, t, own.data());
                if (inFrame(x, y)) {
                    std::uint64_t id = 0;
                    bool on = false;
                    for (std::size_t k = 0; k < L; ++k) {
                        const double a = lines[k][2] * (y - lines[k][1]) - lines[k][3] * (x - lines[k][0]);
                        if (a > 0) id |= std::uint64_t(1) << k;
                        on = on || (a >= -h && a < h);
                    }
                    S.line = on && h > 0;
                    mIds[std::size_t(j) * PW + i] = id;
                }
                if (hb > 0) {
                    for (int c = 1; c < R.cols && !S.line; ++c) {
                        const double lx = double(float(R.W * double(c) / R.cols));
                        S.line = x > lx - hb && x <= lx + hb && y >= -hb && y <= R.H + hb;
                    }
                    for (int r = 1; r < R.rows && !S.line; ++r) {
                        const double ly = double(float(R.H * double(r) / R.rows));
                        S.line = y >= ly - hb && y < ly + hb && x >= -hb && x <= R.W + hb;
                    }
                }
            }
        });
        // The shards' cross-sections at the sections' times: unposed, only the shards some pixel
        // shows (solids::shardAt, exactly the faces shardsAt gives); posed, every shard, as a
        // pixel may show any.
        if (R.identityPose) {
            std::vector<std::vector<std::uint64_t>> wanted(sections);
            for (int j = 0; j < PH; ++j)
                for (int i = 0; i < PW; ++i) {
                    const Vec3 P = g.pixelCenter(i, j);
                    if (!inFrame(P[0], P[1])) continue;
                    auto& w = wanted[sectionOf(P[2] + R.timeShift)];
                    const std::uint64_t id = mIds[std::size_t(j) * PW + i];
                    if (w.empty() || w.back() != id) w.push_back(id);
                }
            tbb::parallel_for(0, sections, [&](int s) {
                auto& w = wanted[s];
                std::sort(w.begin(), w.end());
                w.erase(std::unique(w.begin(), w.end()), w.end());
                solids::ShardPolygon sp;
                for (std::uint64_t id : w)
                    if (solids::shardAt(*R.lines, R.W, R.H, sectionT(s), id, sp)) {
                        const auto c = centroid(sp.vertices);
                        mShards[s].push_back(shardAt({sp.id, c[0], c[1], sp.area}, R));
                    }
            });
        } else {
            tbb::parallel_for(0, sections, [&](int s) {
                for (const auto& sp : solids::shardsAt(*R.lines, R.W, R.H, sectionT(s))) {
                    const auto c = centroid(sp.vertices);
                    mShards[s].push_back(shardAt({sp.id, c[0], c[1], sp.area}, R));
                }
                std::sort(mShards[s].begin(), mShards[s].end(),
                          [](const ShardAt& a, const ShardAt& b) { return a.info.id < b.info.id; });
            });
        }
        // Second pass: the shard that shows at each pixel and where it reads the video.
        tbb::parallel_for(0, PH, [&](int j) {
            std::vector<LineAt> own(L);
            for (int i = 0; i < PW; ++i) {
                CutSample& S = mSamples[std::size_t(j) * PW + i];
                const Vec3 P = g.pixelCenter(i, j);
                const double x = P[0], y = P[1], t = P[2] + R.timeShift;
                const std::vector<ShardAt>& shards = mShards[sectionOf(t)];
                // the shard that shows at the pixel: the last whose posed cross-section holds it
                const ShardAt* hit = nullptr;
                ShardAt own1;
                double qx = x, qy = y;
                if (R.identityPose) {
                    if (inFrame(x, y)) {
                        const std::uint64_t id = mIds[std::size_t(j) * PW + i];
                        const auto it = std::lower_bound(shards.begin(), shards.end(), id,
                                                         [](const ShardAt& a, std::uint64_t v) { return a.info.id < v; });
                        if (it != shards.end() && it->info.id == id) hit = &*it;
                        else { // a sliver the arrangement dropped, or one absent at the rounded t
                            own1 = shardAt({id, x, y, 0}, R);
                            hit = &own1;
                        }
                    }
                } else {
                    const LineAt* lines = linesOf(i, j, t, own.data());
                    for (const auto& sh : shards) {
                        const Pose p = R.pose(sh.info.id);
                        double ox, oy;
                        p.invert(x, y, ox, oy);
                        if (inFrame(ox, oy) && idAt(lines, L, ox, oy) == sh.info.id) {
                            hit = &sh;
                            qx = ox;
                            qy = oy;
                        }
                    }
                }
                if (!hit) continue;
                const ShardLook& look = hit->look;
                const auto& M = hit->map;
                S.u = M[0] * qx + M[1] * qy + M[2];
                S.v = M[3] * qx + M[4] * qy + M[5];
                S.mu = qx - hit->info.cx + 32;
                S.mv = qy - hit->info.cy + 32;
                const double centre = std::clamp(std::round(t), 0.0, double(D - 1));
                const double N = windows[look.source].ring;
                const double lo = std::max(0.0, centre - N), hi = std::min(double(D - 1), centre + N);
                const double time = t + look.offset, f0 = std::floor(time), w = time - f0;
                S.a = int(std::clamp(f0, lo, hi));
                if (w > 1e-6) {
                    S.b = int(std::clamp(f0 + 1, lo, hi));
                    S.mix = float(w);
                }
                S.id = std::uint32_t(hit->info.id & 0xffffffu) + 1;
                S.source = std::uint8_t(look.source);
                S.covered = true;
            }
        });
        // Colour: per source, the pixels by their first frame, frames read in increasing order,
        // each once, and of each only the box of texels its pixels touch.
        PixelLayer layer;
        layer.colour.assign(n, Rgb{0, 0, 0});
        layer.opacity.assign(n, 0.0f);
        layer.id.assign(n, 0);
        const int FW = windows[0].source->width(), FH = windows[0].source->height();
        for (int src = 0; src < nWindows; ++src) {
            FrameWindow& win = windows[src];
            int amin = 1 << 30, amax = -1;
            for (const auto& S : mSamples)
                if (S.covered && S.source == src) amin = std::min(amin, S.a), amax = std::max(amax, S.a);
            if (amax < 0) continue;
            const std::size_t frames = std::size_t(amax - amin) + 2;
            std::vector<std::size_t> start(frames, 0);
            std::vector<char> needsNext(frames - 1, 0);
            std::vector<std::array<int, 4>> box(frames, {1 << 30, 1 << 30, -1, -1}); // x0, y0, x1, y1 (inclusive)
            auto grow = [&](std::size_t f, const CutSample& S) {
                int x0, x1, y0, y1;
                float ax, ay;
                texelPair(S.u, FW, x0, x1, ax);
                texelPair(S.v, FH, y0, y1, ay);
                auto& b = box[f];
                b = {std::min(b[0], x0), std::min(b[1], y0), std::max(b[2], x1), std::max(b[3], y1)};
            };
            for (const auto& S : mSamples)
                if (S.covered && S.source == src) {
                    ++start[S.a - amin + 1];
                    grow(S.a - amin, S);
                    if (S.b > S.a) {
                        needsNext[S.a - amin] = 1;
                        grow(S.a - amin + 1, S);
                    }
                }
            for (std::size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
            std::vector<std::uint32_t> order(start.back());
            {
                std::vector<std::size_t> fill(start.begin(), start.end() - 1);
                for (std::size_t p = 0; p < n; ++p)
                    if (mSamples[p].covered && mSamples[p].source == src) order[fill[mSamples[p].a - amin]++] = std::uint32_t(p);
            }
            FrameRegion regions[2]; // frames f and f + 1 (regions[f & 1])
            auto region = [&](int f) -> const FrameRegion& {
                FrameRegion& r = regions[f & 1];
                if (r.frame != f) {
                    const auto& b = box[f - amin];
                    r.frame = f;
                    r.x0 = b[0];
                    r.y0 = b[1];
                    r.x1 = b[2] + 1;
                    r.y1 = b[3] + 1;
                    win.source->readRegion(f, r.x0, r.y0, r.x1, r.y1, r.data);
                }
                return r;
            };
            for (int f = amin; f <= amax; ++f) {
                const std::size_t b0 = start[f - amin], b1 = start[f - amin + 1];
                if (b0 == b1) continue;
                const FrameRegion& A = region(f);
                const FrameRegion* B = needsNext[f - amin] ? &region(f + 1) : nullptr;
                tbb::parallel_for(tbb::blocked_range<std::size_t>(b0, b1, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
                    for (std::size_t k = r.begin(); k != r.end(); ++k) {
                        const std::size_t p = order[k];
                        const CutSample& S = mSamples[p];
                        float c[3];
                        sampleRegion(A, FW, FH, S.u, S.v, c);
                        if (S.b > S.a) {
                            float c2[3];
                            sampleRegion(*B, FW, FH, S.u, S.v, c2);
                            for (int q = 0; q < 3; ++q) c[q] += S.mix * (c2[q] - c[q]);
                        }
                        Rgb o{c[0], c[1], c[2]};
                        if (R.saturation != 1) o = saturate(o, R.saturation);
                        if (R.modulate) {
                            float m[3];
                            sampleBilinear<true>(*R.modulate, S.mu, S.mv, m, 3);
                            const float f = 1 - R.modStrength + R.modStrength * m[0];
                            for (float& v : o) v *= f;
                        }
                        layer.colour[p] = o;
                        layer.opacity[p] = 1;
                        layer.id[p] = S.id;
                    }
                });
            }
        }
        bool opaque = true;
        for (std::size_t p = 0; p < n; ++p) {
            if (mSamples[p].line) {
                const Rgb lc = R.outline > 0 ? R.outlineColour : R.borderColour;
                layer.colour[p] = lc;
                layer.opacity[p] = 1;
            }
            opaque = opaque && layer.opacity[p] == 1;
        }
        if (opaque) layer.opacity.clear();
        out = DrawList{};
        out.width = PW;
        out.height = PH;
        out.background = background;
        out.layers.emplace_back(std::move(layer));
    }

private:
    static ShardAt shardAt(const ShardInfo& info, const CutRules& R)
    {
        ShardAt a;
        a.info = info;
        a.look = R.look(info);
        a.map = zoomAbout({info.cx, info.cy}, a.look.zoom, a.look.angle);
        return a;
    }
    std::vector<std::vector<ShardAt>> mShards;
    std::vector<std::uint64_t> mIds;
    std::vector<LineAt> mLines;
    std::vector<CutSample> mSamples;
};

void checkPlane(const volume::SliceGeometry& g, const char* style)
{
    if (g.width < 1 || g.height < 1)
        throw ValueError(std::string(style) + " style: a cutting plane of " + std::to_string(g.width) + "x" +
                         std::to_string(g.height) + " pixels (expected at least 1x1)");
}

class Shards final : public Style {
public:
    const char* name() const override { return "shards"; }
    Shards(const StyleParams& p, const Scene& s)
        : mP(p.shards), mTime(p.time), mTransform(p.transform), mW(s.width), mH(s.height), mLines(s.lines)
    {
        if (mLines.empty())
            throw ValueError("shards style: no cutting lines (give shards.lines, --lines, or a shards solids file)");
        if (mLines.size() > 64) throw ValueError("shards style: " + std::to_string(mLines.size()) + " cutting lines (at most 64)");
        if (!s.video) throw ValueError("shards style needs the video to texture the shards from");
        checkSize(*s.video, s);
        mRing = std::make_unique<FrameRing>(*s.video, mP.ring);
        if (!mP.videoB.empty() || s.videoB) {
            if (!s.videoB) throw ValueError("shards.video_b = " + mP.videoB + ": the second video was not opened");
            checkSize(*s.videoB, s);
            mRingB = std::make_unique<FrameRing>(*s.videoB, mP.ring);
        }
        mModulate = sceneTexture(s, mP.texture, "shards.texture");
    }

    DrawList frame(double T) override
    {
        DrawList d;
        frameAtTime(mTime.at(T), T, d);
        return d;
    }

    void frame(const volume::SliceGeometry& plane, double T, DrawList& out) override
    {
        checkPlane(plane, name());
        double t = 0;
        if (isTimePlane(plane, mW, mH, t)) return frameAtTime(t, T, out);
        CutRules R;
        R.W = mW;
        R.H = mH;
        R.timeShift = mTransform.timeShift;
        R.lines = &mLines;
        R.look = [this](const ShardInfo& s) {
            ShardLook l;
            l.zoom = mP.zoom * (1 + mP.zoomJitter * sym(s.id, 201));
            l.offset = mP.timeOffset + mP.timeBySize * std::sqrt(s.area / (double(mW) * mH)) + mP.timeJitter * sym(s.id, 202);
            l.source = mRingB && unit(s.id, 203) < mP.fractionB ? 1 : 0;
            return l;
        };
        R.identityPose = mTransform.identity();
        R.pose = [this](std::uint64_t id) { return poseOf(mTransform, id, mW, mH); };
        R.saturation = float(mP.saturation);
        R.modulate = mModulate;
        R.modStrength = float(mP.textureStrength);
        R.outline = mP.outline;
        R.outlineColour = mP.outlineColour;
        FrameWindow* w = windows();
        mCut.draw(plane, R, w, mRingB ? 2 : 1, {0, 0, 0}, out);
    }

    void frameAtTime(double tBase, double T, DrawList& d) override
    {
        (void)T;
        d = DrawList{};
        d.width = mW;
        d.height = mH;
        d.background = {0, 0, 0};
        const double t = tBase + mTransform.timeShift;
        const int centre = int(std::lround(t));
        mRing->centre(centre);
        if (mRingB) mRingB->centre(centre);
        const int mod = mModulate ? d.addTexture(mModulate) : -1;
        const auto eq = lineEquations(mLines, t);
        const auto shards = solids::shardsAt(mLines, mW, mH, t);
        PolygonLayer layer;
        LineLayer outline;
        for (const auto& sp : shards) {
            Polygon poly = shardPolygon(sp, eq);
            poly.id = std::uint32_t(sp.id & 0xffffffu) + 1; // the low 24 bits: exact in a float channel
            const auto c = centroid(sp.vertices);
            const double zoom = mP.zoom * (1 + mP.zoomJitter * sym(sp.id, 201));
            const double offset = mP.timeOffset + mP.timeBySize * std::sqrt(sp.area / (double(mW) * mH)) +
                                  mP.timeJitter * sym(sp.id, 202);
            const bool fromB = mRingB && unit(sp.id, 203) < mP.fractionB;
            FrameRing& ring = fromB ? *mRingB : *mRing;
            setFrames(poly, d, ring, t + offset);
            poly.texel = zoomAbout(c, zoom, 0);
            poly.colour = {1, 1, 1};
            if (mod >= 0) {
                poly.modulate = {mod, float(mP.textureStrength)};
                poly.modTexel = repeatAt(c);
            }
            poly.saturation = float(mP.saturation);
            Pose pose = poseOf(mTransform, sp.id, mW, mH);
            pose.dt = 0;
            transform(poly, pose);
            if (mP.outline > 0)
                for (std::size_t k = 0; k < sp.vertices.size(); ++k) {
                    const int line = sp.edgeLine[k];
                    if (line < 0 || !(sp.id >> line & 1)) continue; // each shared edge once
                    const auto& a = sp.vertices[k];
                    const auto& b = sp.vertices[(k + 1) % sp.vertices.size()];
                    outline.lines.push_back(
                        {float(a[0]), float(a[1]), float(b[0]), float(b[1]), float(mP.outline), mP.outlineColour, 1});
                }
            layer.polygons.push_back(std::move(poly));
        }
        d.layers.emplace_back(std::move(layer));
        if (!outline.lines.empty()) d.layers.emplace_back(std::move(outline));
    }

    const FrameRing& ring() const { return *mRing; }

private:
    static void checkSize(const FrameSource& v, const Scene& s)
    {
        if (v.width() != s.width || v.height() != s.height)
            throw ValueError(v.name() + ": frames are " + std::to_string(v.width()) + "x" + std::to_string(v.height()) +
                             ", expected " + std::to_string(s.width) + "x" + std::to_string(s.height));
    }
    ShardParams mP;
    TimeParams mTime;
    TransformParams mTransform;
    int mW, mH;
    std::vector<CuttingSurface> mLines;
    std::unique_ptr<FrameRing> mRing, mRingB;
    TexturePtr mModulate;
    ShardCut mCut;
    FrameWindow mWindows[2];
    FrameWindow* windows()
    {
        mWindows[0].source = &mRing->source();
        mWindows[0].ring = mP.ring;
        if (mRingB) {
            mWindows[1].source = &mRingB->source();
            mWindows[1].ring = mP.ring;
        }
        return mWindows;
    }
};

class Mosaic final : public Style {
public:
    const char* name() const override { return "mosaic"; }
    Mosaic(const StyleParams& p, const Scene& s) : mP(p.mosaic), mTime(p.time), mTransform(p.transform), mW(s.width), mH(s.height)
    {
        if (mP.cols + mP.rows - 2 > 64)
            throw ValueError("mosaic.cols + mosaic.rows = " + std::to_string(mP.cols + mP.rows) + ": at most 66 (64 cutting lines)");
        if (!s.video) throw ValueError("mosaic style needs the video to fill the tiles from");
        mRing = std::make_unique<FrameRing>(*s.video, mP.ring);
        for (int i = 1; i < mP.cols; ++i) {
            CuttingSurface l;
            l.keys.push_back({0, {mW * double(i) / mP.cols, mH / 2.0}, {0, 1}});
            mLines.push_back(l);
        }
        for (int j = 1; j < mP.rows; ++j) {
            CuttingSurface l;
            l.keys.push_back({0, {mW / 2.0, mH * double(j) / mP.rows}, {1, 0}});
            mLines.push_back(l);
        }
    }

    DrawList frame(double T) override
    {
        DrawList d;
        frameAtTime(mTime.at(T), T, d);
        return d;
    }

    void frame(const volume::SliceGeometry& plane, double T, DrawList& out) override
    {
        checkPlane(plane, name());
        double t = 0;
        if (isTimePlane(plane, mW, mH, t)) return frameAtTime(t, T, out);
        CutRules R;
        R.W = mW;
        R.H = mH;
        R.timeShift = mTransform.timeShift;
        R.lines = &mLines;
        R.staticLines = true;
        R.look = [this](const ShardInfo& s) {
            const std::uint64_t key = s.id * 31 + mP.seed;
            ShardLook l;
            l.angle = mP.rotateJitter * M_PI / 180 * sym(key, 301);
            l.zoom = 1 + mP.zoomJitter * unit(key, 302);
            l.offset = double(int(std::lround(mP.timeJitter * sym(key, 303))));
            return l;
        };
        R.identityPose = mTransform.identity();
        R.pose = [this](std::uint64_t id) { return poseOf(mTransform, id, mW, mH); };
        R.saturation = float(mP.saturation);
        R.border = mP.border;
        R.cols = mP.cols;
        R.rows = mP.rows;
        R.borderColour = mP.borderColour;
        mWindow.source = &mRing->source();
        mWindow.ring = mP.ring;
        mCut.draw(plane, R, &mWindow, 1, mP.borderColour, out);
    }

    void frameAtTime(double tBase, double T, DrawList& d) override
    {
        (void)T;
        d = DrawList{};
        d.width = mW;
        d.height = mH;
        d.background = mP.borderColour;
        const double t = tBase + mTransform.timeShift;
        mRing->centre(int(std::lround(t)));
        const auto eq = lineEquations(mLines, t);
        PolygonLayer layer;
        for (const auto& sp : solids::shardsAt(mLines, mW, mH, t)) {
            Polygon poly = shardPolygon(sp, eq);
            poly.id = std::uint32_t(sp.id & 0xffffffu) + 1;
            const std::uint64_t key = sp.id * 31 + mP.seed;
            const double angle = mP.rotateJitter * M_PI / 180 * sym(key, 301);
            const double zoom = 1 + mP.zoomJitter * unit(key, 302);
            const int dt = int(std::lround(mP.timeJitter * sym(key, 303)));
            setFrames(poly, d, *mRing, t + dt);
            poly.texel = zoomAbout(centroid(sp.vertices), zoom, angle);
            poly.colour = {1, 1, 1};
            poly.saturation = float(mP.saturation);
            Pose pose = poseOf(mTransform, sp.id, mW, mH);
            transform(poly, pose);
            layer.polygons.push_back(std::move(poly));
        }
        d.layers.emplace_back(std::move(layer));
        if (mP.border > 0) {
            LineLayer lines;
            for (int i = 1; i < mP.cols; ++i) {
                const float x = float(mW * double(i) / mP.cols);
                lines.lines.push_back({x, 0, x, float(mH), float(mP.border), mP.borderColour, 1});
            }
            for (int j = 1; j < mP.rows; ++j) {
                const float y = float(mH * double(j) / mP.rows);
                lines.lines.push_back({0, y, float(mW), y, float(mP.border), mP.borderColour, 1});
            }
            d.layers.emplace_back(std::move(lines));
        }
    }

private:
    MosaicParams mP;
    TimeParams mTime;
    TransformParams mTransform;
    int mW, mH;
    std::vector<CuttingSurface> mLines;
    std::unique_ptr<FrameRing> mRing;
    ShardCut mCut;
    FrameWindow mWindow;
};

} // namespace

std::unique_ptr<Style> makeShards(const StyleParams& p, const Scene& s) { return std::make_unique<Shards>(p, s); }
std::unique_ptr<Style> makeMosaic(const StyleParams& p, const Scene& s) { return std::make_unique<Mosaic>(p, s); }

} // namespace cubist::style::detail
