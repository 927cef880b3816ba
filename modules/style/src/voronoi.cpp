// Voronoi cells (Klein et al. 2002, section 4.2, @cite klein2002). On a time plane (frame(T)):
// each worm present at t contributes the tangent line through its position along its
// velocity; the back end gives every pixel the colour of the nearest line within the cone
// radius (Hoff et al.'s cones, computed exactly on the CPU). On any other plane: every pixel
// takes the worm whose whole trajectory (x(s), y(s), s) is nearest in 3D, time scaled by
// voronoi.time_scale pixels per frame (the 3D Voronoi cells the cones approximate), computed
// exactly against the curve (solids::nearestOnSpans), per tile (about 8x8 time-scaled units,
// whatever the pixel steps) only against the span boxes that survive an exact corner test
// (tileSites), found in a grid of x/y columns. Most pixels never solve: each span is also cut
// into chords within 0.02 of it, whose distances bound the curve's on both sides, and a
// pixel whose owner is certified by those bounds lends the certificate to the pixels within
// half its margin.
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/draw/brushes.h>
#include <cubist/solids/curve_geometry.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <mutex>
#include <tbb/parallel_for.h>
#include <variant>

namespace cubist::style::detail {

namespace {

class Voronoi final : public Style {
public:
    const char* name() const override { return "voronoi"; }
    Voronoi(const StyleParams& p, const Scene& s) : mP(p.voronoi), mTime(p.time), mW(s.width), mH(s.height)
    {
        for (const auto* so : wormsOf(s, "voronoi")) {
            if (mP.fraction < 1 && unit(so->id, 102) >= mP.fraction) continue;
            mWorms.push_back({so, &so->track("x"), &so->track("y"), &so->track("r"), &so->track("g"), &so->track("b"),
                              poseOf(p.transform, so->id, s.width, s.height),
                              std::uint32_t(so - s.solids->data()) + 1, {}, {}});
        }
        std::sort(mWorms.begin(), mWorms.end(), [](const W& a, const W& b) { return a.solid->id < b.solid->id; });
        // The sites' trajectories as a plane meets them: jitter and pose applied to the control
        // points of x and y (affine, so exact for the B-spline).
        for (W& w : mWorms) {
            if (!(w.x->layout == w.y->layout))
                throw ValueError(solidsPrefix(s) + "voronoi: worm " + std::to_string(w.solid->id) +
                                 " has x and y tracks of different layouts (regrow the worms)");
            w.px = *w.x;
            w.py = *w.y;
            w.px.lo = w.py.lo = -std::numeric_limits<double>::infinity();
            w.px.hi = w.py.hi = std::numeric_limits<double>::infinity();
            const double jx = mP.jitter * sym(w.solid->id, 401), jy = mP.jitter * sym(w.solid->id, 402);
            for (std::size_t j = 0; j < w.px.control.size(); ++j)
                w.pose.apply(w.x->control[j] + jx, w.y->control[j] + jy, w.px.control[j], w.py.control[j]);
        }
        mModulate = sceneTexture(s, mP.texture, "voronoi.texture");
    }

    DrawList frame(double T) override
    {
        DrawList d;
        frameAtTime(mTime.at(T), T, d);
        return d;
    }

    void frame(double T, DrawList& d) override { frameAtTime(mTime.at(T), T, d); }

    /// The time plane at source time t: the tangent-line cells.
    void frameAtTime(double t, double, DrawList& d) override
    {
        d = DrawList{};
        d.width = mW;
        d.height = mH;
        d.background = mP.background;
        CellLayer layer;
        layer.radius = mP.radius;
        if (mModulate) layer.modulate = {d.addTexture(mModulate), float(mP.textureStrength)};
        layer.modScale = mP.textureScale;
        const double back = mP.extend == VoronoiExtend::Both || mP.extend == VoronoiExtend::Backward ? mP.extent : 0;
        const double fwd = mP.extend == VoronoiExtend::Both || mP.extend == VoronoiExtend::Forward ? mP.extent : 0;
        for (const W& w : mWorms) {
            const double ts = t + w.pose.dt;
            if (ts < w.solid->t0 || ts > w.solid->t1) continue;
            double x, y, vx, vy;
            w.pose.apply(w.x->at(ts) + mP.jitter * sym(w.solid->id, 401), w.y->at(ts) + mP.jitter * sym(w.solid->id, 402), x, y);
            w.pose.applyVector(w.x->derivative(ts), w.y->derivative(ts), vx, vy);
            Cell c;
            c.ax = float(x - back * vx);
            c.ay = float(y - back * vy);
            c.bx = float(x + fwd * vx);
            c.by = float(y + fwd * vy);
            c.colour = saturate({float(w.r->at(ts)), float(w.g->at(ts)), float(w.b->at(ts))}, mP.saturation);
            c.id = w.index;
            layer.cells.push_back(c);
        }
        d.layers.emplace_back(std::move(layer));
    }

    /// Any plane other than a time plane: the nearest trajectory in 3D (see the file comment).
    void frame(const volume::SliceGeometry& plane, double T, DrawList& d) override
    {
        double t = 0;
        if (isTimePlane(plane, mW, mH, t)) return frameAtTime(t, T, d);
        if (plane.width < 1 || plane.height < 1)
            throw ValueError(std::string("voronoi style: a cutting plane of ") + std::to_string(plane.width) + "x" +
                             std::to_string(plane.height) + " pixels (expected at least 1x1)");
        prepareGrid();
        const int PW = plane.width, PH = plane.height;
        PixelLayer layer; // the previous frame's buffers, when d holds them, are reused
        if (!d.layers.empty())
            if (auto* old = std::get_if<PixelLayer>(&d.layers.front())) layer = std::move(*old);
        d = DrawList{};
        d.width = PW;
        d.height = PH;
        d.background = mP.background;
        const std::size_t np = std::size_t(PW) * PH;
        layer.colour.assign(np, Rgb{0, 0, 0});
        layer.opacity.assign(np, 0.0f);
        layer.id.assign(np, 0);
        const double k = mP.timeScale;
        const double R2 = mP.radius > 0 ? mP.radius * mP.radius : std::numeric_limits<double>::infinity();
        const Vec3 n = cross(plane.du, plane.dv);
        // the modulation texture is anchored, per worm, where the site first crosses the plane
        // (else where its mid-life point projects), and moves with it as the cells do
        std::vector<std::array<double, 2>> anchor(mModulate ? mWorms.size() : 0);
        if (mModulate) {
            const double g00 = dot(plane.du, plane.du), g01 = dot(plane.du, plane.dv), g11 = dot(plane.dv, plane.dv);
            const double det = g00 * g11 - g01 * g01;
            tbb::parallel_for(std::size_t(0), mWorms.size(), [&](std::size_t i) {
                const W& w = mWorms[i];
                const Vec3 o{plane.origin.x, plane.origin.y, plane.origin.z + w.pose.dt};
                const auto c = solids::planeCrossings(w.px, w.py, w.solid->t0, w.solid->t1, o, n);
                const double s = c.empty() ? 0.5 * (w.solid->t0 + w.solid->t1) : c.front();
                const Vec3 q = Vec3{w.px.at(s), w.py.at(s), s - w.pose.dt} - plane.origin;
                const double r0 = dot(plane.du, q), r1 = dot(plane.dv, q);
                anchor[i] = {(g11 * r0 - g01 * r1) / det, (g00 * r1 - g01 * r0) / det};
            });
        }
        // Tiles about kTile units of time-scaled index space a side, whatever the pixel steps
        // (an oblique plane's row may step a tenth of a voxel), walked along the finer axis
        // first: a site's lower bound then decays the least from pixel to pixel.
        const double su = length(Vec3{plane.du.x, plane.du.y, k * plane.du.z});
        const double sv = length(Vec3{plane.dv.x, plane.dv.y, k * plane.dv.z});
        const auto tileSide = [](double step) {
            return step > 0 && std::isfinite(step) ? int(std::clamp(std::round(kTile / step), 1.0, double(kMaxTileSide))) : kTile;
        };
        const int TX = tileSide(su), TY = tileSide(sv);
        const bool alongRows = su <= sv; // the fast axis: x (rows) or y (columns)
        const int tilesX = (PW + TX - 1) / TX, tilesY = (PH + TY - 1) / TY;
        tbb::parallel_for(0, tilesX * tilesY, [&](int tile) {
            const int x0 = (tile % tilesX) * TX, y0 = (tile / tilesX) * TY;
            const int x1 = std::min(PW, x0 + TX), y1 = std::min(PH, y0 + TY);
            // The tile's pixel centres span a parallelogram: its corners (time scaled), their
            // box, and its centre (index space).
            std::array<Vec3, 4> corner;
            Box tb{{kInf, kInf, kInf}, {-kInf, -kInf, -kInf}};
            Vec3 centre{0, 0, 0};
            {
                int c = 0;
                for (int cy : {y0, y1 - 1})
                    for (int cx : {x0, x1 - 1}) {
                        const Vec3 p = plane.pixelCenter(cx, cy);
                        centre = centre + 0.25 * p;
                        corner[c++] = {p.x, p.y, k * p.z};
                        for (int a = 0; a < 3; ++a) {
                            tb.lo[a] = std::min(tb.lo[a], corner[c - 1][a]);
                            tb.hi[a] = std::max(tb.hi[a], corner[c - 1][a]);
                        }
                    }
            }
            thread_local TileScratch scratch; // buffers only, cleared by tileSites
            tileSites(corner, tb, centre, R2, scratch);
            const std::vector<Site>& sites = scratch.sites;
            const std::uint32_t* siteSpans = scratch.spans.data();
            // Each pixel first tries to certify the previous pixel's site with bounds alone
            // (certify: an upper bound on its distance, from a point of its curve near the
            // last nearest one, below a lower bound on every other site's); where that fails,
            // the exact search: it tries the previous site first (neighbours mostly share
            // one), so that the bound it gives prunes the others' spans; its result does not
            // depend on the order: every site that can be within the best (ties included) is
            // solved exactly on every span that can hold its nearest point, and ties go to the
            // lowest index. Either way the owner is the exact nearest site.
            // indexed by the pixel's place along the fast axis (t is often constant across it)
            std::vector<ColourMemo>& memos = scratch.memos;
            memos.assign(std::size_t(alongRows ? x1 - x0 : y1 - y0), ColourMemo{});
            ColourMemo last;
            std::vector<Ref>& refs = scratch.refs;
            refs.assign(sites.size(), Ref{});
            std::int64_t prev = -1;
            Certificate& cert = scratch.cert;
            cert.margin = 0;
            std::uint32_t prevSpan = 0; // the previous owner's span and parameter there
            double prevU = 0;
            const int nFast = alongRows ? x1 - x0 : y1 - y0, nSlow = alongRows ? y1 - y0 : x1 - x0;
            for (int si = 0; si < nSlow; ++si)
                for (int fi0 = 0; fi0 < nFast; ++fi0) {
                    const int fi = si % 2 ? nFast - 1 - fi0 : fi0; // boustrophedon
                    const int x = alongRows ? x0 + fi : x0 + si, y = alongRows ? y0 + si : y0 + fi;
                    const Vec3 p = plane.pixelCenter(x, y);
                    const Vec3 ps{p.x, p.y, k * p.z}; // time scaled (a worm's shift cancels in differences)
                    std::int64_t bi = -1, bsite = -1;
                    // within the ball where the last certificate holds (see Certificate) the owner
                    // is the same without a test; else certify here
                    const bool owned =
                        prev >= 0 && (2 * length(ps - cert.p) < cert.margin ||
                                      certify(sites, siteSpans, refs, std::size_t(prev), prevSpan, prevU, p, ps, k, R2, cert));
                    if (owned) {
                        bsite = prev;
                        bi = sites[std::size_t(prev)].worm;
                    } else {
                        cert.margin = 0;
                        double best = kInf, bestS = 0;
                        const auto consider = [&](std::size_t si) {
                            const Site& st = sites[si];
                            const double cut = std::min(best, R2) * kSlack;
                            const W& w = mWorms[st.worm];
                            const Vec3 pw{p.x, p.y, p.z + w.pose.dt};
                            // nearestOnSpans skips every span whose box is beyond the cut, by
                            // this very bound: when all are, skip the call
                            const solids::CurveSpans& cs = mSpans[st.worm];
                            bool any = false;
                            const std::uint32_t* spans = siteSpans + st.first;
                            for (std::uint32_t j = 0; j < st.count; ++j)
                                if (solids::boxDistance2(cs.spans[spans[j]].box, pw, k) <= cut) {
                                    any = true;
                                    break;
                                }
                            if (!any) {
                                refs[si] = Ref::triangle(ps, std::sqrt(cut)); // all beyond the cut
                                return;
                            }
                            // the chords' bound, nearly exact, skips most of the rest
                            const Ref cr = chordRef(st.worm, spans, st.count, ps);
                            const double lb = cr.d[0] - mChordEps[st.worm];
                            if (lb > 0 && lb * lb > cut) {
                                refs[si] = cr;
                                return;
                            }
                            const solids::CurvePoint c = solids::nearestOnSpans(cs, spans, st.count, pw, k, cut);
                            // exact within the cut; beyond it, the cut bounds it from below
                            refs[si] = Ref::triangle(ps, std::sqrt(std::min(c.distance2, cut)));
                            if (!(c.distance2 <= R2)) return;
                            if (bi < 0 || c.distance2 < best || (c.distance2 == best && st.worm < bi)) {
                                best = c.distance2;
                                bestS = c.t;
                                bi = st.worm;
                                bsite = std::int64_t(si);
                            }
                        };
                        if (prev >= 0) consider(std::size_t(prev));
                        for (std::size_t si = 0; si < sites.size(); ++si)
                            if (std::int64_t(si) != prev) consider(si);
                        if (bsite >= 0) { // the owner's span at its nearest point, for the next pixel
                            const solids::CurveSpans& cs = mSpans[std::size_t(bi)];
                            std::uint32_t j = 0;
                            while (j + 1 < cs.spans.size() && cs.spans[j].tb < bestS) ++j;
                            const auto& sp = cs.spans[j];
                            prevSpan = j;
                            prevU = sp.tb > sp.ta ? std::clamp((bestS - sp.ta) / (sp.tb - sp.ta), 0.0, 1.0) : 0.0;
                        }
                    }
                    prev = bsite;
                    if (bi < 0) continue;
                    const W& w = mWorms[std::size_t(bi)];
                    const std::size_t at = std::size_t(y) * PW + x;
                    // the worm's colour at the pixel's time, held beyond its life (as a time
                    // plane colours a cell: the worm at the plane's time)
                    const double tc = std::clamp(p.z + w.pose.dt, w.solid->t0, w.solid->t1);
                    // each place along the fast axis remembers its last colour: where t is
                    // constant across that axis, the next row (or column) reuses it (and along
                    // it, the previous pixel's)
                    ColourMemo& memo = memos[std::size_t(fi)];
                    if (memo.worm != bi || memo.t != tc) {
                        if (last.worm == bi && last.t == tc)
                            memo = last;
                        else
                            memo = {bi, tc, saturate({float(w.r->at(tc)), float(w.g->at(tc)), float(w.b->at(tc))}, mP.saturation)};
                    }
                    last = memo;
                    Rgb col = memo.colour;
                    if (mModulate) {
                        const auto& an = anchor[std::size_t(bi)];
                        const float f = modulation((x + 0.5 - an[0]) * mP.textureScale + mModulate->width / 2.0,
                                                   (y + 0.5 - an[1]) * mP.textureScale + mModulate->height / 2.0);
                        for (float& v : col) v *= f;
                    }
                    layer.colour[at] = col;
                    layer.opacity[at] = 1;
                    layer.id[at] = w.index;
                }
        });
        d.layers.emplace_back(std::move(layer));
    }

private:
    static constexpr double kInf = std::numeric_limits<double>::infinity();
    /// Lower bounds are compared with this slack, so that rounding never prunes a tie.
    static constexpr double kSlack = 1 + 1e-9;
    /// A tile's side in time-scaled index units (8x8 pixels at unit steps; 4 and 16 measured
    /// slower or no faster), and the most pixels a side.
    static constexpr int kTile = 8;
    static constexpr int kMaxTileSide = 128;

    struct W {
        const solids::Solid* solid;
        const solids::Track *x, *y, *r, *g, *b;
        Pose pose;
        std::uint32_t index;
        solids::Track px{}, py{}; ///< x and y with jitter and pose
    };
    /// A span box in time-scaled index space (x, y, time_scale * plane time).
    struct Box {
        std::array<double, 3> lo, hi;
    };
    static double gap2(const Box& b, const Vec3& p)
    {
        double s = 0;
        for (int a = 0; a < 3; ++a) {
            const double g = p[a] < b.lo[a] ? b.lo[a] - p[a] : (p[a] > b.hi[a] ? p[a] - b.hi[a] : 0.0);
            s += g * g;
        }
        return s;
    }
    /// The nearest squared distance between the points of two boxes.
    static double minDist2(const Box& a, const Box& b)
    {
        double s = 0;
        for (int i = 0; i < 3; ++i) {
            const double g = std::max({0.0, a.lo[i] - b.hi[i], b.lo[i] - a.hi[i]});
            s += g * g;
        }
        return s;
    }

    /// The span boxes of every site (time scaled) and a grid of x/y columns over them, built once.
    void prepareGrid()
    {
        std::call_once(mGridOnce, [this] {
            const double k = mP.timeScale;
            mBoxStart.assign(1, 0);
            for (const W& w : mWorms) {
                mSpans.push_back(solids::curveSpans(w.px, w.py, w.solid->t0, w.solid->t1));
                for (const auto& sp : mSpans.back().spans) {
                    const solids::CurveBox& b = sp.box;
                    mBoxes.push_back({{b.lo.x, b.lo.y, k * (b.lo.z - w.pose.dt)}, {b.hi.x, b.hi.y, k * (b.hi.z - w.pose.dt)}});
                }
                mBoxStart.push_back(std::uint32_t(mBoxes.size()));
            }
            // x/y columns over the boxes' extent, about one site a column, at most 256 a side;
            // the t slab of all boxes for the rings' bounds
            for (int a = 0; a < 3; ++a) {
                mLo[a] = kInf;
                double hi = -kInf;
                for (const Box& b : mBoxes) {
                    mLo[a] = std::min(mLo[a], b.lo[a]);
                    hi = std::max(hi, b.hi[a]);
                }
                mExt[a] = std::max(hi - mLo[a], 0.0);
                if (a == 2) mSlab = {mLo[2], hi};
            }
            double area = 1;
            int live = 0;
            for (int a = 0; a < 2; ++a)
                if (mExt[a] > 0) area *= mExt[a], ++live;
            mCell = live ? std::pow(area / std::max<std::size_t>(1, mWorms.size()), 1.0 / live) : 1.0;
            for (int a = 0; a < 2; ++a)
                if (mExt[a] > 0) mCell = std::max(mCell, mExt[a] / 256);
            if (!(mCell > 0) || !std::isfinite(mCell)) mCell = 1;
            for (int a = 0; a < 2; ++a) mN[a] = std::max(1, std::min(256, int(std::ceil(mExt[a] / mCell))));
            mBins.assign(std::size_t(mN[0]) * mN[1], {});
            const auto col = [&](double v, int a) {
                return int(std::clamp(std::floor((v - mLo[a]) / mCell), 0.0, double(mN[a] - 1)));
            };
            for (std::uint32_t b = 0; b < mBoxes.size(); ++b)
                for (int y = col(mBoxes[b].lo[1], 1); y <= col(mBoxes[b].hi[1], 1); ++y)
                    for (int x = col(mBoxes[b].lo[0], 0); x <= col(mBoxes[b].hi[0], 0); ++x)
                        mBins[std::size_t(y) * mN[0] + x].push_back(b);
            // each bin by box start time (ringBoxes' windows), and the longest box in time
            for (auto& bin : mBins)
                std::sort(bin.begin(), bin.end(), [this](std::uint32_t a, std::uint32_t b) {
                    return mBoxes[a].lo[2] < mBoxes[b].lo[2] || (mBoxes[a].lo[2] == mBoxes[b].lo[2] && a < b);
                });
            mMaxLen = 0;
            for (const Box& b : mBoxes) mMaxLen = std::max(mMaxLen, b.hi[2] - b.lo[2]);
            mBoxWorm.resize(mBoxes.size());
            for (std::uint32_t wi = 0; wi < mWorms.size(); ++wi)
                for (std::uint32_t b = mBoxStart[wi]; b < mBoxStart[wi + 1]; ++b) mBoxWorm[b] = wi;
            prepareChords();
        });
    }

    /// A site that can be nearest to some pixel of a tile, with the spans that can hold that
    /// nearest point (ascending).
    struct Site {
        std::uint32_t worm;
        std::uint32_t first, count; ///< its spans: TileScratch::spans[first, first + count)
    };
    /// A lower bound on a site's distance, carried from pixel to pixel. From the chords (prepareChords), made at p: the distance d[i] to each of the three
    /// nearest chords and its gradient g[i] there (the unit vector from the chord's nearest
    /// point; zero on the chord), and `rest`, the distance to the nearest other chord. A
    /// chord's distance is convex, so at any q it is at least d[i] + g[i].(q - p), and the
    /// others' at least rest - |q - p|; the site's distance at least the least of these less
    /// its chords' deviation. From an exact solve only: d[i] infinite, rest the bound at p.
    struct Ref {
        Vec3 p{0, 0, 0};
        double rest = -1; ///< < 0: none yet
        std::array<double, 3> d{kInf, kInf, kInf};
        std::array<Vec3, 3> g{};
        /// A bound that only holds by the triangle inequality (an exact solve's).
        static Ref triangle(const Vec3& p, double d) { return {p, d, {kInf, kInf, kInf}, {}}; }
        bool valid() const { return rest >= 0; }
        /// The lower bound at q, before the chords' deviation is taken off.
        double at(const Vec3& q) const
        {
            const Vec3 dq = q - p;
            double b = rest - length(dq);
            for (int i = 0; i < 3; ++i) b = std::min(b, d[i] + dot(g[i], dq));
            return b;
        }
    };
    /// Where the last certificate was made (time scaled) and its margin: the least of the
    /// other sites' slacks there (a lower bound on the site's distance less the owner's upper
    /// bound). Every distance moves by at most the distance moved, so at a point q with
    /// 2 |q - p| < margin the certified site is still strictly the nearest. 0: none.
    struct Certificate {
        Vec3 p{0, 0, 0};
        double margin = 0;
    };
    /// How near chords follow their span (time-scaled index units), and the most a span.
    static constexpr double kChordTolerance = 0.02;
    static constexpr int kMaxChords = 16;
    /// A worm's colour at a time, remembered.
    struct ColourMemo {
        std::int64_t worm = -1;
        double t = 0;
        Rgb colour{0, 0, 0};
    };
    /// A thread's buffers for tileSites and the pixel loop, reused from tile to tile (no
    /// allocation per tile).
    struct TileScratch {
        std::vector<Site> sites;
        std::vector<std::uint32_t> spans, tried, alive;
        std::vector<Ref> refs;
        std::vector<ColourMemo> memos;
        Certificate cert;
    };

    /// A straight piece of a span (time scaled, global time): from a along e, and 1 / |e|^2
    /// (0 for a point).
    struct Chord {
        double ax, ay, az, ex, ey, ez, inv;
    };
    /// Each span cut into chords within kChordTolerance of it (at most kMaxChords), and per
    /// site the largest deviation of its curve from its chords (rounding included), so that
    /// for any point p: distance to the chords - eps <= distance to the curve <= that + eps.
    void prepareChords()
    {
        const double k = mP.timeScale;
        mSpanChord.assign(1, 0);
        mChords.clear();
        mChordEps.assign(mWorms.size(), 0);
        for (std::uint32_t wi = 0; wi < mWorms.size(); ++wi) {
            const double dt = mWorms[wi].pose.dt;
            double eps = 0;
            for (const auto& sp : mSpans[wi].spans) {
                const auto dev = [](const double* c, double h0, double h) {
                    // the cubic on [h0, h0 + h], as a cubic in w in [0, 1]: its coefficients
                    // c2 and c3 bound the distance from the chord, |w (w - 1)| (c2 + c3 (1 + w))
                    const double c2 = h * h * (c[2] + 3 * c[3] * h0), c3 = h * h * h * c[3];
                    return 0.25 * std::max(std::abs(c2 + c3), std::abs(c2 + 2 * c3));
                };
                const double e1 = std::hypot(dev(sp.x, 0, 1), dev(sp.y, 0, 1));
                // pieces shrink the deviation with the square of their number
                const int m = int(std::clamp(std::ceil(std::sqrt(e1 / kChordTolerance)), 1.0, double(kMaxChords)));
                const auto at = [](const double* c, double v) { return ((c[3] * v + c[2]) * v + c[1]) * v + c[0]; };
                for (int i = 0; i < m; ++i) {
                    const double v0 = double(i) / m, v1 = double(i + 1) / m;
                    const double ax = at(sp.x, v0), ay = at(sp.y, v0), az = k * (sp.ta + v0 * (sp.tb - sp.ta) - dt);
                    const double bx = at(sp.x, v1), by = at(sp.y, v1), bz = k * (sp.ta + v1 * (sp.tb - sp.ta) - dt);
                    Chord c{ax, ay, az, bx - ax, by - ay, bz - az, 0};
                    const double l2 = c.ex * c.ex + c.ey * c.ey + c.ez * c.ez;
                    c.inv = l2 > 0 ? 1 / l2 : 0;
                    mChords.push_back(c);
                    const double mag = 1 + std::max({std::abs(ax), std::abs(ay), std::abs(az), std::abs(bx), std::abs(by), std::abs(bz)});
                    eps = std::max(eps, std::hypot(dev(sp.x, v0, v1 - v0), dev(sp.y, v0, v1 - v0)) + 1e-9 * mag);
                }
                mSpanChord.push_back(std::uint32_t(mChords.size()));
            }
            mChordEps[wi] = eps;
        }
    }

    /// A tile's site's chords seen from ps: the Ref of its three nearest and the rest.
    Ref chordRef(std::uint32_t worm, const std::uint32_t* spans, std::uint32_t count, const Vec3& ps) const
    {
        // the four least squared distances and, for the first three, the offsets from the chord
        std::array<double, 4> d2{kInf, kInf, kInf, kInf};
        std::array<Vec3, 3> off{};
        const std::uint32_t base = mBoxStart[worm];
        for (std::uint32_t i = 0; i < count; ++i) {
            const std::uint32_t b = base + spans[i];
            for (std::uint32_t j = mSpanChord[b]; j < mSpanChord[b + 1]; ++j) {
                const Chord& c = mChords[j];
                const double dx = ps.x - c.ax, dy = ps.y - c.ay, dz = ps.z - c.az;
                const double u = std::clamp((dx * c.ex + dy * c.ey + dz * c.ez) * c.inv, 0.0, 1.0);
                const double rx = dx - u * c.ex, ry = dy - u * c.ey, rz = dz - u * c.ez;
                const double e = rx * rx + ry * ry + rz * rz;
                if (!(e < d2[3])) continue;
                int at = 3;
                while (at > 0 && e < d2[at - 1]) {
                    d2[at] = d2[at - 1];
                    if (at < 3) off[at] = off[at - 1];
                    --at;
                }
                d2[at] = e;
                if (at < 3) off[at] = {rx, ry, rz};
            }
        }
        Ref r;
        r.p = ps;
        r.rest = std::sqrt(d2[3]);
        for (int i = 0; i < 3; ++i) {
            r.d[i] = std::sqrt(d2[i]);
            r.g[i] = r.d[i] > 0 && r.d[i] < kInf ? (1 / r.d[i]) * off[i] : Vec3{0, 0, 0};
        }
        return r;
    }

    /// Whether site `a` (the previous pixel's owner) is provably the one nearest p, strictly,
    /// within R2, by bounds: an upper bound U on its squared distance from its curve's point
    /// up to two Newton steps from the previous nearest one (span `span`, parameter `u`, both
    /// moved along), and for every other site a lower bound above U (its carried Ref, else a
    /// fresh one from its chords, which then becomes its Ref), with room for rounding. On
    /// success `cert` holds the ball around p where a stays the owner.
    bool certify(const std::vector<Site>& sites, const std::uint32_t* siteSpans, std::vector<Ref>& refs, std::size_t a,
                 std::uint32_t& span, double& u, const Vec3& p, const Vec3& ps, double k, double R2,
                 Certificate& cert) const
    {
        const W& wa = mWorms[sites[a].worm];
        const solids::CurveSpans& ca = mSpans[sites[a].worm];
        const auto& sp = ca.spans[span];
        const double px = p.x, py = p.y, pz = p.z + wa.pose.dt, L = sp.tb - sp.ta;
        // squared distance at parameter v of the span, and its first two derivatives' halves
        const auto at = [&](double v, double& f, double& fp) {
            const double X = ((sp.x[3] * v + sp.x[2]) * v + sp.x[1]) * v + sp.x[0] - px;
            const double Y = ((sp.y[3] * v + sp.y[2]) * v + sp.y[1]) * v + sp.y[0] - py;
            const double Z = k * (sp.ta + v * L - pz);
            const double X1 = (3 * sp.x[3] * v + 2 * sp.x[2]) * v + sp.x[1], Y1 = (3 * sp.y[3] * v + 2 * sp.y[2]) * v + sp.y[1];
            const double X2 = 6 * sp.x[3] * v + 2 * sp.x[2], Y2 = 6 * sp.y[3] * v + 2 * sp.y[2], Z1 = k * L;
            f = X * X1 + Y * Y1 + Z * Z1;
            fp = X1 * X1 + X * X2 + Y1 * Y1 + Y * Y2 + Z1 * Z1;
            return X * X + Y * Y + Z * Z;
        };
        double f, fp;
        double U = at(u, f, fp), best = u;
        for (int it = 0; it < 2 && fp > 0; ++it) { // Newton steps from the last nearest point
            const double v = std::clamp(best - f / fp, 0.0, 1.0);
            double f2, fp2;
            const double U2 = at(v, f2, fp2);
            if (!(U2 < U)) break;
            U = U2, best = v, f = f2, fp = fp2;
        }
        if (!(U <= R2) || !std::isfinite(U)) return false;
        const double magA = px * px + py * py + (k * pz) * (k * pz);
        const double rootU = std::sqrt(U);
        double minL = kInf; // the least lower bound on another site's distance
        for (std::size_t j = 0; j < sites.size(); ++j) {
            if (j == a) continue;
            const Site& st = sites[j];
            const W& w = mWorms[st.worm];
            const Vec3 pw{px, py, p.z + w.pose.dt};
            const double need = U + 1e-9 * (U + magA + pw.x * pw.x + pw.y * pw.y + (k * pw.z) * (k * pw.z));
            Ref& r = refs[j];
            const double eps = mChordEps[st.worm];
            if (r.valid()) { // a bound carried from an earlier pixel
                const double g = r.at(ps) - eps;
                if (g > 0 && g * g > need) {
                    minL = std::min(minL, g);
                    continue;
                }
            }
            r = chordRef(st.worm, siteSpans + st.first, st.count, ps); // fresh, within the chords' deviation
            const double g = r.d[0] - eps;
            if (!(g > 0 && g * g > need)) return false; // as near as a, or nearly: the exact search decides
            minL = std::min(minL, g);
        }
        // the ball's room for rounding, and within the radius
        const double room = 1e-7 * (1 + rootU + std::sqrt(magA));
        double m = minL - rootU - room;
        if (R2 < kInf) m = std::min(m, 2 * (std::sqrt(R2) - rootU) - room);
        cert.p = ps;
        cert.margin = m > 0 ? m : 0; // NaN: none
        // the next pixel starts from here, on the next span where this one's end is reached
        u = best;
        if (u >= 1 && span + 1 < ca.spans.size()) ++span, u = 0;
        else if (u <= 0 && span > 0) --span, u = 1;
        return true;
    }

    /// Calls fn(box) for the boxes of the grid's columns in rings around the columns of x/y
    /// range [lo, hi], ring r at least max(r - 1, 0) cells from that range, while
    /// more(gap) says a box at x/y distance `gap` from it could still matter.
    /// Only boxes whose time-scaled start lies in window() = [lo, hi] (a conservative range
    /// the caller derives from its cut; boxes outside it would be rejected by fn) are visited:
    /// the bins are sorted by start time.
    template <class More, class Win, class Fn>
    void ringBoxes(double lox, double loy, double hix, double hiy, More&& more, Win&& window, Fn&& fn) const
    {
        const auto col = [&](double v, int a) {
            return int(std::clamp(std::floor((v - mLo[a]) / mCell), 0.0, double(mN[a] - 1)));
        };
        const int c0x = col(lox, 0), c0y = col(loy, 1), c1x = col(hix, 0), c1y = col(hiy, 1);
        for (int r = 0;; ++r) {
            const double gap = std::max(r - 1, 0) * mCell;
            if (r > 0 && !more(gap)) break;
            const int ax = c0x - r, bx = c1x + r, ay = c0y - r, by = c1y + r;
            if (ax < 0 && ay < 0 && bx >= mN[0] && by >= mN[1] && r > 0) {
                // this ring is wholly outside; the previous one covered the grid
                break;
            }
            for (int y = std::max(0, ay); y <= std::min(mN[1] - 1, by); ++y)
                for (int x = std::max(0, ax); x <= std::min(mN[0] - 1, bx); ++x) {
                    if (r > 0 && x != ax && x != bx && y != ay && y != by) continue;
                    const auto& bin = mBins[std::size_t(y) * mN[0] + x];
                    const std::array<double, 2> w = window();
                    const auto byStart = [this](std::uint32_t b, double v) { return mBoxes[b].lo[2] < v; };
                    auto it = std::lower_bound(bin.begin(), bin.end(), w[0], byStart);
                    for (; it != bin.end() && mBoxes[*it].lo[2] <= w[1]; ++it) fn(*it);
                }
        }
    }

    /// The range of box starts (time scaled) that a box needs for its time gap to [tlo, thi]
    /// to be within sqrt(cut2): [tlo - sqrt(cut2) - the longest box, thi + sqrt(cut2)], widened
    /// for rounding. Boxes starting outside it are farther than the cut from every point there.
    std::array<double, 2> startWindow(double tlo, double thi, double cut2) const
    {
        if (!(cut2 < kInf)) return {-kInf, kInf};
        const double r = std::sqrt(cut2);
        const double pad = 1e-9 * (1 + r + mMaxLen + std::abs(tlo) + std::abs(thi));
        return {tlo - r - mMaxLen - pad, thi + r + pad};
    }

    /// The time-scaled gap from t to the slab of times of all boxes.
    double slabGap(double t) const { return t < mSlab[0] ? mSlab[0] - t : (t > mSlab[1] ? t - mSlab[1] : 0.0); }

    /// The sites that can be nearest (within R2) to some pixel of a tile. Exact pruning:
    /// q, the point of a trajectory nearest the tile's centre, bounds every pixel's nearest
    /// distance by |p - q|; a span box B can hold a pixel's nearest point only if
    /// dist^2(p, B) - |p - q|^2 <= 0 somewhere on the tile, and that function is concave along
    /// the plane (per axis: -(p - q)^2 inside the box's range, linear beyond, C1 at its ends), so
    /// its least value is at a corner of the tile's parallelogram. A box is also dropped when
    /// farther than the radius from the whole tile.
    __attribute__((noinline)) void tileSites(const std::array<Vec3, 4>& corner, const Box& tb, const Vec3& centre, double R2,
                   TileScratch& scratch) const
    {
        std::vector<Site>& out = scratch.sites;
        out.clear();
        scratch.spans.clear();
        if (mBoxes.empty()) return;
        const double k = mP.timeScale;
        // 1. The trajectory point nearest the centre (within R2), by rings of columns.
        const Vec3 cs{centre.x, centre.y, k * centre.z};
        const double cgap = slabGap(cs.z);
        double best = kInf, bestT = 0;
        std::int64_t bw = -1;
        std::vector<std::uint32_t>& tried = scratch.tried;
        tried.clear();
        ringBoxes(cs.x, cs.y, cs.x, cs.y,
                  [&](double gap) { return gap * gap + cgap * cgap <= std::min(best, R2) * kSlack; },
                  [&] { return startWindow(cs.z, cs.z, std::min(best, R2) * kSlack); },
                  [&](std::uint32_t b) {
                      const std::uint32_t wi = mBoxWorm[b];
                      const double cut = std::min(best, R2) * kSlack;
                      if (gap2(mBoxes[b], cs) > cut) return;
                      if (std::find(tried.begin(), tried.end(), wi) != tried.end()) return;
                      tried.push_back(wi);
                      const W& w = mWorms[wi];
                      const solids::CurvePoint c =
                          solids::nearestOnSpans(mSpans[wi], {centre.x, centre.y, centre.z + w.pose.dt}, k, cut);
                      if (c.distance2 <= R2 && (bw < 0 || c.distance2 < best)) {
                          best = c.distance2;
                          bestT = c.t;
                          bw = wi;
                      }
                  });
        // 2. The boxes that survive the corner test against q (and the radius).
        bool haveQ = bw >= 0;
        Vec3 q{0, 0, 0};
        double eq = 0; // room for q's rounding
        if (haveQ) {
            const W& w = mWorms[std::size_t(bw)];
            q = {w.px.at(bestT), w.py.at(bestT), k * (bestT - w.pose.dt)};
            eq = 1e-9 * (1 + std::max({std::abs(q.x), std::abs(q.y), std::abs(q.z)}));
            haveQ = std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z);
        }
        std::array<double, 4> qr2{kInf, kInf, kInf, kInf};
        double reach = R2 * kSlack; // x/y reach beyond which every box is dead
        if (haveQ) {
            double m = 0;
            for (int c = 0; c < 4; ++c) {
                const double dq = length(corner[c] - q) + eq;
                qr2[c] = dq * dq * kSlack;
                const double g = slabGap(corner[c].z);
                m = std::max(m, qr2[c] - g * g);
            }
            reach = std::min(reach, m);
        }
        std::vector<std::uint32_t>& alive = scratch.alive;
        alive.clear();
        const std::array<double, 2> window2 =
            startWindow(tb.lo[2], tb.hi[2], haveQ ? *std::max_element(qr2.begin(), qr2.end()) : R2 * kSlack);
        ringBoxes(tb.lo[0], tb.lo[1], tb.hi[0], tb.hi[1], [&](double gap) { return gap * gap <= reach; },
                  [&] { return window2; },
                  [&](std::uint32_t b) {
                      const Box& bx = mBoxes[b];
                      if (minDist2(tb, bx) > R2 * kSlack) return;
                      if (haveQ) {
                          bool dead = true;
                          for (int c = 0; c < 4 && dead; ++c) dead = gap2(bx, corner[c]) > qr2[c];
                          if (dead) return;
                      }
                      alive.push_back(b);
                  });
        std::sort(alive.begin(), alive.end());
        alive.erase(std::unique(alive.begin(), alive.end()), alive.end());
        // boxes are numbered worm by worm, span by span: group them
        for (std::uint32_t b : alive) {
            const std::uint32_t wi = mBoxWorm[b];
            if (out.empty() || out.back().worm != wi) out.push_back({wi, std::uint32_t(scratch.spans.size()), 0});
            scratch.spans.push_back(b - mBoxStart[wi]);
            ++out.back().count;
        }
    }

    /// The modulation factor at texel (x, y): bilinear, wrapping (as the rasteriser's cells).
    float modulation(double x, double y) const
    {
        const Texture& t = *mModulate;
        const double fx = x - 0.5, fy = y - 0.5;
        const double ix = std::floor(fx), iy = std::floor(fy);
        const double ax = fx - ix, ay = fy - iy;
        const auto wrap = [](long long v, int n) { return int(((v % n) + n) % n); };
        const auto at = [&](long long i, long long j) {
            return t.data[(std::size_t(wrap(j, t.height)) * t.width + wrap(i, t.width)) * t.channels];
        };
        const long long i0 = (long long)ix, j0 = (long long)iy;
        const double m = (1 - ay) * ((1 - ax) * at(i0, j0) + ax * at(i0 + 1, j0)) +
                         ay * ((1 - ax) * at(i0, j0 + 1) + ax * at(i0 + 1, j0 + 1));
        return float(1 - mP.textureStrength + mP.textureStrength * m);
    }
    VoronoiParams mP;
    TimeParams mTime;
    int mW, mH;
    std::vector<W> mWorms;
    TexturePtr mModulate;
    // the grid of span boxes (prepareGrid)
    std::once_flag mGridOnce;
    std::vector<solids::CurveSpans> mSpans; ///< per site, its trajectory prepared for nearestOnSpans
    std::vector<Box> mBoxes;
    std::vector<std::uint32_t> mBoxStart, mBoxWorm;
    std::vector<Chord> mChords;
    std::vector<std::uint32_t> mSpanChord; ///< box b's chords: mChords[mSpanChord[b], mSpanChord[b + 1])
    std::vector<double> mChordEps;         ///< per site
    std::vector<std::vector<std::uint32_t>> mBins;
    std::array<double, 3> mLo{}, mExt{};
    std::array<double, 2> mSlab{}; ///< the time-scaled t range of all boxes
    double mCell = 1;
    double mMaxLen = 0; ///< the longest box in (time-scaled) time
    int mN[2] = {1, 1};
};

} // namespace

std::unique_ptr<Style> makeVoronoi(const StyleParams& p, const Scene& s) { return std::make_unique<Voronoi>(p, s); }

} // namespace cubist::style::detail
