// Voronoi cells (Klein et al. 2002, section 4.2, @cite klein2002). On a time plane (frame(T)):
// each worm present at t contributes the tangent line through its position along its
// velocity; the back end gives every pixel the colour of the nearest line within the cone
// radius (Hoff et al.'s cones, computed exactly on the CPU). On any other plane: every pixel
// takes the worm whose whole trajectory (x(s), y(s), s) is nearest in 3D, time scaled by
// voronoi.time_scale pixels per frame (the 3D Voronoi cells the cones approximate), computed
// exactly against the curve (solids::nearestOnSpans), per tile (about 8x8 time-scaled units,
// whatever the pixel steps) only against the span boxes that survive an exact corner test
// (tileSites), found in a grid of x/y columns once per coarse tile of 2x2 tiles (each ring of
// columns reading only the box starts its gap leaves in reach) and pruned again per tile among
// the coarse tile's boxes (childSites). Most pixels never solve: each span is also cut into
// chords within 0.02 of it, whose distances bound the curve's on both sides, and a site whose
// tile lies wholly where its end (or start) is provably nearest (apexOf: the cone of its speed
// bound from that end) is bounded by that point exactly (and the searches for a tile's centre
// take that point without a solve, apexNearest). A whole tile is owned at once where its
// centre's owner is certified at its corners (certifyTile). Else, where every site is bounded
// by its apex (beyond the lives), every pixel takes the sites' distances in one vectorised pass
// (pixelBounds); elsewhere the tile is halved into blocks, each owned whole where the site
// nearest its centre by the bounds is certified at its corners, and only the pixels of the
// smallest blocks that fail take that pass. A pixel whose least bound's site is nearer than
// every other's by more than their deviations is owned without a solve, the rest solve.
// A style file's data.colour colours each cell by a field along its worm (a track of that
// name) through the transfer function: at the worm's point at the plane's time on a time
// plane, at the pixel's time (held within the worm's life) on any other.
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/draw/brushes.h>
#include <cubist/solids/curve_geometry.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <mutex>
#include <utility>
#include <tbb/parallel_for.h>
#include <variant>

namespace cubist::style::detail {

namespace {

class Voronoi final : public Style {
public:
    const char* name() const override { return "voronoi"; }
    Voronoi(const StyleParams& p, const Scene& s) : mP(p.voronoi), mTime(p.time), mW(s.width), mH(s.height)
    {
        const auto worms = wormsOf(s, "voronoi");
        // data.colour: each cell takes the field's value along its worm (a track of that name)
        // through the transfer function, where it would take the worm's r, g, b
        mColourBy = trackColour(p, worms, s, "voronoi");
        for (const auto* so : worms) {
            if (mP.fraction < 1 && unit(so->id, 102) >= mP.fraction) continue;
            mWorms.push_back({so, &so->track("x"), &so->track("y"), &so->track("r"), &so->track("g"), &so->track("b"),
                              poseOf(p.transform, so->id, s.width, s.height),
                              solidId(s, so), {}, {},
                              mColourBy ? &so->track(p.data.colour.field) : nullptr});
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
            c.colour = saturate(colourAt(w, ts), mP.saturation);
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
        // first: neighbours share sites and colours.
        const double su = length(Vec3{plane.du.x, plane.du.y, k * plane.du.z});
        const double sv = length(Vec3{plane.dv.x, plane.dv.y, k * plane.dv.z});
        const auto tileSide = [](double step) {
            return step > 0 && std::isfinite(step) ? int(std::clamp(std::round(kTile / step), 1.0, double(kMaxTileSide))) : kTile;
        };
        const int TX = tileSide(su), TY = tileSide(sv);
        const bool alongRows = su <= sv; // the fast axis: x (rows) or y (columns)
        const int tilesX = (PW + TX - 1) / TX, tilesY = (PH + TY - 1) / TY;
        // The pixel centres of [x0, x1) x [y0, y1) span a parallelogram: its corners (time
        // scaled), their box, and its centre (index space).
        const auto geometry = [&](int x0, int y0, int x1, int y1, std::array<Vec3, 4>& corner, Box& tb, Vec3& centre) {
            tb = Box{{kInf, kInf, kInf}, {-kInf, -kInf, -kInf}};
            centre = Vec3{0, 0, 0};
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
        };
        // a tile's sites: searched in the grid (tileSites), or, inside a coarse tile whose
        // search left its boxes in scratch.coarse, among those alone (childSites)
        const auto drawTile = [&](int x0, int y0, int x1, int y1, bool child, TileScratch& scratch) {
            std::array<Vec3, 4> corner;
            Box tb;
            Vec3 centre;
            geometry(x0, y0, x1, y1, corner, tb, centre);
            if (child)
                childSites(corner, tb, centre, R2, scratch);
            else
                tileSites(corner, tb, centre, R2, scratch);
            const std::vector<Site>& sites = scratch.sites;
            const std::uint32_t* siteSpans = scratch.spans.data();
            const int nFast = alongRows ? x1 - x0 : y1 - y0, nSlow = alongRows ? y1 - y0 : x1 - x0;
            const std::size_t n = std::size_t(nFast) * nSlow, ns = sites.size();
            if (ns == 0) return; // no site within the radius of any pixel here
            TileScratch& S = scratch;
            // Sites whose nearest point is their end (or start) at every pixel here (apexOf)
            // are bounded exactly by that point instead of their chords.
            S.apex.resize(ns);
            bool allApex = true;
            for (std::size_t j = 0; j < ns; ++j) {
                S.apex[j] = std::int8_t(apexOf(sites[j].worm, corner));
                allApex = allApex && S.apex[j] >= 0;
            }
            // The pixels' centres, slow axis by fast axis, time scaled (a worm's shift cancels
            // in differences), and their plane time; pixel i is (fi, si) = (i % nFast, i / nFast).
            S.px.resize(n), S.py.resize(n), S.pz.resize(n), S.pt.resize(n);
            {
                // as plane.pixelCenter computes them, term by term
                const Vec3 o = plane.origin, du = plane.du, dv = plane.dv;
                for (int si = 0; si < nSlow; ++si) {
                    double *qx = S.px.data() + std::size_t(si) * nFast, *qy = S.py.data() + std::size_t(si) * nFast;
                    double *qz = S.pz.data() + std::size_t(si) * nFast, *qt = S.pt.data() + std::size_t(si) * nFast;
                    if (alongRows) {
                        const double b = y0 + si + 0.5;
                        for (int fi = 0; fi < nFast; ++fi) {
                            const double a = x0 + fi + 0.5, z = o.z + a * du.z + b * dv.z;
                            qx[fi] = o.x + a * du.x + b * dv.x, qy[fi] = o.y + a * du.y + b * dv.y, qz[fi] = k * z, qt[fi] = z;
                        }
                    } else {
                        const double a = x0 + si + 0.5;
                        for (int fi = 0; fi < nFast; ++fi) {
                            const double b = y0 + fi + 0.5, z = o.z + a * du.z + b * dv.z;
                            qx[fi] = o.x + a * du.x + b * dv.x, qy[fi] = o.y + a * du.y + b * dv.y, qz[fi] = k * z, qt[fi] = z;
                        }
                    }
                }
            }
            // the largest coordinate, for rounding: affine in the pixel, so largest at a corner
            double mag = 0;
            for (const Vec3& c : corner) mag = std::max({mag, std::abs(c.x), std::abs(c.y), std::abs(c.z)});
            mag *= 1 + 1e-12;
            const double room = 1e-8 * (1 + mag);
            S.mag = mag;
            const double radius = std::sqrt(R2); // infinite without one
            // Each pixel's owner is decided by the chords (prepareChords) wherever they can:
            // a site's distance lies within its chords' deviation eps of its chords' distance,
            // so where the site nearest by its chords is nearer by more than the two sites'
            // eps (and room for rounding) than every other site's chords, it is strictly the
            // nearest. The whole tile at once where the centre's owner is certified at its
            // corners (certifyTile). Elsewhere, the exact search.
            std::int64_t whole = -1;
            if (S.owner >= 0)
                for (std::size_t a = 0; a < ns && whole < 0; ++a)
                    if (sites[a].worm == std::uint32_t(S.owner) && certifyTile(corner, sites, siteSpans, S.apex, a, S.q, 0, R2))
                        whole = std::int64_t(a);
            double epsMax = 0; // the largest deviation (an apex's: rounding alone)
            for (std::size_t j = 0; j < ns; ++j)
                epsMax = std::max(epsMax, S.apex[j] >= 0 ? 1e-9 * (mCones[sites[j].worm].mag + mag) : mChordEps[sites[j].worm]);
            const double mu = 2 * epsMax + room;
            bool blocks = false;
            if (whole < 0) {
                if (allApex) {
                    // every site is bounded exactly by its apex: every pixel's bounds at once
                    // (cheaper than blocks' certificates, and vectorised)
                    pixelBounds(sites, siteSpans, nullptr, n, S);
                } else {
                    // Blocks of the tile, halved while they fail: a block is owned whole where
                    // the site of the least upper bound at its centre is certified at its corners
                    // (certifyTile, from that site's nearest chord point or its apex); blocks of at
                    // most kLeaf pixels that fail take every pixel's chord bounds.
                    blocks = true;
                    S.own.assign(n, -1);
                    S.lo1.resize(n), S.lo2.resize(n), S.a1.resize(n), S.gi.resize(n);
                    S.idx.clear();
                    const auto at = [&](int si, int fi) { return std::size_t(si) * nFast + std::size_t(fi); };
                    const auto block = [&](auto& me, int f0, int f1, int s0, int s1) -> void {
                        if ((f1 - f0) * (s1 - s0) <= kLeaf) {
                            for (int si = s0; si < s1; ++si)
                                for (int fi = f0; fi < f1; ++fi) S.idx.push_back(std::uint32_t(at(si, fi)));
                            return;
                        }
                        std::array<Vec3, 4> bc;
                        {
                            int c = 0;
                            for (int si : {s0, s1 - 1})
                                for (int fi : {f0, f1 - 1}) {
                                    const std::size_t i = at(si, fi);
                                    bc[c++] = {S.px[i], S.py[i], S.pz[i]};
                                }
                        }
                        const Vec3 mid = 0.25 * (bc[0] + bc[1] + bc[2] + bc[3]);
                        double bestUp = kInf, epsA = 0;
                        std::size_t a = 0;
                        Vec3 q{0, 0, 0};
                        for (std::size_t j = 0; j < ns; ++j) {
                            Vec3 qj;
                            double eps = 0, d2;
                            if (S.apex[j] >= 0) {
                                qj = mCones[sites[j].worm].e[S.apex[j]];
                                d2 = dot(mid - qj, mid - qj);
                            } else {
                                eps = mChordEps[sites[j].worm];
                                d2 = nearestChordPoint(sites[j], siteSpans, mid, qj);
                            }
                            const double up = std::sqrt(d2) + eps;
                            if (up < bestUp) bestUp = up, a = j, q = qj, epsA = eps;
                        }
                        if (certifyTile(bc, sites, siteSpans, S.apex, a, q, epsA, R2)) {
                            for (int si = s0; si < s1; ++si)
                                for (int fi = f0; fi < f1; ++fi) S.own[at(si, fi)] = std::int64_t(a);
                            return;
                        }
                        const int fm = f1 - f0 > 1 ? (f0 + f1) / 2 : f1, sm = s1 - s0 > 1 ? (s0 + s1) / 2 : s1;
                        for (const auto& [a0, b0, a1, b1] : {std::array<int, 4>{f0, s0, fm, sm}, {fm, s0, f1, sm}, {f0, sm, fm, s1}, {fm, sm, f1, s1}})
                            if (a0 < a1 && b0 < b1) me(me, a0, a1, b0, b1);
                    };
                    block(block, 0, nFast, 0, nSlow);
                    if (!S.idx.empty()) pixelBounds(sites, siteSpans, S.idx.data(), S.idx.size(), S);
                }
            }
            const std::size_t nb = blocks ? S.idx.size() : n; // pixelBounds' pixels
            std::vector<ColourMemo>& memos = S.memos; // indexed by the pixel's place along the fast axis
            memos.assign(std::size_t(nFast), ColourMemo{});
            ColourMemo last;
            const std::size_t step = alongRows ? 1 : std::size_t(PW); // along the fast axis, in the layer
            for (int si = 0; si < nSlow; ++si) {
                std::size_t at = alongRows ? std::size_t(y0 + si) * PW + x0 : std::size_t(y0) * PW + x0 + si;
                for (int fi = 0; fi < nFast; ++fi, at += step) {
                    const std::size_t i = std::size_t(si) * nFast + fi;
                    const int x = alongRows ? x0 + fi : x0 + si, y = alongRows ? y0 + si : y0 + fi;
                    std::int64_t bsite = whole;
                    if (bsite < 0 && blocks) bsite = S.own[i]; // its block's
                    if (bsite < 0) {
                        // m1 and m2 the least two squared chord (or apex) distances, m1 that of a1:
                        // a1 is strictly the nearest where every other site's chords are more than
                        // mu (the two sites' eps and room) farther than a1's
                        const double m1 = S.lo1[i], m2 = S.lo2[i];
                        const double d1 = std::sqrt(m1), up = d1 + mu;
                        if (m2 > up * up && up <= radius) {
                            bsite = std::int64_t(S.a1[i]); // certified by the chords
                        } else if (d1 - epsMax > radius + room) {
                            continue; // every site is beyond the radius
                        } else {
                            bsite = exactSite(plane.pixelCenter(x, y), sites, siteSpans, S, std::size_t(S.a1[i]), blocks ? S.gi[i] : i, nb, R2);
                            if (bsite < 0) continue;
                        }
                    }
                    const std::size_t bi = sites[std::size_t(bsite)].worm;
                    const W& w = mWorms[bi];
                    // the worm's colour at the pixel's time, held beyond its life (as a time
                    // plane colours a cell: the worm at the plane's time)
                    const double tc = std::clamp(S.pt[i] + w.pose.dt, w.solid->t0, w.solid->t1);
                    // each place along the fast axis remembers its last colour: where t is
                    // constant across that axis, the next row (or column) reuses it (and along
                    // it, the previous pixel's)
                    ColourMemo& memo = memos[std::size_t(fi)];
                    if (memo.worm != std::int64_t(bi) || memo.t != tc) {
                        if (last.worm == std::int64_t(bi) && last.t == tc)
                            memo = last;
                        else
                            memo = {std::int64_t(bi), tc, saturate(colourAt(w, tc), mP.saturation)};
                    }
                    last = memo;
                    Rgb col = memo.colour;
                    if (mModulate) {
                        const auto& an = anchor[bi];
                        const float f = modulation((x + 0.5 - an[0]) * mP.textureScale + mModulate->width / 2.0,
                                                   (y + 0.5 - an[1]) * mP.textureScale + mModulate->height / 2.0);
                        for (float& v : col) v *= f;
                    }
                    layer.colour[at] = col;
                    layer.opacity[at] = 1;
                    layer.id[at] = w.index;
                }
            }
        };
        // Coarse tiles of kCoarse x kCoarse tiles: one search in the grid for the coarse tile
        // (tileSites on its parallelogram, which holds its tiles'), whose kept boxes hold every
        // span that can be nearest to any point of it; each of its tiles then prunes those
        // alone (childSites), walked in a loop so that neighbours follow each other.
        const int coarseX = (tilesX + kCoarse - 1) / kCoarse, coarseY = (tilesY + kCoarse - 1) / kCoarse;
        tbb::parallel_for(0, coarseX * coarseY, [&](int ct) {
            thread_local TileScratch scratch; // buffers only, cleared by tileSites and childSites
            const int tx0 = (ct % coarseX) * kCoarse, ty0 = (ct / coarseX) * kCoarse;
            const int ntx = std::min(kCoarse, tilesX - tx0), nty = std::min(kCoarse, tilesY - ty0);
            const bool shared = ntx * nty > 1;
            if (shared) {
                std::array<Vec3, 4> corner;
                Box tb;
                Vec3 centre;
                geometry(tx0 * TX, ty0 * TY, std::min(PW, (tx0 + ntx) * TX), std::min(PH, (ty0 + nty) * TY), corner, tb, centre);
                tileSites(corner, tb, centre, R2, scratch, true);
            }
            for (int j = 0; j < nty; ++j)
                for (int i0 = 0; i0 < ntx; ++i0) {
                    const int i = j % 2 ? ntx - 1 - i0 : i0; // boustrophedon
                    const int x0 = (tx0 + i) * TX, y0 = (ty0 + j) * TY;
                    drawTile(x0, y0, std::min(PW, x0 + TX), std::min(PH, y0 + TY), shared, scratch);
                }
        });
        d.layers.emplace_back(std::move(layer));
    }

private:
    static constexpr double kInf = std::numeric_limits<double>::infinity();
    /// Lower bounds are compared with this slack, so that rounding never prunes a tie.
    static constexpr double kSlack = 1 + 1e-9;
    /// A tile's side in time-scaled index units (8x8 pixels at unit steps; 6 and 12 measured
    /// slower on the oblique plane), and the most pixels a side.
    static constexpr int kTile = 8;
    static constexpr int kMaxTileSide = 128;
    /// A tile that its centre's site does not own whole is halved into blocks down to this
    /// many pixels, whose failures take every pixel's chord bounds.
    static constexpr int kLeaf = 8;
    /// Tiles a side of a coarse tile, whose one search in the grid its tiles share (2: 174M
    /// instructions an oblique frame; 3 and 4: 182M and 201M; 2x1, 1x2 and 3x2: 181M, 177M, 181M).
    static constexpr int kCoarse = 2;

    struct W {
        const solids::Solid* solid;
        const solids::Track *x, *y, *r, *g, *b;
        Pose pose;
        std::uint32_t index;
        solids::Track px{}, py{}; ///< x and y with jitter and pose
        const solids::Track* data = nullptr; ///< data.colour's field along the worm (null: off)
    };
    /// A worm's colour at track time t: its r, g, b, or data.colour's field through the
    /// transfer function.
    Rgb colourAt(const W& w, double t) const
    {
        if (!w.data) return {float(w.r->at(t)), float(w.g->at(t)), float(w.b->at(t))};
        const auto c = mColourBy->linear(w.data->at(t));
        return {float(c[0]), float(c[1]), float(c[2])};
    }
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
        std::vector<std::uint32_t> coarse, coarseSpan; ///< a coarse tile's kept boxes, and each one's span in its worm
        struct Group {
            double gap2;                 ///< the least squared gap of its boxes to the tile's centre
            std::uint32_t first, count; ///< its boxes: coarse[first, first + count)
        };
        std::vector<Group> groups; ///< childSites: the coarse boxes by worm
        std::vector<ColourMemo> memos;
        std::vector<double> px, py, pz, pt; ///< the pixels' centres, time scaled (pz) and not (pt)
        /// per pixel: the least and second least squared chord (or apex) distance over the
        /// sites (lo1, lo2) and the least one's site (a1), and each site's (lb, site by site)
        std::vector<double> lo1, lo2, a1, lb; ///< lb: in pixelBounds' order (gi)
        std::vector<double> gx, gy, gz;  ///< pixelBounds' pixels, gathered
        std::vector<double> g1, g2, ga;  ///< and their lo1, lo2 and a1
        std::vector<std::uint32_t> idx;  ///< the pixels pixelBounds takes (blocks)
        std::vector<std::uint32_t> gi;   ///< per pixel: its place in idx (where it is there)
        std::vector<std::int64_t> own;   ///< per pixel: its block's site (-1: none)
        std::vector<std::int8_t> apex; ///< per site: apexOf on the tile
        double mag = 0;                ///< the pixels' largest coordinate
        std::int64_t owner = -1; ///< tileSites: the worm nearest the tile's centre (-1: none), and
        Vec3 q{0, 0, 0};         ///< its point nearest the centre (time scaled)
    };

    /// A straight piece of a span (time scaled, global time): from a along e, and 1 / |e|^2
    /// (0 for a point).
    struct Chord {
        double ax, ay, az, ex, ey, ez, inv;
        /// The squared distance from (x, y, z) (time scaled). By value and branch free, so
        /// that pixelBounds' loop over a tile's pixels vectorises.
        double distance2(double x, double y, double z) const
        {
            const double dx = x - ax, dy = y - ay, dz = z - az;
            const double u0 = (dx * ex + dy * ey + dz * ez) * inv;
            const double u1 = u0 > 0 ? u0 : 0.0;
            const double u = u1 < 1 ? u1 : 1.0;
            const double rx = dx - u * ex, ry = dy - u * ey, rz = dz - u * ez;
            return rx * rx + ry * ry + rz * rz;
        }
    };
    /// A site's ends (time scaled: e[0] its start, e[1] its end) and the slope v of the cones
    /// from them that hold its trajectory (x/y units per time-scaled unit; infinite: none).
    struct Cone {
        Vec3 e[2];
        double v = kInf;
        double mag = 1; ///< 1 + the largest coordinate of e, for rounding
    };
    /// The chords of span `span` of worm `worm`: mChords[first, second).
    std::pair<std::uint32_t, std::uint32_t> chordsOf(std::uint32_t worm, std::uint32_t span) const
    {
        const std::uint32_t b = mBoxStart[worm] + span;
        return {mSpanChord[b], mSpanChord[b + 1]};
    }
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
        prepareCones();
    }

    /// Per site, its trajectory's two ends (time scaled, plane time) and a bound on its speed
    /// over its whole life, in x/y units per time-scaled unit: the trajectory lies inside the
    /// cone of that slope opening backward in time from its end, and forward from its start.
    void prepareCones()
    {
        const double k = mP.timeScale;
        mCones.assign(mWorms.size(), Cone{});
        for (std::uint32_t wi = 0; wi < mWorms.size(); ++wi) {
            const auto& spans = mSpans[wi].spans;
            Cone& c = mCones[wi];
            if (spans.empty()) {
                c.v = kInf;
                continue;
            }
            const double dt = mWorms[wi].pose.dt;
            const auto at = [](const double* q, double s) { return ((q[3] * s + q[2]) * s + q[1]) * s + q[0]; };
            const auto& a = spans.front();
            const auto& b = spans.back();
            c.e[0] = {at(a.x, 0), at(a.y, 0), k * (a.ta - dt)};
            c.e[1] = {at(b.x, 1), at(b.y, 1), k * (b.tb - dt)};
            double v = 0; // the largest speed, in index units per frame
            for (const auto& sp : spans) {
                // the derivative in s, a quadratic, is bounded by its Bernstein coefficients
                const auto most = [](const double* q) {
                    return std::max({std::abs(q[1]), std::abs(q[1] + q[2]), std::abs(q[1] + 2 * q[2] + 3 * q[3])});
                };
                const double mx = most(sp.x), my = most(sp.y), h = sp.tb - sp.ta;
                if (mx == 0 && my == 0) continue; // a still piece (a one-frame worm's point)
                v = std::max(v, h > 0 ? std::sqrt(mx * mx + my * my) / h : kInf);
            }
            // per time-scaled unit, widened for rounding
            c.v = v > 0 ? v / k * (1 + 1e-9) : 0.0;
            for (const Vec3& e : c.e) c.mag = std::max({c.mag, 1 + std::abs(e.x), 1 + std::abs(e.y), 1 + std::abs(e.z)});
            if (!std::isfinite(c.v) || !finite3(c.e[0]) || !finite3(c.e[1])) c.v = kInf;
        }
    }

    static bool finite3(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

    /// Whether every point of a tile (the parallelogram of its corners) lies where site `w`'s
    /// nearest point is provably the end (1) or the start (0) of its trajectory (-1: neither).
    /// For the end: with slope v the trajectory lies in the cone {|xy - e_xy| <= v (e_z - z)},
    /// so a point p with dz = p_z - e_z >= 0 is at least its distance to that cone from every
    /// trajectory point; where v |p_xy - e_xy| <= dz the cone's nearest point is its apex e,
    /// a point of the trajectory: e is nearest. v |p_xy - e_xy| - dz is convex along the
    /// plane, so it holds on the whole tile when it holds at the corners.
    int apexOf(std::uint32_t w, const std::array<Vec3, 4>& corner) const
    {
        const Cone& c = mCones[w];
        bool end = true, start = true;
        for (const Vec3& p : corner) {
            const double x1 = p.x - c.e[1].x, y1 = p.y - c.e[1].y, x0 = p.x - c.e[0].x, y0 = p.y - c.e[0].y;
            end = end && c.v * std::sqrt(x1 * x1 + y1 * y1) <= p.z - c.e[1].z;
            start = start && c.v * std::sqrt(x0 * x0 + y0 * y0) <= c.e[0].z - p.z;
        }
        return end ? 1 : (start ? 0 : -1);
    }

    /// Where site w's nearest point to p (time scaled) is provably its end or its start (apexOf's
    /// cone test at p alone): true, with that point's squared distance and track time in c
    /// (for the searches of q, any point of a trajectory: not for the exact search).
    bool apexNearest(std::uint32_t w, const Vec3& p, solids::CurvePoint& c) const
    {
        const Cone& cn = mCones[w];
        const auto& spans = mSpans[w].spans;
        if (spans.empty()) return false;
        for (int end = 1; end >= 0; --end) {
            const Vec3 d = p - cn.e[end];
            const double dz = end ? d.z : -d.z;
            if (cn.v * std::sqrt(d.x * d.x + d.y * d.y) <= dz) {
                c.distance2 = dot(d, d);
                c.t = end ? spans.back().tb : spans.front().ta;
                return true;
            }
        }
        return false;
    }

    /// Calls fn(box) for the boxes of the grid's columns in rings around the columns of x/y
    /// range [lo, hi], ring r at least max(r - 1, 0) cells from that range, while
    /// more(gap) says a box at x/y distance `gap` from it could still matter.
    /// Only boxes whose time-scaled start lies in window(gap) = [lo, hi] (a conservative range
    /// the caller derives from its cut and the ring's gap; boxes outside it would be rejected
    /// by fn) are visited: the bins are sorted by start time.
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
                    const std::array<double, 2> w = window(gap);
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
        if (cut2 < 0) return {kInf, -kInf}; // none
        const double r = std::sqrt(cut2);
        const double pad = 1e-9 * (1 + r + mMaxLen + std::abs(tlo) + std::abs(thi));
        return {tlo - r - mMaxLen - pad, thi + r + pad};
    }

    /// The time-scaled gap from t to the slab of times of all boxes.
    double slabGap(double t) const { return t < mSlab[0] ? mSlab[0] - t : (t > mSlab[1] ? t - mSlab[1] : 0.0); }

    /// For the tile's pixels idx[0, count) (all n of them, in order, where idx is null), each
    /// site's squared distance to its chords on its spans (an apex site's: to its apex, apexOf),
    /// kept site by site in S.lb (in idx's order; S.gi maps a pixel to it), and at each pixel's
    /// place in S the least two of them (lo1, lo2) and the least one's site (a1, the first on
    /// ties). Branch free over the pixels, so that the loops vectorise: cloned for AVX2 (four
    /// lanes; no FMA, so the same results as SSE2's), chosen at load.
    __attribute__((noinline, target_clones("avx2", "default"))) void pixelBounds(const std::vector<Site>& sites, const std::uint32_t* siteSpans,
                                                                              const std::uint32_t* idx, std::size_t count, TileScratch& S) const
    {
        const std::size_t ns = sites.size();
        const double *px = S.px.data(), *py = S.py.data(), *pz = S.pz.data();
        double *g1, *g2, *ga;
        if (idx) {
            // the pixels' centres gathered
            S.gx.resize(count), S.gy.resize(count), S.gz.resize(count);
            for (std::size_t i = 0; i < count; ++i) S.gx[i] = px[idx[i]], S.gy[i] = py[idx[i]], S.gz[i] = pz[idx[i]];
            px = S.gx.data(), py = S.gy.data(), pz = S.gz.data();
            S.g1.resize(count), S.g2.resize(count), S.ga.resize(count);
            g1 = S.g1.data(), g2 = S.g2.data(), ga = S.ga.data();
        } else {
            S.lo1.resize(count), S.lo2.resize(count), S.a1.resize(count);
            g1 = S.lo1.data(), g2 = S.lo2.data(), ga = S.a1.data();
        }
        std::fill(g1, g1 + count, kInf);
        std::fill(g2, g2 + count, kInf);
        std::fill(ga, ga + count, 0.0);
        S.lb.resize(ns * count);
        for (std::size_t j = 0; j < ns; ++j) {
            const Site& st = sites[j];
            double* m = S.lb.data() + j * count;
            if (S.apex[j] >= 0) { // exactly its apex's distance (apexOf)
                const Vec3 e = mCones[st.worm].e[S.apex[j]];
                for (std::size_t i = 0; i < count; ++i) {
                    const double dx = px[i] - e.x, dy = py[i] - e.y, dz = pz[i] - e.z;
                    m[i] = dx * dx + dy * dy + dz * dz;
                }
            } else {
                std::fill(m, m + count, kInf);
                for (std::uint32_t c = 0; c < st.count; ++c) {
                    const auto [h0, h1] = chordsOf(st.worm, siteSpans[st.first + c]);
                    for (std::uint32_t h = h0; h < h1; ++h) {
                        const Chord ch = mChords[h];
                        for (std::size_t i = 0; i < count; ++i) {
                            const double e = ch.distance2(px[i], py[i], pz[i]), mi = m[i];
                            m[i] = e < mi ? e : mi;
                        }
                    }
                }
            }
            const double jd = double(j);
            for (std::size_t i = 0; i < count; ++i) {
                const double mi = m[i], l1 = g1[i], l2 = g2[i];
                const bool first = mi < l1;
                const double mx = first ? l1 : mi;
                g2[i] = mx < l2 ? mx : l2;
                g1[i] = first ? mi : l1;
                ga[i] = first ? jd : ga[i];
            }
        }
        if (idx)
            for (std::size_t i = 0; i < count; ++i) {
                const std::size_t at = idx[i];
                S.lo1[at] = g1[i], S.lo2[at] = g2[i], S.a1[at] = ga[i];
                S.gi[at] = std::uint32_t(i);
            }
    }

    /// The exact search at pixel centre p (index space), among the tile's sites, whose squared
    /// chord (or apex) distances pixelBounds left in S.lb (pixel gi of its nb): the site `first`
    /// (the least by its chords) first, so that its distance prunes the others; the result does
    /// not depend on the order: every site that can be within the best (ties included) is
    /// solved exactly on every span that can hold its nearest point, and ties go to the lowest
    /// index. -1: none within R2.
    std::int64_t exactSite(const Vec3& p, const std::vector<Site>& sites, const std::uint32_t* siteSpans, const TileScratch& S,
                           std::size_t first, std::size_t gi, std::size_t nb, double R2) const
    {
        const double k = mP.timeScale;
        double best = kInf;
        std::int64_t bi = -1, bsite = -1;
        const auto consider = [&](std::size_t j) {
            const Site& st = sites[j];
            const double cut = std::min(best, R2) * kSlack;
            const double eps = S.apex[j] >= 0 ? 1e-9 * (mCones[st.worm].mag + S.mag) : mChordEps[st.worm];
            const double lo = std::sqrt(S.lb[j * nb + gi]) - eps;
            if (lo > 0 && lo * lo > cut) return; // farther than the best, by its chords
            const W& w = mWorms[st.worm];
            const solids::CurvePoint c =
                solids::nearestOnSpans(mSpans[st.worm], siteSpans + st.first, st.count, {p.x, p.y, p.z + w.pose.dt}, k, cut);
            if (!(c.distance2 <= R2)) return;
            if (bi < 0 || c.distance2 < best || (c.distance2 == best && st.worm < bi)) {
                best = c.distance2;
                bi = st.worm;
                bsite = std::int64_t(j);
            }
        };
        consider(first);
        for (std::size_t j = 0; j < sites.size(); ++j)
            if (j != first) consider(j);
        return bsite;
    }

    /// The squared distance from p to the site's chords on its listed spans, and in q the
    /// chord point nearest p (within the site's chord deviation of its curve).
    double nearestChordPoint(const Site& st, const std::uint32_t* siteSpans, const Vec3& p, Vec3& q) const
    {
        double best = kInf;
        for (std::uint32_t c = 0; c < st.count; ++c) {
            const auto [h0, h1] = chordsOf(st.worm, siteSpans[st.first + c]);
            for (std::uint32_t h = h0; h < h1; ++h) {
                const Chord& ch = mChords[h];
                const double dx = p.x - ch.ax, dy = p.y - ch.ay, dz = p.z - ch.az;
                const double u = std::clamp((dx * ch.ex + dy * ch.ey + dz * ch.ez) * ch.inv, 0.0, 1.0);
                const Vec3 r{ch.ax + u * ch.ex, ch.ay + u * ch.ey, ch.az + u * ch.ez};
                const double d2 = dot(p - r, p - r);
                if (d2 < best) best = d2, q = r;
            }
        }
        return best;
    }

    /// Whether site `a` is provably the one nearest every pixel of a tile, strictly, within R2,
    /// from q (a point of its curve) alone: |p - q| bounds its distance from above, and for
    /// every other site the function dist^2(p, chord) - |p - q|^2 is, for each point of the
    /// chord, linear in p, so their least over the chord is concave along the plane and least
    /// at a corner of the tile's parallelogram. Where it exceeds 2 eps Umax + eps^2 at every
    /// corner (eps the site's chord deviation, Umax the largest |corner - q|), the site is
    /// farther than |p - q| + eps from its chords, so farther than q, at every pixel. The
    /// sites' spans that tileSites dropped are farther than q already.
    bool certifyTile(const std::array<Vec3, 4>& corner, const std::vector<Site>& sites, const std::uint32_t* siteSpans,
                     const std::vector<std::int8_t>& apex, std::size_t a, const Vec3& q, double epsA, double R2) const
    {
        std::array<double, 4> u2{};
        double umax2 = 0, mag2 = dot(q, q);
        for (int c = 0; c < 4; ++c) {
            const Vec3 d = corner[c] - q;
            u2[c] = dot(d, d);
            umax2 = std::max(umax2, u2[c]);
            mag2 = std::max(mag2, dot(corner[c], corner[c]));
        }
        const double umax = std::sqrt(umax2);
        if (!((umax + epsA) * (umax + epsA) * kSlack <= R2) || !std::isfinite(umax2)) return false;
        const double room = 1e-9 * (1 + mag2 + umax2); // rounding of the squares below
        for (std::size_t j = 0; j < sites.size(); ++j) {
            if (j == a) continue;
            const Site& st = sites[j];
            if (apex[j] >= 0) {
                // its distance is exactly to its apex e: dist^2(p, e) - |p - q|^2 is linear in p
                const Vec3& e = mCones[st.worm].e[apex[j]];
                const double roomE = room + 1e-9 * dot(e, e) + 2 * epsA * umax + epsA * epsA;
                for (int c = 0; c < 4; ++c) {
                    const Vec3 d = corner[c] - e;
                    if (!(dot(d, d) > u2[c] + roomE)) return false;
                }
                continue;
            }
            const double eps = mChordEps[st.worm] + epsA;
            std::array<double, 4> need;
            for (int c = 0; c < 4; ++c) need[c] = u2[c] + 2 * eps * umax + eps * eps + room;
            for (std::uint32_t i = 0; i < st.count; ++i) {
                const auto [h0, h1] = chordsOf(st.worm, siteSpans[st.first + i]);
                for (std::uint32_t h = h0; h < h1; ++h)
                    for (int c = 0; c < 4; ++c)
                        if (!(mChords[h].distance2(corner[c].x, corner[c].y, corner[c].z) > need[c])) return false;
            }
        }
        return true;
    }

    /// The sites that can be nearest (within R2) to some pixel of a tile. Exact pruning:
    /// q, the point of a trajectory nearest the tile's centre, bounds every pixel's nearest
    /// distance by |p - q|; a span box B can hold a pixel's nearest point only if
    /// dist^2(p, B) - |p - q|^2 <= 0 somewhere on the tile, and that function is concave along
    /// the plane (per axis: -(p - q)^2 inside the box's range, linear beyond, C1 at its ends), so
    /// its least value is at a corner of the tile's parallelogram. A box is also dropped when
    /// farther than the radius from the whole tile.
    /// With `coarse`, the kept boxes are left in scratch.coarse (ascending, with each one's span
    /// in its worm in coarseSpan) for childSites, and scratch.sites is not filled.
    __attribute__((noinline)) void tileSites(const std::array<Vec3, 4>& corner, const Box& tb, const Vec3& centre, double R2,
                   TileScratch& scratch, bool coarse = false) const
    {
        if (coarse) scratch.coarse.clear(), scratch.coarseSpan.clear();
        std::vector<Site>& out = scratch.sites;
        out.clear();
        scratch.spans.clear();
        const std::int64_t seed = scratch.owner; // the thread's previous tile's, most often a neighbour
        scratch.owner = -1;
        if (mBoxes.empty()) return;
        const double k = mP.timeScale;
        // 1. The trajectory point nearest the centre (within R2), by rings of columns.
        const Vec3 cs{centre.x, centre.y, k * centre.z};
        const double cgap = slabGap(cs.z);
        double best = kInf, bestT = 0;
        std::int64_t bw = -1;
        std::vector<std::uint32_t>& tried = scratch.tried;
        tried.clear();
        // seeded with the previous tile's owner: its distance prunes the rings from the start
        // (any point of any trajectory bounds the pixels' distances; the nearest, the tightest)
        if (seed >= 0 && std::size_t(seed) < mWorms.size()) {
            const W& w = mWorms[std::size_t(seed)];
            solids::CurvePoint c;
            if (!apexNearest(std::uint32_t(seed), cs, c))
                c = solids::nearestOnSpans(mSpans[std::size_t(seed)], {centre.x, centre.y, centre.z + w.pose.dt}, k, R2 * kSlack);
            tried.push_back(std::uint32_t(seed));
            if (c.distance2 <= R2) best = c.distance2, bestT = c.t, bw = seed;
        }
        ringBoxes(cs.x, cs.y, cs.x, cs.y,
                  [&](double gap) { return gap * gap + cgap * cgap <= std::min(best, R2) * kSlack; },
                  // a box in a ring `gap` from the centre is within the cut only if its time gap is
                  // within sqrt(cut - gap^2)
                  [&](double gap) { return startWindow(cs.z, cs.z, std::min(best, R2) * kSlack - gap * gap); },
                  [&](std::uint32_t b) {
                      const std::uint32_t wi = mBoxWorm[b];
                      const double cut = std::min(best, R2) * kSlack;
                      if (gap2(mBoxes[b], cs) > cut) return;
                      if (std::find(tried.begin(), tried.end(), wi) != tried.end()) return;
                      tried.push_back(wi);
                      const W& w = mWorms[wi];
                      solids::CurvePoint c;
                      if (!apexNearest(wi, cs, c)) c = solids::nearestOnSpans(mSpans[wi], {centre.x, centre.y, centre.z + w.pose.dt}, k, cut);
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
        if (haveQ) scratch.owner = bw, scratch.q = q;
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
        const double qmax2 = haveQ ? *std::max_element(qr2.begin(), qr2.end()) : kInf;
        // a box farther from the tile's box than the radius, or than every corner's bound, is
        // dead at every pixel (each pixel lies in that box): one test instead of four
        const double cutBox = std::min(R2 * kSlack, qmax2);
        // A box of a ring `gap` from the tile's x/y range survives a corner c only if its time
        // gap to that corner is within r_c = sqrt(qr2[c] - gap^2) (the radius's test alone,
        // without q): the starts it needs, per ring.
        double windowGap = -1;
        std::array<double, 2> window2{};
        const auto ringWindow = [&](double gap) {
            if (gap == windowGap) return window2;
            windowGap = gap;
            if (!haveQ) return window2 = startWindow(tb.lo[2], tb.hi[2], R2 * kSlack - gap * gap);
            double lo = kInf, hi = -kInf, rmax = 0;
            for (int c = 0; c < 4; ++c) {
                const double left = qr2[c] - gap * gap;
                if (!(left >= 0)) continue;
                const double r = std::sqrt(left);
                lo = std::min(lo, corner[c].z - r), hi = std::max(hi, corner[c].z + r), rmax = std::max(rmax, r);
            }
            if (!(lo <= hi)) return window2 = {kInf, -kInf};
            const double pad = 1e-9 * (1 + rmax + mMaxLen + std::abs(tb.lo[2]) + std::abs(tb.hi[2]));
            return window2 = {lo - mMaxLen - pad, hi + pad};
        };
        ringBoxes(tb.lo[0], tb.lo[1], tb.hi[0], tb.hi[1], [&](double gap) { return gap * gap <= reach; }, ringWindow,
                  [&](std::uint32_t b) {
                      const Box& bx = mBoxes[b];
                      if (minDist2(tb, bx) > cutBox) return;
                      if (haveQ) {
                          bool dead = true;
                          for (int c = 0; c < 4 && dead; ++c) dead = gap2(bx, corner[c]) > qr2[c];
                          if (dead) return;
                      }
                      alive.push_back(b);
                  });
        std::sort(alive.begin(), alive.end());
        alive.erase(std::unique(alive.begin(), alive.end()), alive.end());
        if (coarse) {
            scratch.coarse.swap(alive);
            for (std::uint32_t b : scratch.coarse) scratch.coarseSpan.push_back(b - mBoxStart[mBoxWorm[b]]);
            return;
        }
        groupSites(scratch);
    }

    /// scratch.alive (ascending boxes) as sites. Boxes are numbered worm by worm, span by span.
    void groupSites(TileScratch& scratch) const
    {
        std::vector<Site>& out = scratch.sites;
        for (std::uint32_t b : scratch.alive) {
            const std::uint32_t wi = mBoxWorm[b];
            if (out.empty() || out.back().worm != wi) out.push_back({wi, std::uint32_t(scratch.spans.size()), 0});
            scratch.spans.push_back(b - mBoxStart[wi]);
            ++out.back().count;
        }
    }

    /// tileSites for a tile inside the coarse tile whose kept boxes are in S.coarse: those hold
    /// every span that can hold the nearest point of any point of the coarse parallelogram
    /// (within R2), which holds this tile's. So q, the trajectory point nearest the centre, is
    /// found among them (each worm's solve is over its coarse spans alone: a point of its
    /// trajectory, and the nearest one where that worm is the nearest), and the same exact
    /// tests as tileSites' step 2 keep the boxes of them that survive against it.
    __attribute__((noinline)) void childSites(const std::array<Vec3, 4>& corner, const Box& tb, const Vec3& centre, double R2,
                                              TileScratch& S) const
    {
        S.sites.clear();
        S.spans.clear();
        S.alive.clear();
        const std::int64_t seed = S.owner; // the previous tile's, most often a neighbour
        S.owner = -1;
        const std::vector<std::uint32_t>& cb = S.coarse;
        if (cb.empty()) return;
        const double k = mP.timeScale;
        const Vec3 cs{centre.x, centre.y, k * centre.z};
        // 1. q: the coarse boxes by worm, nearest first, each worm solved unless its boxes
        // are all beyond the best so far
        auto& groups = S.groups;
        groups.clear();
        for (std::uint32_t i = 0; i < cb.size(); ++i) {
            const double g = gap2(mBoxes[cb[i]], cs);
            if (i > 0 && mBoxWorm[cb[i]] == mBoxWorm[cb[i - 1]]) {
                groups.back().gap2 = std::min(groups.back().gap2, g);
                ++groups.back().count;
            } else {
                groups.push_back({g, i, 1});
            }
        }
        double best = kInf, bestT = 0;
        std::int64_t bw = -1;
        const auto solve = [&](const TileScratch::Group& g) {
            const std::uint32_t wi = mBoxWorm[cb[g.first]];
            const double cut = std::min(best, R2) * kSlack;
            if (g.gap2 > cut) return;
            const W& w = mWorms[wi];
            solids::CurvePoint c;
            if (!apexNearest(wi, cs, c))
                c = solids::nearestOnSpans(mSpans[wi], S.coarseSpan.data() + g.first, g.count, {centre.x, centre.y, centre.z + w.pose.dt}, k, cut);
            if (c.distance2 <= R2 && (bw < 0 || c.distance2 < best)) best = c.distance2, bestT = c.t, bw = wi;
        };
        std::size_t seeded = groups.size();
        if (seed >= 0)
            for (std::size_t i = 0; i < groups.size(); ++i)
                if (mBoxWorm[cb[groups[i].first]] == std::uint32_t(seed)) {
                    solve(groups[i]);
                    seeded = i;
                    break;
                }
        if (seeded < groups.size()) groups[seeded].gap2 = -1; // solved: first after the sort, skipped
        std::sort(groups.begin(), groups.end(), [](const auto& a, const auto& b) { return a.gap2 < b.gap2 || (a.gap2 == b.gap2 && a.first < b.first); });
        for (std::size_t i = seeded < groups.size() ? 1 : 0; i < groups.size(); ++i) {
            if (groups[i].gap2 > std::min(best, R2) * kSlack) break;
            solve(groups[i]);
        }
        // 2. the boxes that survive the corner test against q (and the radius)
        bool haveQ = bw >= 0;
        Vec3 q{0, 0, 0};
        double eq = 0; // room for q's rounding
        if (haveQ) {
            const W& w = mWorms[std::size_t(bw)];
            q = {w.px.at(bestT), w.py.at(bestT), k * (bestT - w.pose.dt)};
            eq = 1e-9 * (1 + std::max({std::abs(q.x), std::abs(q.y), std::abs(q.z)}));
            haveQ = std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z);
        }
        if (haveQ) S.owner = bw, S.q = q;
        std::array<double, 4> qr2{kInf, kInf, kInf, kInf};
        if (haveQ)
            for (int c = 0; c < 4; ++c) {
                const double dq = length(corner[c] - q) + eq;
                qr2[c] = dq * dq * kSlack;
            }
        const double qmax2 = haveQ ? *std::max_element(qr2.begin(), qr2.end()) : kInf;
        const double cutBox = std::min(R2 * kSlack, qmax2);
        for (std::uint32_t b : cb) {
            const Box& bx = mBoxes[b];
            if (minDist2(tb, bx) > cutBox) continue;
            if (haveQ) {
                bool dead = true;
                for (int c = 0; c < 4 && dead; ++c) dead = gap2(bx, corner[c]) > qr2[c];
                if (dead) continue;
            }
            S.alive.push_back(b);
        }
        groupSites(S);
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
    std::unique_ptr<TransferFunction> mColourBy; ///< data.colour (null: off)
    // the grid of span boxes (prepareGrid)
    std::once_flag mGridOnce;
    std::vector<solids::CurveSpans> mSpans; ///< per site, its trajectory prepared for nearestOnSpans
    std::vector<Box> mBoxes;
    std::vector<std::uint32_t> mBoxStart, mBoxWorm;
    std::vector<Chord> mChords;
    std::vector<std::uint32_t> mSpanChord; ///< box b's chords: mChords[mSpanChord[b], mSpanChord[b + 1])
    std::vector<double> mChordEps;         ///< per site
    std::vector<Cone> mCones;              ///< per site (prepareCones)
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
