// Abstract tiles (Klein et al. 2002, section 4.4, @cite klein2002): the kd-tree cells of one
// depth filled with their mean colour, with dividing lines; a fractional depth blends the
// next level's cells (and their dividing lines) over their parents, so that moving between
// depths never pops. A style file's data.colour fills each cell with the colour of a field's
// mean over the cell (a track of that name) through the transfer function instead.
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <sstream>
#include <type_traits>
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
            throw ValueError(solidsPrefix(s) + "tiles style: zero solids (expected kd-tree solids from pipeline::buildKdTree)");
        for (std::size_t i = 0; i < s.solids->size(); ++i) {
            const auto& so = (*s.solids)[i];
            if (so.kind != solids::SolidKind::KdCell) continue;
            if (so.id < 2 || so.id >= (std::uint64_t(1) << 17))
                throw ValueError(solidsPrefix(s) + "tiles style: kd-tree cell id " + std::to_string(so.id) + " is outside 2..2^17-1");
            if (mCells.size() <= so.id) mCells.resize(so.id + 1, nullptr), mIndex.resize(so.id + 1, 0);
            mCells[so.id] = &so;
            mIndex[so.id] = std::uint32_t(i) + 1;
        }
        if (mCells.empty()) throw ValueError(solidsPrefix(s) + "tiles style needs kd-tree solids; the solids have none (pipeline::buildKdTree)");
        // data.colour: each cell takes the field's mean over it (a track of that name, the
        // pipeline's sampleDataTracks) through the transfer function, instead of its r, g, b
        const std::string& field = p.data.colour.field;
        const std::array<std::string, 3> colour =
            field.empty() ? std::array<std::string, 3>{"r", "g", "b"} : std::array<std::string, 3>{field, field, field};
        // the deepest complete level: every cell of it and a cut for each of its parents
        mMaxDepth = 0;
        for (int d = 1; d <= 16; ++d) {
            bool ok = (std::size_t(1) << (d + 1)) <= mCells.size();
            for (std::size_t n = std::size_t(1) << d; ok && n < (std::size_t(1) << (d + 1)); ++n)
                ok = mCells[n] && mCells[n]->hasTrack(colour[0]) && mCells[n]->hasTrack(colour[1]) &&
                     mCells[n]->hasTrack(colour[2]) && (n < 4 || mCells[n / 2]->hasTrack("cut"));
            if (!ok) break;
            mMaxDepth = d;
        }
        if (mMaxDepth == 0 || !mCells[2]->hasTrack(colour[0])) {
            if (!field.empty() && mCells.size() > 2 && mCells[2]) // names the field and the tracks there are
                trackColour(p, {mCells[2]}, s, "tiles");
            throw ValueError(solidsPrefix(s) + "tiles style: the kd-tree solids have no complete level with colour tracks r, g, b" +
                             (s.solids->empty() || (*s.solids)[0].hasTrack("r") ? "" : " (a scalar volume's cells: colour them by a field, data.colour.field)"));
        }
        {
            std::vector<const solids::Solid*> used;
            for (std::size_t n = 2; n < (std::size_t(1) << (mMaxDepth + 1)); ++n) used.push_back(mCells[n]);
            mColourBy = trackColour(p, used, s, "tiles");
        }
        // the tracks a cut by a plane reads per pixel, found once
        mTracks.resize(std::size_t(1) << (mMaxDepth + 1));
        for (std::size_t n = 2; n < mTracks.size(); ++n) {
            auto& k = mTracks[n];
            k = {&mCells[n]->track(colour[0]), &mCells[n]->track(colour[1]), &mCells[n]->track(colour[2]), nullptr};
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
                             std::to_string(mMaxDepth) + " (grow with KdTreeOptions::depth " + std::to_string(int(std::ceil(deepest))) + ")");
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
        if (mColourBy) return saturate(mapped(t(*k[0])), mP.saturation);
        return saturate({float(t(*k[0])), float(t(*k[1])), float(t(*k[2]))}, mP.saturation);
    }
    /// A data value's colour through data.colour's transfer function.
    Rgb mapped(double v) const
    {
        const auto c = mColourBy->linear(v);
        return {float(c[0]), float(c[1]), float(c[2])};
    }

    /// What one cut by a plane shares between its pixels.
    struct Cut {
        int d0, levels, rectLevels;
        double f, h; ///< the blend of level d0 + 1, half the line width
        float ff;
    };
    /// A pixel's descent to the cell at rectLevels: the cells at d0 and d0 + 1, whether it is
    /// on a dividing line (of a level above d0: solid; of d0: fading), the two halves of the
    /// root (depth 0's colour), and where in the cell (r) every line test would come out as
    /// it did: x in (loX, hiX], y in [loY, hiY) (a point of r there descends the same way and
    /// meets the same lines, so it is the same pixel).
    struct Descent {
        std::size_t n = 1, n0 = 1, n1 = 0;
        bool inFrame = false, solid = false, fade = false;
        Rect r, ra{}, rb{};
        double loX = -HUGE_VAL, hiX = HUGE_VAL, loY = -HUGE_VAL, hiY = HUGE_VAL;
    };
    struct Pixel {
        Rgb colour;
        float opacity;
        std::uint32_t id;
    };
    /// The colour of one cell at the t of a row or column: the last one asked for.
    struct Memo {
        std::size_t m = 0;
        Rgb c;
    };

    /// One row or column at one t: the cuts its pixels have reached (as rectsAt makes them:
    /// node n's cut clamped to its rectangle), and the last descent (its box, where every
    /// pixel is the same, and its pixel).
    struct Section {
        At t{0, false, {}};
        std::vector<double> cuts; ///< NaN: not reached yet
        Memo memo[2];
        Descent last;
        Pixel px{};
        void start(const At& at, int rectLevels)
        {
            t = at;
            cuts.assign(std::size_t(1) << rectLevels, std::numeric_limits<double>::quiet_NaN());
            memo[0] = memo[1] = Memo{};
        }
        /// In the box: in the cell, and each line test as it was. (A NaN cut sends every point
        /// the same way, off its line: its bounds, NaN or dropped, lose no point that differs.)
        bool holds(double x, double y) const
        {
            const Descent& D = last;
            return D.inFrame && x >= D.r[0] && x < D.r[2] && x > D.loX && x <= D.hiX && y >= D.r[1] && y < D.r[3] &&
                   y >= D.loY && y < D.hiY;
        }
    };

    /// The descent of (x, y) at t: cuts from `rects` (rectsAt), or evaluated along the way
    /// (and kept in a section's `cuts`, NaN until reached). In locals, so that the stores
    /// to `cuts` alias nothing.
    Descent descend(const Cut& k, double x, double y, const At& t, const Rect* rects, double* cuts = nullptr) const
    {
        Descent D;
        D.inFrame = x >= 0 && x < mW && y >= 0 && y < mH;
        D.r = {0, 0, double(mW), double(mH)};
        if (!D.inFrame) return D;
        double r[4] = {0, 0, double(mW), double(mH)};
        double lo[2] = {-HUGE_VAL, -HUGE_VAL}, hi[2] = {HUGE_VAL, HUGE_VAL}; // per axis
        bool solid = false, fade = false;
        const int lined = k.h > 0 ? k.levels : 0; // the levels whose cuts draw lines
        std::size_t n = 1;
        // one level: x cuts on even levels, y cuts on odd ones
        auto step = [&](auto axisOf, int level) {
            constexpr int axis = decltype(axisOf)::value;
            double c;
            if (rects)
                c = rects[2 * n][axis + 2];
            else if (cuts && cuts[n] == cuts[n])
                c = cuts[n];
            else {
                c = std::clamp(cutRaw(n, t), r[axis], r[axis + 2]);
                if (cuts) cuts[n] = c; // (a NaN cut is evaluated again, to the same NaN)
            }
            if (axis == 0 && level == 0) { // depth 0 colours from the two halves
                D.ra = D.rb = D.r;
                D.ra[2] = c;
                D.rb[0] = c;
            }
            const double v = axis == 0 ? x : y;
            const bool low = v < c;
            if (level < lined) {
                const double lc = double(float(c)), l = lc - k.h, h = lc + k.h;
                const bool on = axis == 0 ? v > l && v <= h : v >= l && v < h;
                if (on) (level < k.d0 ? solid : fade) = true;
                // the same test on the same side: on the line, (l, h] along x or [l, h)
                // along y; off it, the side of the cell (x <= l, x > h; y < l, y >= h)
                if (on || !low) lo[axis] = std::max(lo[axis], on ? l : h);
                if (on || low) hi[axis] = std::min(hi[axis], on ? h : l);
            }
            r[low ? axis + 2 : axis] = c;
            n = low ? 2 * n : 2 * n + 1;
        };
        for (int level = 0; level < k.rectLevels; level += 2) {
            step(std::integral_constant<int, 0>{}, level);
            if (level + 1 < k.rectLevels) step(std::integral_constant<int, 1>{}, level + 1);
        }
        // the ancestors at d0 and d0 + 1 (heap order: n's ancestor m levels up is n >> m)
        const std::size_t n0 = n >> (k.rectLevels - k.d0), n1 = k.d0 < k.rectLevels ? n >> (k.rectLevels - k.d0 - 1) : 0;
        D.n = n;
        D.n0 = n0;
        D.n1 = n1;
        D.solid = solid;
        D.fade = fade;
        D.r = {r[0], r[1], r[2], r[3]};
        D.loX = lo[0];
        D.hiX = hi[0];
        D.loY = lo[1];
        D.hiY = hi[1];
        return D;
    }

    Rgb colourOf(std::size_t m, const At& t, Memo* memo) const
    {
        if (!memo) return cellColour(m, t);
        if (memo->m != m) memo->m = m, memo->c = cellColour(m, t);
        return memo->c;
    }

    /// A pixel's colour, opacity and id: cell m0 at d0 (depth 0: the frame's mean, where
    /// inFrame), m1 at d0 + 1 over it, then the lines; the layers "over" in order.
    Pixel shade(const Cut& k, std::size_t m0, std::size_t m1, bool inFrame, const Rect& ra, const Rect& rb, bool solid,
                bool fade, const At& t, Memo* memo) const
    {
        float acc[4] = {0, 0, 0, 0}; // premultiplied rgb, alpha
        auto over = [&](const Rgb& c, float a) {
            const float q = 1 - a;
            for (int i = 0; i < 3; ++i) acc[i] = c[i] * a + acc[i] * q;
            acc[3] = a + acc[3] * q;
        };
        Pixel px;
        px.id = 0;
        if (k.d0 == 0) {
            if (inFrame) {
                const double wa = (ra[2] - ra[0]) * (ra[3] - ra[1]), wb = (rb[2] - rb[0]) * (rb[3] - rb[1]);
                Rgb c;
                if (mColourBy) // the frame's mean of the field: the halves' means by area
                    c = mapped((wa * t(*mTracks[2][0]) + wb * t(*mTracks[3][0])) / (wa + wb));
                else
                    for (int i = 0; i < 3; ++i) c[i] = float((wa * t(*mTracks[2][i]) + wb * t(*mTracks[3][i])) / (wa + wb));
                over(saturate(c, mP.saturation), 1);
            }
        } else if (m0) {
            over(colourOf(m0, t, memo), 1);
            px.id = mIndex[m0];
        }
        if (k.f > 0 && m1) {
            over(colourOf(m1, t, memo ? memo + 1 : nullptr), k.ff);
            if (k.ff >= 0.5f) px.id = mIndex[m1];
        }
        if (solid) over(mP.lineColour, 1);
        if (fade) over(mP.lineColour, k.ff);
        for (int i = 0; i < 3; ++i) px.colour[i] = acc[3] > 0 ? acc[i] / acc[3] : 0.0f;
        px.opacity = acc[3];
        return px;
    }

    /// Pixel (x, y) of a section by its descent, kept as the section's last.
    const Pixel& sectionPixel(const Cut& k, Section& S, double x, double y, bool& translucent) const
    {
        S.last = descend(k, x, y, S.t, nullptr, S.cuts.data());
        const Descent& D = S.last;
        const std::size_t m0 = D.inFrame ? D.n0 : 0, m1 = D.inFrame ? D.n1 : 0;
        S.px = shade(k, m0, m1, D.inFrame, D.ra, D.rb, D.solid, D.fade, S.t, S.memo);
        translucent |= S.px.opacity != 1;
        return S.px;
    }

    /// The pixels 0..len-1 of a section, pixel q at `at(q)` (its pixelCenter), as runs
    /// `put(q0, q1, pixel)`. Where `monotone`, each coordinate of at(q) is monotone in q (a
    /// rounded product of q + 0.5 and a step, added to a fixed point: each rounding is
    /// monotone), so the pixels in a box are a run and its end is found by doubling and
    /// halving; otherwise pixel by pixel.
    template <class At_, class Put>
    void sweep(const Cut& k, Section& S, int len, bool monotone, const At_& at, const Put& put, bool& translucent) const
    {
        auto in = [&](int q) {
            const Vec3 P = at(q);
            return S.holds(P.x, P.y);
        };
        for (int q = 0; q < len;) {
            const Vec3 P = at(q);
            const Pixel px = sectionPixel(k, S, P.x, P.y, translucent);
            int good = q, bad = q + 1; // pixels q..good in the run, bad not (or the end)
            if (bad < len && in(bad)) {
                good = bad;
                bad = len;
                if (monotone) {
                    for (int step = 1; good + step < len; step *= 2) {
                        if (!in(good + step)) {
                            bad = good + step;
                            break;
                        }
                        good += step;
                    }
                    while (bad - good > 1) {
                        const int mid = good + (bad - good) / 2;
                        (in(mid) ? good : bad) = mid;
                    }
                } else
                    while (good + 1 < len && in(good + 1)) ++good;
                bad = good + 1;
            }
            put(q, bad, px);
            q = bad;
        }
    }

    /// Whether every pixel centre of g, and every partial sum making it, is finite (no inf,
    /// no NaN): the coordinates are then monotone along rows and columns.
    static bool finiteLattice(const volume::SliceGeometry& g)
    {
        for (int c = 0; c < 3; ++c) {
            const double bound = std::abs(g.origin[c]) + (g.width + 1.0) * std::abs(g.du[c]) + (g.height + 1.0) * std::abs(g.dv[c]);
            if (!(bound < 1e300)) return false;
        }
        return true;
    }

    void cutPlane(const volume::SliceGeometry& g, double T, DrawList& out)
    {
        const int PW = g.width, PH = g.height;
        const std::size_t np = std::size_t(PW) * PH;
        Cut k;
        const double depth = std::clamp(mP.depthAt(T), 0.0, double(mMaxDepth));
        k.d0 = int(std::floor(depth));
        k.f = k.d0 < mMaxDepth ? depth - k.d0 : 0.0;
        k.levels = k.f > 0 ? k.d0 + 1 : k.d0;
        k.rectLevels = std::max(k.levels, 1);
        k.h = double(float(mP.lineWidth)) / 2; // the width a Line stores
        k.ff = float(k.f);
        const bool posed = !mTransform.identity();
        // the previous frame's buffers when `out` holds them: every pixel is written below
        PixelLayer layer;
        if (!out.layers.empty())
            if (auto* old = std::get_if<PixelLayer>(&out.layers.front())) layer = std::move(*old);
        layer.colour.resize(np);
        layer.opacity.resize(np);
        layer.id.resize(np);
        std::atomic<bool> translucent{false};
        auto put = [&](std::size_t p, const Pixel& px) {
            layer.colour[p] = px.colour;
            layer.opacity[p] = px.opacity;
            layer.id[p] = px.id;
        };
        // Where t is constant along rows or columns (a plane through the time axis, or one
        // leaning along one image axis), each row or column is one section at one t.
        enum { Column, Row, General } mode = g.dv[2] == 0 ? Column : g.du[2] == 0 ? Row : General;
        const int sections = mode == Column ? PW : mode == Row ? PH : 0;
        if (posed)
            posedCut(g, k, mode == Column, sections, put, translucent);
        else if (mode == General) {
            tbb::parallel_for(0, PH, [&](int j) {
                bool clear = false;
                for (int i = 0; i < PW; ++i) {
                    const Vec3 P = g.pixelCenter(i, j);
                    const At t = at(P[2] + mTransform.timeShift);
                    const Descent D = descend(k, P[0], P[1], t, nullptr);
                    const Pixel px = shade(k, D.inFrame ? D.n0 : 0, D.inFrame ? D.n1 : 0, D.inFrame, D.ra, D.rb, D.solid,
                                           D.fade, t, nullptr);
                    clear |= px.opacity != 1;
                    put(std::size_t(j) * PW + i, px);
                }
                if (clear) translucent = true;
            });
        } else {
            // Along a section, the pixels of one cell on the same lines are one pixel: a run,
            // where each coordinate is monotone along the section (below). Columns go in
            // blocks of 16, their runs written a row of the block at a time.
            constexpr int kBlock = 16;
            const int blocks = mode == Column ? (PW + kBlock - 1) / kBlock : PH;
            const bool monotone = finiteLattice(g);
            tbb::parallel_for(tbb::blocked_range<int>(0, blocks), [&](const tbb::blocked_range<int>& range) {
                Section S;
                struct Run {
                    int end;
                    Pixel px;
                };
                std::vector<Run> runs[kBlock];
                std::size_t next[kBlock];
                bool clear = false;
                Rgb* colour = layer.colour.data();
                float* opacity = layer.opacity.data();
                std::uint32_t* id = layer.id.data();
                auto fill = [&](std::size_t first, int q0, int q1, const Pixel& px) {
                    for (int q = q0; q < q1; ++q) {
                        colour[first + q] = px.colour;
                        opacity[first + q] = px.opacity;
                        id[first + q] = px.id;
                    }
                };
                for (int b = range.begin(); b != range.end(); ++b) {
                    if (mode == Row) {
                        S.start(at(g.pixelCenter(0, b)[2] + mTransform.timeShift), k.rectLevels);
                        const Vec3 w = (b + 0.5) * g.dv; // pixelCenter: origin + (i + 0.5) du + (j + 0.5) dv
                        sweep(k, S, PW, monotone, [&](int i) { return g.origin + (i + 0.5) * g.du + w; },
                              [&](int q0, int q1, const Pixel& px) { fill(std::size_t(b) * PW, q0, q1, px); }, clear);
                        continue;
                    }
                    // each column's runs, then the block's rows from them
                    const int i0 = b * kBlock, i1 = std::min(PW, i0 + kBlock);
                    for (int i = i0; i < i1; ++i) {
                        auto& rs = runs[i - i0];
                        rs.clear();
                        S.start(at(g.pixelCenter(i, 0)[2] + mTransform.timeShift), k.rectLevels);
                        const Vec3 base = g.origin + (i + 0.5) * g.du;
                        sweep(k, S, PH, monotone, [&](int j) { return base + (j + 0.5) * g.dv; },
                              [&](int, int q1, const Pixel& px) { rs.push_back({q1, px}); }, clear);
                        next[i - i0] = 0;
                    }
                    // the block's row as it stands, copied to each row; a column's pixel
                    // changes where its run ends
                    const int wide = i1 - i0;
                    Rgb rowColour[kBlock];
                    float rowOpacity[kBlock];
                    std::uint32_t rowId[kBlock];
                    int until[kBlock];
                    auto take = [&](int c) {
                        const Run& r = runs[c][next[c]++];
                        rowColour[c] = r.px.colour;
                        rowOpacity[c] = r.px.opacity;
                        rowId[c] = r.px.id;
                        until[c] = r.end;
                    };
                    for (int c = 0; c < wide; ++c) take(c);
                    for (int j = 0; j < PH; ++j) {
                        for (int c = 0; c < wide; ++c)
                            if (until[c] == j) take(c);
                        const std::size_t row = std::size_t(j) * PW + i0;
                        std::copy(rowColour, rowColour + wide, colour + row);
                        std::copy(rowOpacity, rowOpacity + wide, opacity + row);
                        std::copy(rowId, rowId + wide, id + row);
                    }
                }
                if (clear) translucent = true;
            });
        }
        if (!translucent) layer.opacity.clear();
        out = DrawList{};
        out.width = PW;
        out.height = PH;
        out.background = mP.lineColour;
        out.layers.emplace_back(std::move(layer));
    }

    /// A posed cut (transform not the identity): each pixel takes, per level, the last cell
    /// whose posed rectangle holds it, from the rectangles at its t.
    template <class Put>
    void posedCut(const volume::SliceGeometry& g, const Cut& k, bool columns, int sections, const Put& put,
                  std::atomic<bool>& translucent)
    {
        const int PW = g.width, PH = g.height;
        const std::size_t nodes = std::size_t(1) << (k.rectLevels + 1);
        mSecRects.resize(std::size_t(sections) * nodes);
        tbb::parallel_for(0, sections, [&](int s) {
            const Vec3 P = columns ? g.pixelCenter(s, 0) : g.pixelCenter(0, s);
            rectsAt(at(P[2] + mTransform.timeShift), k.rectLevels, &mSecRects[std::size_t(s) * nodes]);
        });
        std::vector<Pose> poses;
        for (std::size_t n = 0; n < nodes; ++n) poses.push_back(poseOf(mTransform, n, mW, mH));
        tbb::parallel_for(0, PH, [&](int j) {
            std::vector<Rect> own(sections ? 0 : nodes);
            bool clear = false;
            for (int i = 0; i < PW; ++i) {
                const Vec3 P = g.pixelCenter(i, j);
                const double x = P[0], y = P[1];
                const At t = at(P[2] + mTransform.timeShift);
                const Rect* rects = !sections ? own.data() : &mSecRects[std::size_t(columns ? i : j) * nodes];
                if (!sections) rectsAt(t, k.rectLevels, own.data());
                const Descent D = descend(k, x, y, t, rects);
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
                const std::size_t m0 = k.d0 > 0 ? posedCell(k.d0) : 0, m1 = k.f > 0 ? posedCell(k.d0 + 1) : 0;
                const Pixel px = shade(k, m0, m1, D.inFrame, D.ra, D.rb, D.solid, D.fade, t, nullptr);
                clear |= px.opacity != 1;
                put(std::size_t(j) * PW + i, px);
            }
            if (clear) translucent = true;
        });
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
            if (mColourBy)
                c = mapped((wa * mTracks[2][0]->at(t) + wb * mTracks[3][0]->at(t)) / (wa + wb));
            else
                for (int k = 0; k < 3; ++k)
                    c[k] = float((wa * mCells[2]->track(ch[k]).at(t) + wb * mCells[3]->track(ch[k]).at(t)) / (wa + wb));
            layer.polygons.push_back(rect({0, 0, double(mW), double(mH)}, saturate(c, mP.saturation), opacity, 0));
            return layer;
        }
        for (std::size_t n = std::size_t(1) << lv; n < (std::size_t(1) << (lv + 1)); ++n) {
            const auto& so = *mCells[n];
            const Rgb c = mColourBy ? mapped(mTracks[n][0]->at(t))
                                    : Rgb{float(so.track("r").at(t)), float(so.track("g").at(t)), float(so.track("b").at(t))};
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
    std::vector<Rect> mSecRects; ///< a posed cut's rectangles per row or column
    std::vector<std::array<const solids::Track*, 4>> mTracks; ///< per node: r, g, b, and its cut (the root: cell 2's x1)
    solids::BSplineLayout mLayout{0, 0, 4}; ///< the tracks' layout where they share one (mShared)
    bool mShared = false;
    std::unique_ptr<TransferFunction> mColourBy; ///< data.colour (null: off)
};

} // namespace

std::unique_ptr<Style> makeTiles(const StyleParams& p, const Scene& s) { return std::make_unique<Tiles>(p, s); }

} // namespace cubist::style::detail
