// Shards and Hockney-like mosaics (Klein et al. 2002, section 4.3, @cite klein2002): the
// cross-sections of the cutting surfaces at t, each textured from the video with its own zoom,
// time offset and, optionally, a second video or a multiplying texture. With a style file's
// data.colour the frames hold a field's value, and each pixel shows the colour of the value
// it samples (at the shard's texel and time) through the transfer function.
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>
#include <cubist/draw/brushes.h>
#include <cubist/draw/sample.h>
#include <cubist/style/ring.h>

#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <atomic>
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
    Pose pose; ///< posed shards: the shard's pose (unposed: the identity, unused)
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

/// A line's side at a point: shardIdAt's arithmetic (> 0: the point is on the line's left).
inline double sideOf(const LineAt& l, double x, double y) { return l[2] * (y - l[1]) - l[3] * (x - l[0]); }

/// shardIdAt's arithmetic on lines evaluated once: bit-identical to it.
std::uint64_t idAt(const LineAt* l, std::size_t n, double x, double y)
{
    std::uint64_t id = 0;
    for (std::size_t i = 0; i < n; ++i)
        if (sideOf(l[i], x, y) > 0) id |= std::uint64_t(1) << i;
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
    /// shards with data.colour: the frames hold a field's value (each channel), sampled like
    /// colour (at the texel of the shard's map of the index-space point, where voxel i's
    /// centre is index i) and then mapped through this (null: the frames are colour)
    const TransferFunction* colourBy = nullptr;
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
/// the same texels and arithmetic, so the same value; with a second region (frame a + 1), the
/// two blended by `mix` at the same texels.
inline void sampleRegions(const FrameRegion& A, const FrameRegion* B, float mix, int W, int H, double x, double y,
                          float* out)
{
    int x0, x1, y0, y1;
    float ax, ay;
    texelPair(x, W, x0, x1, ax);
    texelPair(y, H, y0, y1, ay);
    auto sample = [&](const FrameRegion& r, float* o) {
        const std::size_t w = std::size_t(r.x1 - r.x0), r0 = std::size_t(y0 - r.y0) * w, r1 = std::size_t(y1 - r.y0) * w;
        const float* d = r.data.data();
        const float *p00 = d + (r0 + (x0 - r.x0)) * 3, *p10 = d + (r0 + (x1 - r.x0)) * 3, *p01 = d + (r1 + (x0 - r.x0)) * 3,
                    *p11 = d + (r1 + (x1 - r.x0)) * 3;
        for (int k = 0; k < 3; ++k) {
            const float top = p00[k] + ax * (p10[k] - p00[k]);
            const float bot = p01[k] + ax * (p11[k] - p01[k]);
            o[k] = top + ay * (bot - top);
        }
    };
    sample(A, out);
    if (B) {
        float c2[3];
        sample(*B, c2);
        for (int q = 0; q < 3; ++q) out[q] += mix * (c2[q] - out[q]);
    }
}

/// solids::shardAt on lines evaluated once (linesAt: CuttingSurface::at's values): the same
/// clips in the same order with the same arithmetic, so the same vertices and area (without
/// the edge tags, which a cut does not need), into buffers kept between calls.
class ShardClipper {
public:
    /// Shard `id`'s cross-section of the frame W x H: false where solids::shardAt has none.
    bool clip(const LineAt* lines, std::size_t n, double W, double H, std::uint64_t id)
    {
        if (n < 64 && id >> n != 0) return false;
        mFace.assign({{0, 0}, {0, H}, {W, H}, {W, 0}});
        mArea = area(mFace);
        const double minArea = 1e-9 * W * H;
        for (std::size_t i = 0; i < n; ++i) {
            const LineAt& l = lines[i];
            const bool keepLeft = (id >> i & 1) != 0;
            const std::size_t m = mFace.size();
            mSide.resize(m);
            bool all = true;
            for (std::size_t k = 0; k < m; ++k) {
                const double s = l[2] * (mFace[k][1] - l[1]) - l[3] * (mFace[k][0] - l[0]);
                mSide[k] = keepLeft ? s : -s;
                all = all && mSide[k] >= 0;
            }
            if (all) continue; // every vertex kept: the same face, the same area
            mNext.clear();
            for (std::size_t k = 0; k < m; ++k) {
                const Point2& p = mFace[k];
                const Point2& q = mFace[(k + 1) % m];
                const double sp = mSide[k], sq = mSide[(k + 1) % m];
                if (sp >= 0) mNext.push_back(p);
                if ((sp >= 0) != (sq >= 0)) {
                    const double s = sp / (sp - sq);
                    mNext.push_back({p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])});
                }
            }
            std::swap(mFace, mNext);
            mArea = area(mFace);
            if (!(mArea > minArea)) return false;
        }
        return true;
    }
    const std::vector<Point2>& vertices() const { return mFace; }
    double area() const { return mArea; }

private:
    /// solids' polygon area, as its clip takes it (0 below three vertices)
    static double area(const std::vector<Point2>& v)
    {
        if (v.size() < 3) return 0;
        double a = 0;
        for (std::size_t k = 0; k < v.size(); ++k) {
            const auto& p = v[k];
            const auto& q = v[(k + 1) % v.size()];
            a += p[0] * q[1] - q[0] * p[1];
        }
        return std::fabs(0.5 * a);
    }
    std::vector<Point2> mFace, mNext;
    std::vector<double> mSide;
    double mArea = 0;
};

/// The cut of shards (or a mosaic's tiles) by a plane that is not a time plane: per pixel, its
/// point (x, y, t); the shard is the bit code of which side of each cutting line at t the point
/// lies on (exact: shardIdAt's arithmetic, the lines evaluated once per row or column where t
/// is constant along them); its centroid and area come from the arrangement at t rounded to a
/// step of max(1/64, span / 64) frames (a shard absent there: its own point, area 0); the colour
/// is the video at the point through the shard's map about that centroid, at t plus the shard's
/// time offset, bilinear in x, y and linear between the two frames around that time, the frames
/// limited to the ring's reach of t as in the time path. Frames are read in increasing order,
/// each once per plane, and of each only the box of texels its pixels touch.
///
/// The plane is cut in strips: rows, or columns where t is constant down the columns and not
/// along the rows; each strip falls into runs of pixels that show one shard at one time, and
/// so share its map, frames and mix. Along a strip a pixel's x and y are each monotone (a
/// constant plus (k + 0.5) d, rounded), so where t is constant along it (the lines fixed) each
/// line's side value is monotone too when its two terms agree (rounding is monotone): its
/// sign, its outline band, the frame's edges and the grid's lines are thresholds the strip
/// crosses at most once, found from a guess and bisection with the per-pixel arithmetic, so
/// the runs are exact. Lines whose terms disagree are tested pixel by pixel along the strip;
/// strips whose t varies (t changing along both axes) and posed shards, pixel by pixel.
class ShardCut {
public:
    void draw(const volume::SliceGeometry& g, const CutRules& R, FrameWindow* windows, int nWindows, Rgb background,
              DrawList& out)
    {
        const int PW = g.width, PH = g.height;
        const std::size_t n = std::size_t(PW) * PH;
        const std::size_t L = R.lines->size();
        const int D = windows[0].source->frameCount();
        const bool tCol = g.dv[2] == 0, tRow = g.du[2] == 0; // t constant down columns, along rows
        const bool staticLines = R.staticLines || (tCol && tRow);
        const bool rows = tRow || !tCol;   // strips are rows, else columns
        const bool stripT = tRow || tCol;  // t constant along each strip
        const int nStrips = rows ? PH : PW, len = rows ? PW : PH;
        auto tAt = [&](int i, int j) { return g.pixelCenter(i, j)[2] + R.timeShift; };
        double tmin = 1e300, tmax = -1e300;
        for (int j : {0, PH - 1})
            for (int i : {0, PW - 1}) {
                tmin = std::min(tmin, tAt(i, j));
                tmax = std::max(tmax, tAt(i, j));
            }
        // The cross-sections (for centroids and areas) at t rounded to `step`, at most 66 times a
        // plane; the ids stay exact.
        const double step = std::max(1.0 / 64, (tmax - tmin) / 64);
        const int sections = staticLines ? 1 : int(std::floor((tmax - tmin) / step)) + 2;
        auto sectionT = [&](int s) { return staticLines ? tAt(0, 0) : tmin + s * step; };
        auto sectionOf = [&](double t) { return staticLines ? 0 : std::clamp(int(std::lround((t - tmin) / step)), 0, sections - 1); };
        // The lines of each strip (static: one set at the plane's first pixel; t varying along the
        // strips: none, each pixel evaluates its own).
        const int lineSets = staticLines ? 1 : stripT ? nStrips : 0;
        mLines.resize(std::size_t(lineSets) * L);
        tbb::parallel_for(0, lineSets, [&](int s) {
            const double ts = staticLines ? tAt(0, 0) : rows ? tAt(0, s) : tAt(s, 0);
            linesAt(*R.lines, ts, mLines.data() + std::size_t(s) * L);
        });
        auto stripLines = [&](int s) { return lineSets == 0 ? nullptr : mLines.data() + (staticLines ? 0 : std::size_t(s) * L); };
        auto inFrame = [&](double qx, double qy) { return qx >= 0 && qx <= R.W && qy >= 0 && qy <= R.H; };
        auto pixelOf = [&](int s, int k) { return rows ? std::size_t(s) * PW + k : std::size_t(k) * PW + s; };
        // Pixel (i, j)'s point as pixelCenter sums it, origin + (i + 0.5) du + (j + 0.5) dv, from
        // its two terms tabled once.
        mAlongU.resize(PW);
        mAlongV.resize(PH);
        bool finite = true;
        for (int i = 0; i < PW; ++i) {
            mAlongU[i] = g.origin + (i + 0.5) * g.du;
            finite = finite && std::isfinite(mAlongU[i][0]) && std::isfinite(mAlongU[i][1]) && std::isfinite(mAlongU[i][2]);
        }
        for (int j = 0; j < PH; ++j) {
            mAlongV[j] = (j + 0.5) * g.dv;
            finite = finite && std::isfinite(mAlongV[j][0]) && std::isfinite(mAlongV[j][1]) && std::isfinite(mAlongV[j][2]);
        }
        auto pointOf = [&](int s, int k) { return rows ? mAlongU[k] + mAlongV[s] : mAlongU[s] + mAlongV[k]; };
        // how x and y change along a strip (each is monotone: a constant plus (k + 0.5) d rounded)
        const Vec3& along = rows ? g.du : g.dv;
        const std::array<int, 2> dir = finite ? std::array<int, 2>{sgn(along[0]), sgn(along[1])} : std::array<int, 2>{3, 3};
        // Posed shards: every shard of each section (a pixel may show any), with its pose.
        mShards.resize(sections);
        if (!R.identityPose)
            tbb::parallel_for(0, sections, [&](int s) {
                mShards[s].clear();
                for (const auto& sp : solids::shardsAt(*R.lines, R.W, R.H, sectionT(s))) {
                    const auto c = centroid(sp.vertices);
                    mShards[s].push_back(shardAt({sp.id, c[0], c[1], sp.area}, R));
                }
                std::sort(mShards[s].begin(), mShards[s].end(),
                          [](const ShardAt& a, const ShardAt& b) { return a.info.id < b.info.id; });
            });
        // The layer (the previous frame's buffers reused). Pixels no shard covers are set here,
        // the others when they are coloured.
        PixelLayer layer;
        if (!out.layers.empty())
            if (auto* old = std::get_if<PixelLayer>(&out.layers.front())) layer = std::move(*old);
        layer.colour.resize(n);
        layer.opacity.resize(n);
        layer.id.resize(n);
        const Rgb lc = R.outline > 0 ? R.outlineColour : R.borderColour;
        // Strips: each pixel's shard id (unposed) and whether it lies on an outline or the
        // mosaic's grid (not moved by the pose, as the time path draws them), as runs of pixels
        // of one shard, on a line or not. Pixels no shard covers are set here.
        const double h = double(float(R.outline)) / 2, hb = double(float(R.border)) / 2; // the widths a Line stores
        std::vector<double> gridX, gridY; // the mosaic's grid lines, where its time path draws them
        for (int c = 1; c < R.cols; ++c) gridX.push_back(double(float(R.W * double(c) / R.cols)));
        for (int r = 1; r < R.rows; ++r) gridY.push_back(double(float(R.H * double(r) / R.rows)));
        auto onGrid = [&](double x, double y) {
            for (double lx : gridX)
                if (x > lx - hb && x <= lx + hb && y >= -hb && y <= R.H + hb) return true;
            for (double ly : gridY)
                if (y >= ly - hb && y < ly + hb && x >= -hb && x <= R.W + hb) return true;
            return false;
        };
        mStripSpans.resize(nStrips);
        std::atomic<bool> opaque{true};
        auto uncovered = [&](int s, int k, bool line, bool& allOpaque) {
            const std::size_t p = pixelOf(s, k);
            layer.colour[p] = line ? lc : Rgb{0, 0, 0};
            layer.opacity[p] = line ? 1.0f : 0.0f;
            layer.id[p] = 0;
            allOpaque = allOpaque && line;
        };
        // a run of the strip: a new one, or the last one grown
        auto extend = [&](std::vector<Span>& spans, int s, int k0, int k1, std::uint64_t id, const ShardAt* shard, bool line,
                          double t, bool merge) {
            if (merge && !spans.empty() && spans.back().k1 == k0 && spans.back().id == id && spans.back().line == line &&
                spans.back().shard == shard) {
                spans.back().k1 = k1;
                return;
            }
            Span sp;
            sp.id = id;
            sp.shard = shard;
            sp.line = line;
            sp.strip = s;
            sp.k0 = k0;
            sp.k1 = k1;
            sp.section = sectionOf(t);
            spans.push_back(sp);
        };
        // Unposed shards on strips of one time (lines fixed along them): x and y are monotone
        // along a strip (x(k) = a + (k + 0.5) d rounded), so each line's side value is too where
        // its two terms agree, and every test is a threshold that a strip crosses at most once.
        const bool byIntervals = R.identityPose && stripT && finite;
        tbb::parallel_for(tbb::blocked_range<int>(0, nStrips), [&](const tbb::blocked_range<int>& range) {
            bool allOpaque = true;
            // per k (0 .. len): the line bits that flip there, the outline and grid lines entered (+)
            // or left (-) there, and a bit for each k where something changes
            std::vector<std::uint64_t> flips(len + 1), marks(len / 64 + 1);
            std::vector<int> outlines(len + 1), grids(len + 1);
            auto mark = [&](int k) { marks[k >> 6] |= std::uint64_t(1) << (k & 63); };
            std::vector<double> xs, ys, ts;
            std::vector<std::uint64_t> ids;
            std::vector<std::uint8_t> in, on;
            std::vector<LineAt> own(L);
            for (int s = range.begin(); s != range.end(); ++s) {
                auto& spans = mStripSpans[s];
                spans.clear();
                if (!stripT) spans.reserve(len); // a run per pixel: no more room than that
                if (byIntervals) {
                    const LineAt* lines = stripLines(s);
                    const double t = pointOf(s, 0)[2] + R.timeShift;
                    auto X = [&](int k) { return pointOf(s, k)[0]; };
                    auto Y = [&](int k) { return pointOf(s, k)[1]; };
                    // in the frame: [f0, f1)
                    const double x0 = X(0), x1 = X(len - 1), y0 = Y(0), y1 = Y(len - 1);
                    auto xWhere = [&](auto test, double c) { return where(X, x0, x1, len, test, c); };
                    auto yWhere = [&](auto test, double c) { return where(Y, y0, y1, len, test, c); };
                    int f0 = 0, f1 = len;
                    auto clip = [&](std::pair<int, int> r) { f0 = std::max(f0, r.first), f1 = std::min(f1, r.second); };
                    clip(xWhere([](double x) { return x >= 0; }, 0));
                    clip(xWhere([&](double x) { return x <= R.W; }, R.W));
                    clip(yWhere([](double y) { return y >= 0; }, 0));
                    clip(yWhere([&](double y) { return y <= R.H; }, R.H));
                    if (f0 > f1) f1 = f0;
                    for (std::size_t m = 0; m < L; ++m) {
                        const LineAt& l = lines[m];
                        const std::uint64_t bit = std::uint64_t(1) << m;
                        auto side = [&](int k) { const Vec3 P = pointOf(s, k); return sideOf(l, P[0], P[1]); };
                        // side = dx (y - cy) - dy (x - cx)
                        const bool lineFinite = std::isfinite(l[0]) && std::isfinite(l[1]);
                        if (lineFinite && sumDirection(-l[3], l[2], dir) != 2) {
                            const double s0 = side(0), s1 = side(len - 1);
                            const auto pos = where(side, s0, s1, len, [](double a) { return a > 0; }, 0);
                            if (pos.first < pos.second) {
                                flips[pos.first] ^= bit;
                                flips[pos.second] ^= bit;
                                mark(pos.first);
                                mark(pos.second);
                            }
                            if (h > 0) {
                                const auto lo = where(side, s0, s1, len, [&](double a) { return a >= -h; }, -h);
                                const auto hi = where(side, s0, s1, len, [&](double a) { return a < h; }, h);
                                const int a = std::max(lo.first, hi.first), b = std::min(lo.second, hi.second);
                                if (a < b) {
                                    ++outlines[a];
                                    --outlines[b];
                                    mark(a);
                                    mark(b);
                                }
                            }
                        } else { // pixel by pixel
                            bool wasPos = false, wasOn = false;
                            for (int k = 0; k < len; ++k) {
                                const double a = side(k);
                                const bool isPos = a > 0, isOn = h > 0 && a >= -h && a < h;
                                if (isPos != wasPos) flips[k] ^= bit, mark(k);
                                if (isOn != wasOn) outlines[k] += isOn ? 1 : -1, mark(k);
                                wasPos = isPos;
                                wasOn = isOn;
                            }
                        }
                    }
                    if (hb > 0) {
                        auto grid = [&](auto a, auto b, auto c, auto d) {
                            int g0 = 0, g1 = len;
                            for (const auto& r : {a, b, c, d}) g0 = std::max(g0, r.first), g1 = std::min(g1, r.second);
                            if (g0 < g1) {
                                ++grids[g0];
                                --grids[g1];
                                mark(g0);
                                mark(g1);
                            }
                        };
                        for (double lx : gridX)
                            grid(xWhere([&](double x) { return x > lx - hb; }, lx - hb),
                                 xWhere([&](double x) { return x <= lx + hb; }, lx + hb),
                                 yWhere([&](double y) { return y >= -hb; }, -hb),
                                 yWhere([&](double y) { return y <= R.H + hb; }, R.H + hb));
                        for (double ly : gridY)
                            grid(yWhere([&](double y) { return y >= ly - hb; }, ly - hb),
                                 yWhere([&](double y) { return y < ly + hb; }, ly + hb),
                                 xWhere([&](double x) { return x >= -hb; }, -hb),
                                 xWhere([&](double x) { return x <= R.W + hb; }, R.W + hb));
                    }
                    // the strip's runs: one shard, on a line or not, from one change to the next
                    mark(0);
                    mark(f0);
                    mark(f1);
                    std::uint64_t id = 0, runId = 0;
                    int outline = 0, grid = 0, start = 0;
                    bool runLine = false, runIn = false;
                    auto run = [&](int end) {
                        if (runIn) extend(spans, s, start, end, runId, nullptr, runLine, t, true);
                        else
                            for (int q = start; q < end; ++q) uncovered(s, q, runLine, allOpaque);
                    };
                    for (std::size_t w = 0; w < marks.size(); ++w)
                        for (std::uint64_t bits = marks[w]; bits; bits &= bits - 1) {
                            const int k = int(w * 64) + __builtin_ctzll(bits);
                            id ^= flips[k];
                            outline += outlines[k];
                            grid += grids[k];
                            flips[k] = 0;
                            outlines[k] = grids[k] = 0;
                            if (k == len) break;
                            const bool in = k >= f0 && k < f1, line = (in && outline > 0) || grid > 0;
                            if (k == 0 || id != runId || line != runLine || in != runIn) {
                                if (k > 0) run(k);
                                start = k;
                                runId = id;
                                runLine = line;
                                runIn = in;
                            }
                        }
                    std::fill(marks.begin(), marks.end(), 0);
                    run(len);
                    continue;
                }
                // Pixel by pixel: the lines at each pixel's own t, or posed shards.
                xs.resize(len);
                ys.resize(len);
                ts.resize(len);
                ids.assign(len, 0);
                in.resize(len);
                on.assign(len, 0);
                for (int k = 0; k < len; ++k) {
                    const Vec3 P = pointOf(s, k);
                    xs[k] = P[0];
                    ys[k] = P[1];
                    ts[k] = P[2] + R.timeShift;
                    in[k] = inFrame(P[0], P[1]);
                    if (!in[k]) continue;
                    const LineAt* lines = stripLines(s);
                    if (lineSets == 0) {
                        linesAt(*R.lines, ts[k], own.data());
                        lines = own.data();
                    }
                    for (std::size_t m = 0; m < L; ++m) {
                        const double a = sideOf(lines[m], xs[k], ys[k]);
                        if (a > 0) ids[k] |= std::uint64_t(1) << m;
                        on[k] |= a >= -h && a < h;
                    }
                }
                for (int k = 0; k < len; ++k) {
                    const bool line = (in[k] && on[k] && h > 0) || (hb > 0 && onGrid(xs[k], ys[k]));
                    if (R.identityPose) {
                        if (in[k]) extend(spans, s, k, k + 1, ids[k], nullptr, line, ts[k], stripT);
                        else uncovered(s, k, line, allOpaque);
                        continue;
                    }
                    // the shard that shows at the pixel: the last whose posed cross-section holds it
                    const double t = ts[k];
                    const LineAt* lines = stripLines(s);
                    if (lineSets == 0) {
                        linesAt(*R.lines, t, own.data());
                        lines = own.data();
                    }
                    const ShardAt* hit = nullptr;
                    for (const auto& sh : mShards[sectionOf(t)]) {
                        double ox, oy;
                        sh.pose.invert(xs[k], ys[k], ox, oy);
                        if (inFrame(ox, oy) && idAt(lines, L, ox, oy) == sh.info.id) hit = &sh;
                    }
                    if (hit) extend(spans, s, k, k + 1, hit->info.id, hit, line, t, stripT);
                    else uncovered(s, k, line, allOpaque);
                }
            }
            if (!allOpaque) opaque = false;
        });
        // All runs in strip order.
        mSpans.clear();
        for (auto& v : mStripSpans)
            for (Span& sp : v) mSpans.push_back(&sp);
        // Unposed: the cross-sections of only the shards some pixel shows (solids::shardAt's
        // faces, on the lines evaluated once per section).
        if (R.identityPose) {
            mWanted.resize(sections);
            for (auto& w : mWanted) w.clear();
            for (const Span* sp : mSpans) {
                auto& w = mWanted[sp->section];
                if (w.empty() || w.back() != sp->id) w.push_back(sp->id);
            }
            tbb::parallel_for(0, sections, [&](int s) {
                auto& w = mWanted[s];
                mShards[s].clear();
                if (w.empty()) return;
                std::sort(w.begin(), w.end());
                w.erase(std::unique(w.begin(), w.end()), w.end());
                std::vector<LineAt> ls(L);
                linesAt(*R.lines, sectionT(s), ls.data());
                ShardClipper clip;
                for (std::uint64_t id : w)
                    if (clip.clip(ls.data(), L, R.W, R.H, id)) {
                        const auto c = centroid(clip.vertices());
                        mShards[s].push_back(shardAt({id, c[0], c[1], clip.area()}, R));
                    }
            });
        }
        const int FW = windows[0].source->width(), FH = windows[0].source->height();
        // The point a run's pixel k reads: the texel of the video and of the modulation texture.
        auto texelOf = [&](const Span& sp, int k, double& u, double& v, double& mu, double& mv) {
            const Vec3 P = pointOf(sp.strip, k);
            double qx = P[0], qy = P[1];
            if (!R.identityPose) sp.shard->pose.invert(P[0], P[1], qx, qy);
            if (sp.shard) {
                const auto& M = sp.shard->map;
                u = M[0] * qx + M[1] * qy + M[2];
                v = M[3] * qx + M[4] * qy + M[5];
                mu = qx - sp.shard->info.cx + 32;
                mv = qy - sp.shard->info.cy + 32;
            } else {
                const ShardLook look = R.look({sp.id, 0, 0, 0}); // a look is a function of the id and area only
                const auto M = zoomAbout({qx, qy}, look.zoom, look.angle);
                u = M[0] * qx + M[1] * qy + M[2];
                v = M[3] * qx + M[4] * qy + M[5];
                mu = qx - qx + 32;
                mv = qy - qy + 32;
            }
            if (R.colourBy) { // a field's value at the index-space point itself: voxel i's centre is texel i + 0.5
                u += 0.5;
                v += 0.5;
            }
        };
        // Each run's shard (unposed: null where the section has none: a sliver the arrangement
        // dropped, or one absent at the rounded t; each pixel then maps about its own point),
        // the frames it reads and the box of texels it touches (from its ends where the texel
        // map is monotone along the strip).
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mSpans.size(), 64), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t q = r.begin(); q != r.end(); ++q) {
                Span& sp = *mSpans[q];
                if (R.identityPose) {
                    const auto& shards = mShards[sp.section];
                    const auto it = std::lower_bound(shards.begin(), shards.end(), sp.id,
                                                     [](const ShardAt& a, std::uint64_t v) { return a.info.id < v; });
                    if (it != shards.end() && it->info.id == sp.id) sp.shard = &*it;
                }
                const ShardLook look = sp.shard ? sp.shard->look : R.look({sp.id, 0, 0, 0});
                const double t = pointOf(sp.strip, sp.k0)[2] + R.timeShift; // constant along the run
                const double centre = std::clamp(std::round(t), 0.0, double(D - 1));
                const double N = windows[look.source].ring;
                const double lo = std::max(0.0, centre - N), hi = std::min(double(D - 1), centre + N);
                const double time = t + look.offset, f0 = std::floor(time), w = time - f0;
                sp.a = int(std::clamp(f0, lo, hi));
                if (w > 1e-6) {
                    sp.b = int(std::clamp(f0 + 1, lo, hi));
                    sp.mix = float(w);
                }
                sp.source = std::uint8_t(look.source);
                std::array<int, 4> b{1 << 30, 1 << 30, -1, -1};
                auto grow = [&](int k) {
                    double u, v, mu, mv;
                    texelOf(sp, k, u, v, mu, mv);
                    int x0, x1, y0, y1;
                    float ax, ay;
                    texelPair(u, FW, x0, x1, ax);
                    texelPair(v, FH, y0, y1, ay);
                    b = {std::min(b[0], x0), std::min(b[1], y0), std::max(b[2], x1), std::max(b[3], y1)};
                };
                if (sp.shard && R.identityPose && monotone(sp.shard->map[0], sp.shard->map[1], dir) &&
                    monotone(sp.shard->map[3], sp.shard->map[4], dir)) {
                    grow(sp.k0);
                    grow(sp.k1 - 1);
                } else {
                    for (int k = sp.k0; k < sp.k1; ++k) grow(k);
                }
                sp.box = b;
            }
        });
        if (opaque) layer.opacity.clear();
        // Colour: per source, the runs by their first frame, frames read in increasing order,
        // each once, and of each only the box of texels its pixels touch. The runs of frame f are
        // coloured (in parallel) once f and f + 1 are read, while the next frames are read.
        for (int src = 0; src < nWindows; ++src) {
            FrameWindow& win = windows[src];
            int amin = 1 << 30, amax = -1;
            for (const Span* sp : mSpans)
                if (sp->source == src) amin = std::min(amin, sp->a), amax = std::max(amax, sp->a);
            if (amax < 0) continue;
            const std::size_t frames = std::size_t(amax - amin) + 2;
            std::vector<std::size_t> start(frames, 0);
            std::vector<char> needsNext(frames - 1, 0);
            std::vector<std::array<int, 4>> box(frames, {1 << 30, 1 << 30, -1, -1}); // x0, y0, x1, y1 (inclusive)
            auto grow = [&](std::size_t f, const std::array<int, 4>& s) {
                auto& b = box[f];
                b = {std::min(b[0], s[0]), std::min(b[1], s[1]), std::max(b[2], s[2]), std::max(b[3], s[3])};
            };
            for (const Span* sp : mSpans) {
                if (sp->source != src) continue;
                ++start[sp->a - amin + 1];
                grow(sp->a - amin, sp->box);
                if (sp->b > sp->a) {
                    needsNext[sp->a - amin] = 1;
                    grow(sp->a - amin + 1, sp->box);
                }
            }
            for (std::size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
            mOrder.resize(start.back());
            {
                std::vector<std::size_t> fill(start.begin(), start.end() - 1);
                for (std::size_t q = 0; q < mSpans.size(); ++q)
                    if (mSpans[q]->source == src) mOrder[fill[mSpans[q]->a - amin]++] = std::uint32_t(q);
            }
            // The frames' regions, held until the runs that read them are coloured: at most a
            // ring's worth of texels (2N + 1 frames) at a time, besides the frame a batch carries on.
            if (mRegions.size() < frames) mRegions.resize(frames);
            const double budget = double(2 * win.ring + 1) * FW * FH;
            tbb::task_group colouring;
            double held = 0;
            int firstHeld = amin;
            auto read = [&](int f) {
                FrameRegion& r = mRegions[f - amin];
                const auto& b = box[f - amin];
                r.frame = f;
                r.x0 = b[0];
                r.y0 = b[1];
                r.x1 = b[2] + 1;
                r.y1 = b[3] + 1;
                win.source->readRegion(f, r.x0, r.y0, r.x1, r.y1, r.data);
                held += double(r.x1 - r.x0) * (r.y1 - r.y0);
            };
            auto colour = [&](int f) { // the runs whose first frame is f
                const std::size_t b0 = start[f - amin], b1 = start[f - amin + 1];
                if (b0 == b1) return;
                const FrameRegion* A = &mRegions[f - amin];
                const FrameRegion* B = needsNext[f - amin] ? &mRegions[f + 1 - amin] : nullptr;
                colouring.run([&, A, B, b0, b1] {
                    tbb::parallel_for(tbb::blocked_range<std::size_t>(b0, b1, 4), [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t o = r.begin(); o != r.end(); ++o) colourSpan(*mSpans[mOrder[o]], *A, B, R, FW, FH, texelOf, pixelOf, lc, layer);
                    });
                });
            };
            try {
                for (int f = amin; f <= amax + 1; ++f) {
                    const bool wanted = (f <= amax && start[f - amin] != start[f - amin + 1]) || (f > amin && needsNext[f - 1 - amin]);
                    if (wanted) {
                        if (held > budget && f - 1 > firstHeld) { // colour what is read, then let those regions go
                            colouring.wait();
                            for (int e = firstHeld; e < f - 1; ++e) std::vector<float>().swap(mRegions[e - amin].data);
                            held = double(mRegions[f - 1 - amin].data.size()) / 3;
                            firstHeld = f - 1;
                        }
                        read(f);
                    }
                    if (f > amin) colour(f - 1); // f - 1 and, if its runs need it, f are read
                }
            } catch (...) {
                colouring.cancel();
                colouring.wait();
                throw;
            }
            colouring.wait();
            double kept = 0; // keep no more than a ring's worth of buffers for the next plane
            for (const auto& r : mRegions) kept += double(r.data.capacity()) / 3;
            if (kept > budget)
                for (auto& r : mRegions) std::vector<float>().swap(r.data);
        }
        out = DrawList{};
        out.width = PW;
        out.height = PH;
        out.background = background;
        out.layers.emplace_back(std::move(layer));
    }

private:
    /// A run of one strip's pixels k0 .. k1 - 1 that show one shard at one time.
    struct Span {
        std::uint64_t id = 0;
        const ShardAt* shard = nullptr; ///< null: absent from the section (unposed only)
        int strip = 0, k0 = 0, k1 = 0, section = 0;
        int a = -1, b = -1; ///< frames around the time it reads (b: -1 or a + 1)
        float mix = 0;
        std::uint8_t source = 0;
        bool line = false;      ///< on an outline or the grid: drawn in its colour
        std::array<int, 4> box; ///< texels it touches: x0, y0, x1, y1 (inclusive)
    };
    static int sgn(double v) { return v > 0 ? 1 : v < 0 ? -1 : 0; }
    /// The direction of a x + b y (a, b constant; x, y moving as `dir` says) along a strip, when
    /// both terms agree (rounding is monotone, so the rounded sum is monotone too); 2 otherwise.
    static int sumDirection(double a, double b, std::array<int, 2> dir)
    {
        if (dir[0] == 3 || dir[1] == 3) return 2;
        const int dA = dir[0] == 0 || a == 0 ? 0 : dir[0] == 2 || !std::isfinite(a) ? 2 : sgn(a) * dir[0];
        const int dB = dir[1] == 0 || b == 0 ? 0 : dir[1] == 2 || !std::isfinite(b) ? 2 : sgn(b) * dir[1];
        if (dA == 2 || dB == 2 || (dA != 0 && dB != 0 && dA != dB)) return 2;
        return dA != 0 ? dA : dB;
    }
    static bool monotone(double a, double b, std::array<int, 2> dir) { return sumDirection(a, b, dir) != 2; }

    /// [a, b): the k in 0 .. len - 1 where test(f(k)) holds, for f monotone along k and test a
    /// threshold at c (so that it changes at most once); f0, f1: f at the ends. A guess from
    /// them, then bisection.
    template <typename F, typename Test>
    static std::pair<int, int> where(const F& f, double f0, double f1, int len, const Test& test, double c)
    {
        const bool p0 = test(f0);
        if (test(f1) == p0) return p0 ? std::pair<int, int>{0, len} : std::pair<int, int>{0, 0};
        int lo = 0, hi = len - 1; // test holds as at 0 at lo, not at hi: the change is at some k in (lo, hi]
        auto probe = [&](int m) {
            if (test(f(m)) == p0) lo = m;
            else hi = m;
        };
        const double g = (c - f0) / (f1 - f0) * (len - 1);
        if (std::isfinite(g) && hi - lo > 1) {
            const int m = int(std::clamp(std::ceil(g), double(lo + 1), double(hi - 1)));
            probe(m);
            if (hi == m && m - 1 > lo) probe(m - 1);
            else if (lo == m && m + 1 < hi) probe(m + 1);
        }
        while (hi - lo > 1) probe(lo + (hi - lo) / 2);
        return p0 ? std::pair<int, int>{0, hi} : std::pair<int, int>{hi, len};
    }

    /// One run's pixels: the video at each pixel's texel (frames A and, blended, B), the
    /// saturation and modulation; the outline's or grid's colour on their lines.
    template <typename TexelOf, typename PixelOf>
    static void colourSpan(const Span& sp, const FrameRegion& A, const FrameRegion* B, const CutRules& R, int FW, int FH,
                           const TexelOf& texelOf, const PixelOf& pixelOf, Rgb lc, PixelLayer& layer)
    {
        const std::uint32_t id = std::uint32_t(sp.id & 0xffffffu) + 1;
        const bool opacity = !layer.opacity.empty();
        for (int k = sp.k0; k < sp.k1; ++k) {
            const std::size_t p = pixelOf(sp.strip, k);
            layer.id[p] = id;
            if (opacity) layer.opacity[p] = 1;
            if (sp.line) {
                layer.colour[p] = lc;
                continue;
            }
            double u, v, mu, mv;
            texelOf(sp, k, u, v, mu, mv);
            float c[3];
            sampleRegions(A, sp.b > sp.a ? B : nullptr, sp.mix, FW, FH, u, v, c);
            Rgb o{c[0], c[1], c[2]};
            if (R.colourBy) {
                const auto m = R.colourBy->linear(c[0]);
                o = {float(m[0]), float(m[1]), float(m[2])};
            }
            if (R.saturation != 1) o = saturate(o, R.saturation);
            if (R.modulate) {
                float m[3];
                sampleBilinear<true>(*R.modulate, mu, mv, m, 3);
                const float f = 1 - R.modStrength + R.modStrength * m[0];
                for (float& x : o) x *= f;
            }
            layer.colour[p] = o;
        }
    }

    static ShardAt shardAt(const ShardInfo& info, const CutRules& R)
    {
        ShardAt a;
        a.info = info;
        a.look = R.look(info);
        a.map = zoomAbout({info.cx, info.cy}, a.look.zoom, a.look.angle);
        if (!R.identityPose) a.pose = R.pose(info.id);
        return a;
    }
    std::vector<std::vector<ShardAt>> mShards;
    std::vector<std::vector<std::uint64_t>> mWanted;
    std::vector<LineAt> mLines;
    std::vector<std::vector<Span>> mStripSpans;
    std::vector<Vec3> mAlongU, mAlongV;
    std::vector<Span*> mSpans; ///< the runs of all strips, in strip order
    std::vector<std::uint32_t> mOrder;
    std::vector<FrameRegion> mRegions;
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
        // data.colour: the scene's frames hold the field's value (the pipeline streams them
        // from the field), mapped per pixel after sampling; every plane is then cut per pixel
        mColourBy = givenColour(p, "shards");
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
        cut(plane, out);
    }

    /// The cut by any plane, per pixel (ShardCut).
    void cut(const volume::SliceGeometry& plane, DrawList& out)
    {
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
        R.colourBy = mColourBy.get();
        FrameWindow* w = windows();
        mCut.draw(plane, R, w, mRingB ? 2 : 1, {0, 0, 0}, out);
    }

    void frameAtTime(double tBase, double T, DrawList& d) override
    {
        (void)T;
        if (mColourBy) { // a value per texel: mapped after sampling, so the time plane is cut per pixel too
            volume::SliceGeometry g;
            g.origin = {-0.5, -0.5, tBase};
            g.du = {1, 0, 0};
            g.dv = {0, 1, 0};
            g.width = mW;
            g.height = mH;
            return cut(g, d);
        }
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
    std::unique_ptr<TransferFunction> mColourBy; ///< data.colour (null: off)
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
