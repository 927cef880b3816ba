// Abstract tiles (Klein et al. 2002, section 4.4, @cite klein2002): the kd-tree cells of one
// depth filled with their mean colour, with dividing lines; a fractional depth blends the
// next level's cells (and their dividing lines) over their parents, so that moving between
// depths never pops.
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <variant>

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
        // the tracks a cut by a plane reads per pixel, found once
        mTracks.resize(std::size_t(1) << (mMaxDepth + 1));
        for (std::size_t n = 2; n < mTracks.size(); ++n) {
            auto& k = mTracks[n];
            k = {&mCells[n]->track("r"), &mCells[n]->track("g"), &mCells[n]->track("b"), nullptr};
            if (n < (std::size_t(1) << mMaxDepth)) k[3] = &mCells[n]->track("cut");
        }
        if (mCells[2]->hasTrack("x1")) mTracks[1][3] = &mCells[2]->track("x1");
        // one layout for all of them (kd-tree cells are fitted on one): one set of basis weights per t
        const solids::Track* first = mTracks[1][3] ? mTracks[1][3] : mTracks[2][0];
        mLayout = first->layout;
        mShared = true;
        for (std::size_t n = 1; n < mTracks.size(); ++n)
            for (const solids::Track* k : mTracks[n])
                if (k && !(k->layout == mLayout && k->control.size() == std::size_t(mLayout.count()))) mShared = false;
        double deepest = mP.depth;
        for (const auto& k : mP.depthKeys) deepest = std::max(deepest, k[1]);
        if (deepest > mMaxDepth)
            throw ValueError(solidsPrefix(s) + "tiles.depth = " + fmtNumber(deepest) + " but the kd-tree solids have depth " +
                             std::to_string(mMaxDepth) + " (grow with --depth " + std::to_string(int(std::ceil(deepest))) + ")");
    }

    DrawList frame(double T) override
    {
        DrawList d;
        frameAtTime(mTime.at(T), T, d);
        return d;
    }

    /// Any plane: each pixel's point (x, y, t) descends the kd-tree (the cells' rectangles and
    /// cuts at that t) to its cell at the style's depth; the dividing lines are the cuts of the
    /// point's ancestors, lineWidth voxels wide along x or y at t.
    void frame(const volume::SliceGeometry& g, double T, DrawList& out) override
    {
        if (g.width < 1 || g.height < 1)
            throw ValueError(std::string(name()) + " style: a cutting plane of " + std::to_string(g.width) + "x" +
                             std::to_string(g.height) + " pixels (expected at least 1x1)");
        double tp = 0;
        if (isTimePlane(g, mW, mH, tp)) return frameAtTime(tp, T, out);
        cutPlane(g, T, out);
    }

    void frameAtTime(double tBase, double T, DrawList& d) override
    {
        d = DrawList{};
        d.width = mW;
        d.height = mH;
        d.background = mP.lineColour;
        const double t = tBase + mTransform.timeShift;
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
    }

private:
    /// The tracks at one t: Track::at's value, from basis weights computed once for every
    /// track when they share a layout.
    struct At {
        double t;
        bool shared;
        solids::BasisWeights w;
        double operator()(const solids::Track& k) const
        {
            return shared ? std::clamp(w.apply(k.control.data()), k.lo, k.hi) : k.at(t);
        }
    };
    At at(double t) const
    {
        At a{t, mShared, {}};
        if (mShared) a.w = mLayout.weights(t);
        return a;
    }

    /// Rectangles of every node below 2^(rectLevels + 1) at t, as frameAtTime makes them.
    void rectsAt(const At& t, int rectLevels, Rect* r) const
    {
        r[1] = {0, 0, double(mW), double(mH)};
        for (std::size_t n = 1; n < (std::size_t(1) << rectLevels); ++n) {
            const int axis = int(std::log2(double(n))) % 2;
            const double c = std::clamp(cutRaw(n, t), r[n][axis], r[n][axis + 2]);
            r[2 * n] = r[n];
            r[2 * n + 1] = r[n];
            r[2 * n][axis + 2] = c;
            r[2 * n + 1][axis] = c;
        }
    }
    double cutRaw(std::size_t n, const At& t) const
    {
        return mTracks[n][3] ? t(*mTracks[n][3]) : mCells[2]->track("x1").at(t.t); // the latter throws, naming it
    }
    Rgb cellColour(std::size_t n, const At& t) const
    {
        const auto& k = mTracks[n];
        return saturate({float(t(*k[0])), float(t(*k[1])), float(t(*k[2]))}, mP.saturation);
    }

    void cutPlane(const volume::SliceGeometry& g, double T, DrawList& out)
    {
        const int PW = g.width, PH = g.height;
        const std::size_t np = std::size_t(PW) * PH;
        const double depth = std::clamp(mP.depthAt(T), 0.0, double(mMaxDepth));
        const int d0 = int(std::floor(depth));
        const double f = d0 < mMaxDepth ? depth - d0 : 0.0;
        const int levels = f > 0 ? d0 + 1 : d0;
        const int rectLevels = std::max(levels, 1);
        const std::size_t nodes = std::size_t(1) << (rectLevels + 1);
        const bool posed = !mTransform.identity();
        // Where t is constant along rows or columns, the rectangles once per row or column.
        enum { Column, Row, General } mode = g.dv[2] == 0 ? Column : g.du[2] == 0 ? Row : General;
        const int sections = mode == Column ? PW : mode == Row ? PH : 0;
        mSecRects.resize(std::size_t(sections) * nodes);
        tbb::parallel_for(0, sections, [&](int s) {
            const Vec3 P = mode == Column ? g.pixelCenter(s, 0) : g.pixelCenter(0, s);
            rectsAt(at(P[2] + mTransform.timeShift), rectLevels, &mSecRects[std::size_t(s) * nodes]);
        });
        std::vector<Pose> poses;
        if (posed)
            for (std::size_t n = 0; n < nodes; ++n) poses.push_back(poseOf(mTransform, n, mW, mH));
        // the previous frame's buffers when `out` holds them: every pixel is written below
        PixelLayer layer;
        if (!out.layers.empty())
            if (auto* old = std::get_if<PixelLayer>(&out.layers.front())) layer = std::move(*old);
        layer.colour.resize(np);
        layer.opacity.resize(np);
        layer.id.resize(np);
        const double h = double(float(mP.lineWidth)) / 2; // the width a Line stores
        const float ff = float(f);
        tbb::parallel_for(0, PH, [&](int j) {
            std::vector<Rect> own(posed && mode == General ? nodes : 0);
            for (int i = 0; i < PW; ++i) {
                const Vec3 P = g.pixelCenter(i, j);
                const double x = P[0], y = P[1];
                const At t = at(P[2] + mTransform.timeShift);
                const Rect* rects = mode == Column ? &mSecRects[std::size_t(i) * nodes]
                                    : mode == Row  ? &mSecRects[std::size_t(j) * nodes]
                                                   : nullptr;
                if (posed && !rects) {
                    rectsAt(t, rectLevels, own.data());
                    rects = own.data();
                }
                const bool inFrame = x >= 0 && x < mW && y >= 0 && y < mH;
                // descent: the cell at d0 and d0 + 1, and the lines of the ancestors' cuts
                std::size_t n = 1, n0 = 1, n1 = 0;
                Rect r{0, 0, double(mW), double(mH)}, ra{}, rb{};
                bool solid = false, fade = false;
                for (int level = 0; level < rectLevels && inFrame; ++level) {
                    const int axis = level % 2;
                    const double c = rects ? rects[2 * n][axis + 2] : std::clamp(cutRaw(n, t), r[axis], r[axis + 2]);
                    if (level == 0) { // depth 0 colours from the two halves
                        ra = rb = r;
                        ra[2] = c;
                        rb[0] = c;
                    }
                    if (h > 0 && level < levels) {
                        const double lc = double(float(c));
                        const bool on = axis == 0 ? x > lc - h && x <= lc + h : y >= lc - h && y < lc + h;
                        if (on) (level < d0 ? solid : fade) = true;
                    }
                    const std::size_t child = (axis == 0 ? x : y) < c ? 2 * n : 2 * n + 1;
                    if (child == 2 * n) r[axis + 2] = c;
                    else r[axis] = c;
                    n = child;
                    if (level + 1 == d0) n0 = n;
                    if (level + 1 == d0 + 1) n1 = n;
                }
                float acc[4] = {0, 0, 0, 0}; // premultiplied rgb, alpha: the layers "over" in order
                auto over = [&](const Rgb& c, float a) {
                    const float k = 1 - a;
                    for (int q = 0; q < 3; ++q) acc[q] = c[q] * a + acc[q] * k;
                    acc[3] = a + acc[3] * k;
                };
                std::uint32_t id = 0;
                auto hold = [&](const Rect& q, double px, double py) { return px >= q[0] && px < q[2] && py >= q[1] && py < q[3]; };
                // the last cell of a level whose posed rectangle holds the pixel
                auto posedCell = [&](int lv) -> std::size_t {
                    std::size_t hit = 0;
                    for (std::size_t m = std::size_t(1) << lv; m < (std::size_t(1) << (lv + 1)); ++m) {
                        double ox, oy;
                        poses[m].invert(x, y, ox, oy);
                        if (hold(rects[m], ox, oy)) hit = m;
                    }
                    return hit;
                };
                if (d0 == 0) {
                    if (inFrame) {
                        const double wa = (ra[2] - ra[0]) * (ra[3] - ra[1]), wb = (rb[2] - rb[0]) * (rb[3] - rb[1]);
                        Rgb c;
                        for (int k = 0; k < 3; ++k)
                            c[k] = float((wa * t(*mTracks[2][k]) + wb * t(*mTracks[3][k])) / (wa + wb));
                        over(saturate(c, mP.saturation), 1);
                    }
                } else {
                    const std::size_t m = posed ? posedCell(d0) : inFrame ? n0 : 0;
                    if (m) {
                        over(cellColour(m, t), 1);
                        id = mIndex[m];
                    }
                }
                if (f > 0) {
                    const std::size_t m = posed ? posedCell(d0 + 1) : inFrame ? n1 : 0;
                    if (m) {
                        over(cellColour(m, t), ff);
                        if (ff >= 0.5f) id = mIndex[m];
                    }
                }
                if (solid) over(mP.lineColour, 1);
                if (fade) over(mP.lineColour, ff);
                const std::size_t p = std::size_t(j) * PW + i;
                for (int q = 0; q < 3; ++q) layer.colour[p][q] = acc[3] > 0 ? acc[q] / acc[3] : 0.0f;
                layer.opacity[p] = acc[3];
                layer.id[p] = id;
            }
        });
        if (std::all_of(layer.opacity.begin(), layer.opacity.end(), [](float a) { return a == 1; })) layer.opacity.clear();
        out = DrawList{};
        out.width = PW;
        out.height = PH;
        out.background = mP.lineColour;
        out.layers.emplace_back(std::move(layer));
    }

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
    std::vector<Rect> mSecRects; ///< a cut's rectangles per row or column
    std::vector<std::array<const solids::Track*, 4>> mTracks; ///< per node: r, g, b, and its cut (the root: cell 2's x1)
    solids::BSplineLayout mLayout{0, 0, 4}; ///< the tracks' layout where they share one (mShared)
    bool mShared = false;
};

} // namespace

std::unique_ptr<Style> makeTiles(const StyleParams& p, const Scene& s) { return std::make_unique<Tiles>(p, s); }

} // namespace cubist::style::detail
