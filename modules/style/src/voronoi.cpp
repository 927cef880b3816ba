// Voronoi cells (Klein et al. 2002, section 4.2, @cite klein2002). On a time plane (frame(T)):
// each worm present at t contributes the tangent line through its position along its
// velocity; the back end gives every pixel the colour of the nearest line within the cone
// radius (Hoff et al.'s cones, computed exactly on the CPU). On any other plane: every pixel
// takes the worm whose whole trajectory (x(s), y(s), s) is nearest in 3D, time scaled by
// voronoi.time_scale pixels per frame (the 3D Voronoi cells the cones approximate), computed
// exactly against the curve (solids::nearestOnCurve) with a grid of span boxes for pruning.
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
        const double back = mP.extend == "both" || mP.extend == "backward" ? mP.extent : 0;
        const double fwd = mP.extend == "both" || mP.extend == "forward" ? mP.extent : 0;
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
        d = DrawList{};
        d.width = PW;
        d.height = PH;
        d.background = mP.background;
        PixelLayer layer;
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
        const int tilesX = (PW + kTile - 1) / kTile, tilesY = (PH + kTile - 1) / kTile;
        tbb::parallel_for(0, tilesX * tilesY, [&](int tile) {
            const int x0 = (tile % tilesX) * kTile, y0 = (tile / tilesX) * kTile;
            const int x1 = std::min(PW, x0 + kTile), y1 = std::min(PH, y0 + kTile);
            // the box of the tile's pixel centres (corners of a parallelogram), time scaled
            Box tb{{kInf, kInf, kInf}, {-kInf, -kInf, -kInf}};
            for (int cy : {y0, y1 - 1})
                for (int cx : {x0, x1 - 1}) {
                    const Vec3 p = plane.pixelCenter(cx, cy);
                    const Vec3 q{p.x, p.y, k * p.z};
                    for (int a = 0; a < 3; ++a) {
                        tb.lo[a] = std::min(tb.lo[a], q[a]);
                        tb.hi[a] = std::max(tb.hi[a], q[a]);
                    }
                }
            const std::vector<std::uint32_t> cand = candidates(tb, R2);
            std::vector<std::pair<double, std::uint32_t>> order;
            for (int y = y0; y < y1; ++y)
                for (int x = x0; x < x1; ++x) {
                    const Vec3 p = plane.pixelCenter(x, y);
                    const Vec3 ps{p.x, p.y, k * p.z};
                    order.clear();
                    for (std::uint32_t wi : cand) {
                        double lb = kInf;
                        for (std::uint32_t b = mBoxStart[wi]; b < mBoxStart[wi + 1]; ++b)
                            lb = std::min(lb, gap2(mBoxes[b], ps));
                        if (lb <= R2 * kSlack) order.push_back({lb, wi});
                    }
                    std::sort(order.begin(), order.end());
                    double best = kInf, bestS = 0;
                    std::int64_t bi = -1;
                    for (const auto& [lb, wi] : order) {
                        if (bi >= 0 && lb > best * kSlack) break;
                        const W& w = mWorms[wi];
                        const solids::CurvePoint c = solids::nearestOnCurve(
                            w.px, w.py, w.solid->t0, w.solid->t1, {p.x, p.y, p.z + w.pose.dt}, k);
                        if (!(c.distance2 <= R2)) continue;
                        if (bi < 0 || c.distance2 < best || (c.distance2 == best && wi < bi)) {
                            best = c.distance2;
                            bestS = c.t;
                            bi = wi;
                        }
                    }
                    if (bi < 0) continue;
                    const W& w = mWorms[std::size_t(bi)];
                    const std::size_t at = std::size_t(y) * PW + x;
                    Rgb col = saturate({float(w.r->at(bestS)), float(w.g->at(bestS)), float(w.b->at(bestS))},
                                       mP.saturation);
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
    static constexpr int kTile = 8;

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
    /// Nearest and farthest squared distances between the points of two boxes.
    static double minDist2(const Box& a, const Box& b)
    {
        double s = 0;
        for (int i = 0; i < 3; ++i) {
            const double g = std::max({0.0, a.lo[i] - b.hi[i], b.lo[i] - a.hi[i]});
            s += g * g;
        }
        return s;
    }
    static double maxDist2(const Box& a, const Box& b)
    {
        double s = 0;
        for (int i = 0; i < 3; ++i) {
            const double g = std::max(std::abs(a.hi[i] - b.lo[i]), std::abs(b.hi[i] - a.lo[i]));
            s += g * g;
        }
        return s;
    }

    /// The span boxes of every site (time scaled) and a uniform grid over them, built once.
    void prepareGrid()
    {
        std::call_once(mGridOnce, [this] {
            const double k = mP.timeScale;
            mBoxStart.assign(1, 0);
            for (const W& w : mWorms) {
                for (const auto& b : solids::spanBoxes(w.px, w.py, w.solid->t0, w.solid->t1))
                    mBoxes.push_back({{b.lo.x, b.lo.y, k * (b.lo.z - w.pose.dt)}, {b.hi.x, b.hi.y, k * (b.hi.z - w.pose.dt)}});
                mBoxStart.push_back(std::uint32_t(mBoxes.size()));
            }
            for (int a = 0; a < 3; ++a) {
                mLo[a] = kInf;
                double hi = -kInf;
                for (const Box& b : mBoxes) {
                    mLo[a] = std::min(mLo[a], b.lo[a]);
                    hi = std::max(hi, b.hi[a]);
                }
                mExt[a] = std::max(hi - mLo[a], 0.0);
            }
            // about two boxes a cell, at most 128 cells a side
            double vol = 1;
            int live = 0;
            for (int a = 0; a < 3; ++a)
                if (mExt[a] > 0) vol *= mExt[a], ++live;
            mCell = live ? std::pow(vol / std::max<std::size_t>(1, mBoxes.size() / 2), 1.0 / live) : 1.0;
            for (int a = 0; a < 3; ++a) {
                if (mExt[a] > 0) mCell = std::max(mCell, mExt[a] / 128);
            }
            if (!(mCell > 0) || !std::isfinite(mCell)) mCell = 1;
            for (int a = 0; a < 3; ++a) mN[a] = std::max(1, std::min(128, int(std::ceil(mExt[a] / mCell)) + 0));
            mBins.assign(std::size_t(mN[0]) * mN[1] * mN[2], {});
            for (std::uint32_t wi = 0; wi < mWorms.size(); ++wi)
                for (std::uint32_t b = mBoxStart[wi]; b < mBoxStart[wi + 1]; ++b) {
                    int c0[3], c1[3];
                    cellRange(mBoxes[b], c0, c1);
                    for (int z = c0[2]; z <= c1[2]; ++z)
                        for (int y = c0[1]; y <= c1[1]; ++y)
                            for (int x = c0[0]; x <= c1[0]; ++x) mBins[bin(x, y, z)].push_back(b);
                }
            mBoxWorm.resize(mBoxes.size());
            for (std::uint32_t wi = 0; wi < mWorms.size(); ++wi)
                for (std::uint32_t b = mBoxStart[wi]; b < mBoxStart[wi + 1]; ++b) mBoxWorm[b] = wi;
        });
    }
    std::size_t bin(int x, int y, int z) const { return (std::size_t(z) * mN[1] + y) * mN[0] + x; }
    void cellRange(const Box& b, int* c0, int* c1) const
    {
        for (int a = 0; a < 3; ++a) {
            const auto idx = [&](double v) {
                const double f = std::floor((v - mLo[a]) / mCell);
                return int(std::clamp(f, 0.0, double(mN[a] - 1)));
            };
            c0[a] = idx(b.lo[a]);
            c1[a] = idx(b.hi[a]);
        }
    }

    /// The sites that can be nearest (within R2) to some point of the tile box: every site
    /// with a span box no farther than the least upper bound any box gives. Exact pruning: a
    /// box outside the grid cells searched is at least (ring - 1) cells from the tile box.
    std::vector<std::uint32_t> candidates(const Box& tb, double R2) const
    {
        std::vector<std::uint32_t> out;
        if (mBoxes.empty()) return out;
        int c0[3], c1[3];
        cellRange(tb, c0, c1);
        double bound = R2;
        std::vector<std::uint32_t> seen;
        const int maxRing = std::max({mN[0], mN[1], mN[2]});
        for (int r = 0; r <= maxRing; ++r) {
            const double reach = (r - 1) * mCell;
            if (r > 0 && reach > 0 && reach * reach > bound * kSlack) break;
            const int lo[3] = {c0[0] - r, c0[1] - r, c0[2] - r}, hi[3] = {c1[0] + r, c1[1] + r, c1[2] + r};
            bool any = false;
            for (int z = std::max(0, lo[2]); z <= std::min(mN[2] - 1, hi[2]); ++z)
                for (int y = std::max(0, lo[1]); y <= std::min(mN[1] - 1, hi[1]); ++y)
                    for (int x = std::max(0, lo[0]); x <= std::min(mN[0] - 1, hi[0]); ++x) {
                        const bool shell = x == lo[0] || x == hi[0] || y == lo[1] || y == hi[1] || z == lo[2] || z == hi[2];
                        if (r > 0 && !shell) continue;
                        any = true;
                        for (std::uint32_t b : mBins[bin(x, y, z)]) {
                            seen.push_back(b);
                            bound = std::min(bound, maxDist2(tb, mBoxes[b]));
                        }
                    }
            if (!any && r > 0) break; // the rings have left the grid
        }
        std::sort(seen.begin(), seen.end());
        seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
        for (std::uint32_t b : seen)
            if (minDist2(tb, mBoxes[b]) <= bound * kSlack) out.push_back(mBoxWorm[b]);
        std::sort(out.begin(), out.end());
        out.erase(std::unique(out.begin(), out.end()), out.end());
        return out;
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
    std::vector<Box> mBoxes;
    std::vector<std::uint32_t> mBoxStart, mBoxWorm;
    std::vector<std::vector<std::uint32_t>> mBins;
    std::array<double, 3> mLo{}, mExt{};
    double mCell = 1;
    int mN[3] = {1, 1, 1};
};

} // namespace

std::unique_ptr<Style> makeVoronoi(const StyleParams& p, const Scene& s) { return std::make_unique<Voronoi>(p, s); }

} // namespace cubist::style::detail
