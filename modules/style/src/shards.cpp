// Shards and Hockney-like mosaics (Klein et al. 2002, section 4.3, @cite klein2002): the
// cross-sections of the cutting surfaces at t, each textured from the video with its own zoom,
// time offset and, optionally, a second video or a multiplying texture.
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>
#include <cubist/draw/brushes.h>
#include <cubist/style/ring.h>

#include <algorithm>
#include <cmath>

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
        d.width = mW;
        d.height = mH;
        d.background = {0, 0, 0};
        const double t = mTime.at(T) + mTransform.timeShift;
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
        return d;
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
        d.width = mW;
        d.height = mH;
        d.background = mP.borderColour;
        const double t = mTime.at(T) + mTransform.timeShift;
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
        return d;
    }

private:
    MosaicParams mP;
    TimeParams mTime;
    TransformParams mTransform;
    int mW, mH;
    std::vector<CuttingSurface> mLines;
    std::unique_ptr<FrameRing> mRing;
};

} // namespace

std::unique_ptr<Style> makeShards(const StyleParams& p, const Scene& s) { return std::make_unique<Shards>(p, s); }
std::unique_ptr<Style> makeMosaic(const StyleParams& p, const Scene& s) { return std::make_unique<Mosaic>(p, s); }

} // namespace cubist::style::detail
