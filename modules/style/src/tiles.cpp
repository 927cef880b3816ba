// Abstract tiles (Klein et al. 2002, section 4.4, @cite klein2002): the kd-tree cells of one
// depth filled with their mean colour, with dividing lines; a fractional depth blends the
// next level's cells (and their dividing lines) over their parents, so that moving between
// depths never pops.
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

namespace cubist::style::detail {

namespace {

using Rect = std::array<double, 4>; // x0, y0, x1, y1

std::string fmtNumber(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

class Tiles final : public Style {
public:
    const char* name() const override { return "tiles"; }
    Tiles(const StyleParams& p, const Scene& s) : mP(p.tiles), mTime(p.time), mTransform(p.transform), mW(s.width), mH(s.height)
    {
        if (!s.solids || s.solids->empty())
            throw ValueError(solidsPrefix(s) + "tiles style: zero solids (expected kd-tree solids from cubist grow --kind kdtree)");
        for (std::size_t i = 0; i < s.solids->size(); ++i) {
            const auto& so = (*s.solids)[i];
            if (so.kind != solids::SolidKind::KdCell) continue;
            if (so.id < 2 || so.id >= (std::uint64_t(1) << 17))
                throw ValueError(solidsPrefix(s) + "tiles style: kd-tree cell id " + std::to_string(so.id) + " is outside 2..2^17-1");
            if (mCells.size() <= so.id) mCells.resize(so.id + 1, nullptr), mIndex.resize(so.id + 1, 0);
            mCells[so.id] = &so;
            mIndex[so.id] = std::uint32_t(i) + 1;
        }
        if (mCells.empty()) throw ValueError(solidsPrefix(s) + "tiles style needs kd-tree solids; the solids have none (cubist grow --kind kdtree)");
        // the deepest complete level: every cell of it and a cut for each of its parents
        mMaxDepth = 0;
        for (int d = 1; d <= 16; ++d) {
            bool ok = (std::size_t(1) << (d + 1)) <= mCells.size();
            for (std::size_t n = std::size_t(1) << d; ok && n < (std::size_t(1) << (d + 1)); ++n)
                ok = mCells[n] && mCells[n]->hasTrack("r") && mCells[n]->hasTrack("g") && mCells[n]->hasTrack("b") &&
                     (n < 4 || mCells[n / 2]->hasTrack("cut"));
            if (!ok) break;
            mMaxDepth = d;
        }
        if (mMaxDepth == 0 || !mCells[2]->hasTrack("r"))
            throw ValueError(solidsPrefix(s) + "tiles style: the kd-tree solids have no complete level with colour tracks r, g, b");
        double deepest = mP.depth;
        for (const auto& k : mP.depthKeys) deepest = std::max(deepest, k[1]);
        if (deepest > mMaxDepth)
            throw ValueError(solidsPrefix(s) + "tiles.depth = " + fmtNumber(deepest) + " but the kd-tree solids have depth " +
                             std::to_string(mMaxDepth) + " (grow with --depth " + std::to_string(int(std::ceil(deepest))) + ")");
    }

    DrawList frame(double T) override
    {
        DrawList d;
        d.width = mW;
        d.height = mH;
        d.background = mP.lineColour;
        const double t = mTime.at(T) + mTransform.timeShift;
        const double depth = std::clamp(mP.depthAt(T), 0.0, double(mMaxDepth));
        const int d0 = int(std::floor(depth));
        const double f = d0 < mMaxDepth ? depth - d0 : 0.0;
        const int levels = f > 0 ? d0 + 1 : d0;
        // Rectangles of every node down to `levels`, from the root's frame and the cut tracks,
        // so that children share their parent's cut exactly. Depth 0 is one tile, the whole
        // frame, coloured from the two cells of level 1: their rectangles are made too.
        const int rectLevels = std::max(levels, 1);
        const std::size_t nodes = std::size_t(1) << (rectLevels + 1);
        mRects.resize(nodes);
        mRects[1] = {0, 0, double(mW), double(mH)};
        LineLayer solidLines, fadeLines;
        for (std::size_t n = 1; n < (std::size_t(1) << rectLevels); ++n) {
            const int level = int(std::log2(double(n)));
            const int axis = level % 2;
            const Rect& r = mRects[n];
            // the root is not stored: its cut is the right edge of its first child
            const double raw = n == 1 ? mCells[2]->track("x1").at(t) : mCells[n]->track("cut").at(t);
            const double c = std::clamp(raw, r[axis], r[axis + 2]);
            Rect a = r, b = r;
            a[axis + 2] = c;
            b[axis] = c;
            mRects[2 * n] = a;
            mRects[2 * n + 1] = b;
            if (mP.lineWidth > 0 && level < levels) { // no dividing line at depth 0
                Line l;
                if (axis == 0)
                    l = {float(c), float(r[1]), float(c), float(r[3]), float(mP.lineWidth), mP.lineColour, 1};
                else
                    l = {float(r[0]), float(c), float(r[2]), float(c), float(mP.lineWidth), mP.lineColour, 1};
                if (level < d0)
                    solidLines.lines.push_back(l);
                else {
                    l.opacity = float(f);
                    fadeLines.lines.push_back(l);
                }
            }
        }
        d.layers.emplace_back(level(d0, t, 1.0f));
        if (f > 0) d.layers.emplace_back(level(d0 + 1, t, float(f)));
        if (!solidLines.lines.empty()) d.layers.emplace_back(std::move(solidLines));
        if (!fadeLines.lines.empty()) d.layers.emplace_back(std::move(fadeLines));
        return d;
    }

private:
    PolygonLayer level(int lv, double t, float opacity) const
    {
        PolygonLayer layer;
        if (lv == 0) { // the whole frame: the area-weighted mean of the two halves
            const Rect& a = mRects[2];
            const Rect& b = mRects[3];
            const double wa = (a[2] - a[0]) * (a[3] - a[1]), wb = (b[2] - b[0]) * (b[3] - b[1]);
            Rgb c;
            const char* ch[3] = {"r", "g", "b"};
            for (int k = 0; k < 3; ++k)
                c[k] = float((wa * mCells[2]->track(ch[k]).at(t) + wb * mCells[3]->track(ch[k]).at(t)) / (wa + wb));
            layer.polygons.push_back(rect({0, 0, double(mW), double(mH)}, saturate(c, mP.saturation), opacity, 0));
            return layer;
        }
        for (std::size_t n = std::size_t(1) << lv; n < (std::size_t(1) << (lv + 1)); ++n) {
            const auto& so = *mCells[n];
            const Rgb c{float(so.track("r").at(t)), float(so.track("g").at(t)), float(so.track("b").at(t))};
            Polygon p = rect(mRects[n], saturate(c, mP.saturation), opacity, mIndex[n]);
            transform(p, poseOf(mTransform, n, mW, mH));
            layer.polygons.push_back(std::move(p));
        }
        return layer;
    }

    /// [x0, x1) x [y0, y1): inclusive on the low sides, strict on the high ones, so that
    /// neighbours that share a cut cover each pixel once.
    static Polygon rect(const Rect& r, const Rgb& c, float opacity, std::uint32_t id)
    {
        Polygon p;
        p.vertices = {{r[0], r[1]}, {r[2], r[1]}, {r[2], r[3]}, {r[0], r[3]}};
        p.planes = {{1, 0, -r[0], true}, {-1, 0, r[2], false}, {0, 1, -r[1], true}, {0, -1, r[3], false}};
        p.colour = c;
        p.opacity = opacity;
        p.id = id;
        return p;
    }

    TileParams mP;
    TimeParams mTime;
    TransformParams mTransform;
    int mW, mH;
    std::vector<const solids::Solid*> mCells;
    std::vector<std::uint32_t> mIndex;
    int mMaxDepth = 0;
    std::vector<Rect> mRects;
};

} // namespace

std::unique_ptr<Style> makeTiles(const StyleParams& p, const Scene& s) { return std::make_unique<Tiles>(p, s); }

} // namespace cubist::style::detail
