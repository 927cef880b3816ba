// Paint strokes (Klein et al. 2002, section 4.1, @cite klein2002).
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>
#include <cubist/core/text.h>
#include <cubist/draw/brushes.h>
#include <cubist/solids/curve_geometry.h>
#include <cubist/style/transfer.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <tbb/parallel_for.h>

namespace cubist::style::detail {

namespace {

struct alignas(64) Worm { // the first two cache lines hold what a frame reads
    // What every frame reads first, together (a frame streams through the worms: the fewer
    // cache lines a worm, the less memory traffic).
    /// The solid's interval and its brush's random unit, kept here: a frame visits the worms in
    /// drawing order, the solids in another, so reading them there costs a cache miss a worm.
    double t0 = 0, t1 = 0, brushUnit = 0;
    double sizeFactor = 1; ///< 1 +- size jitter
    // When all its tracks share one layout (as grown worms do), the control points are
    // packed in draw order, interleaved by control point, so that a frame reads each worm's
    // four active control points of every track from one place and computes the basis once.
    solids::BSplineLayout layout{0, 0, 4};
    std::size_t off = 0;
    std::size_t rangeOff = 0;
    std::uint32_t index = 0; ///< 1 + the solid's index in the scene (the sprite id)
    std::uint32_t pose = 0;  ///< index into Paint::mPoses (worms of the identity pose share one)
    bool packed = false;
    bool bornInside = false, endsInside = false;
    bool hasOri = false, hasImp = false; ///< ori, imp not null
    // The rest: construction, unpacked tracks, cutting planes and data mapping.
    const solids::Solid* solid = nullptr;
    const solids::Track *x = nullptr, *y = nullptr, *r = nullptr, *g = nullptr, *b = nullptr, *ori = nullptr, *imp = nullptr;
    /// x and y through the pose (its affine map applied to the control points, exact for a
    /// B-spline): the trajectory a cutting plane meets. Empty for the identity pose.
    std::shared_ptr<const std::pair<solids::Track, solids::Track>> posed;
    const solids::Track& px() const { return posed ? posed->first : *x; }
    const solids::Track& py() const { return posed ? posed->second : *y; }
    /// The data tracks of StyleParams::data (null where off, as the style's map is):
    /// colour, size, opacity, texture.
    const solids::Track *dataColour = nullptr, *dataSize = nullptr, *dataOpacity = nullptr, *dataTexture = nullptr;
};

/// data.size / data.opacity / data.texture: the factor at a value (out[0] for NaN).
struct ScalarMap {
    ScalarByParams p;
    double at(double v) const
    {
        const double u = rangePosition(v, p.range[0], p.range[1], p.scale == DataScale::Log);
        return std::isnan(u) ? p.out[0] : p.out[0] + u * (p.out[1] - p.out[0]);
    }
};

/// The range of a data track over the worms' control points: where data.*.range is unset and
/// the pipeline did not fill it in (a style made from solids alone).
std::array<double, 2> trackRange(const std::vector<const solids::Solid*>& worms, const std::string& field, bool log)
{
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto* so : worms)
        for (double c : so->track(field).control)
            if (std::isfinite(c) && (!log || c > 0)) lo = std::min(lo, c), hi = std::max(hi, c);
    if (!(lo <= hi)) return {log ? 1.0 : 0.0, log ? 10.0 : 1.0};
    if (!(hi > lo)) hi = log ? lo * 10 : lo + 1; // a constant: its value at the low end
    return {lo, hi};
}

/// Packed tracks: x, y, r, g, b, orientation, importance.
constexpr int kK = 7;

enum class Orient { Track, Motion, Fixed };
enum class Select { Random, Size, Orientation, Time };

class Paint final : public Style {
public:
    const char* name() const override { return "paint"; }
    Paint(const StyleParams& p, const Scene& s) : mP(p.paint), mTime(p.time), mW(s.width), mH(s.height)
    {
        const auto worms = wormsOf(s, "paint");
        // Data mapped at render time (StyleParams::data): every worm needs the named tracks.
        const DataParams& dp = p.data;
        for (const std::string& f : dp.fields())
            for (const auto* so : worms)
                if (!so->hasTrack(f)) {
                    std::string list;
                    for (const auto& [n, t] : so->tracks) list += (list.empty() ? "" : ", ") + n;
                    throw ValueError(solidsPrefix(s) + "data field '" + printable(f) + "': worm " + std::to_string(so->id) +
                                     " has no track of that name (tracks: " + list +
                                     "); the pipeline samples a float field of the cube along the worms");
                }
        const auto rangeOf = [&](const std::string& f, std::array<double, 2> r, DataScale sc) {
            return r[0] == 0 && r[1] == 0 ? trackRange(worms, f, sc == DataScale::Log) : r;
        };
        if (!dp.colour.field.empty()) {
            const auto& c = dp.colour;
            const auto r = rangeOf(c.field, c.range, c.scale);
            mColourBy = std::make_unique<TransferFunction>(c.points.empty() ? TransferFunction::preset(c.map) : c.points, r[0],
                                                           r[1], c.scale == DataScale::Log,
                                                           std::array<double, 3>{c.nanColour[0], c.nanColour[1], c.nanColour[2]});
        }
        if (!dp.size.field.empty()) {
            mSizeBy = std::make_unique<ScalarMap>(ScalarMap{dp.size});
            mSizeBy->p.range = rangeOf(dp.size.field, dp.size.range, dp.size.scale);
        }
        if (!dp.opacity.field.empty()) {
            mOpacityBy = std::make_unique<ScalarMap>(ScalarMap{dp.opacity});
            mOpacityBy->p.range = rangeOf(dp.opacity.field, dp.opacity.range, dp.opacity.scale);
        }
        if (!dp.texture.field.empty()) {
            mTextureBy = std::make_unique<ScalarMap>(ScalarMap{dp.texture});
            mTextureBy->p.range = rangeOf(dp.texture.field, dp.texture.range, dp.texture.scale);
        }
        bool anyOri = false, anyImp = false;
        int identityPose = -1;
        for (const auto* so : worms) {
            Worm w;
            w.solid = so;
            w.x = &so->track("x");
            w.y = &so->track("y");
            w.r = &so->track("r");
            w.g = &so->track("g");
            w.b = &so->track("b");
            w.ori = so->hasTrack("orientation") ? &so->track("orientation") : nullptr;
            w.imp = so->hasTrack("importance") ? &so->track("importance") : nullptr;
            w.hasOri = w.ori != nullptr;
            w.hasImp = w.imp != nullptr;
            w.sizeFactor = 1 + mP.sizeJitter * sym(so->id, 101);
            w.bornInside = so->t0 > 0;
            w.endsInside = so->t1 < s.depth - 1;
            const Pose pose = poseOf(p.transform, so->id, s.width, s.height);
            if (!pose.identity || identityPose < 0) { // identity poses are all alike (one W, H)
                if (pose.identity) identityPose = int(mPoses.size());
                mPoses.push_back(pose);
            }
            w.pose = std::uint32_t(pose.identity ? identityPose : int(mPoses.size()) - 1);
            w.index = solidId(s, so);
            w.t0 = so->t0;
            w.t1 = so->t1;
            w.brushUnit = unit(so->id, 103);
            if (mColourBy) w.dataColour = &so->track(dp.colour.field);
            if (mSizeBy) w.dataSize = &so->track(dp.size.field);
            if (mOpacityBy) w.dataOpacity = &so->track(dp.opacity.field);
            if (mTextureBy) w.dataTexture = &so->track(dp.texture.field);
            anyOri |= w.ori != nullptr;
            anyImp |= w.imp != nullptr;
            if (mP.fraction < 1 && unit(so->id, 102) >= mP.fraction) continue;
            mWorms.push_back(w);
        }
        if (mP.orientation == StrokeOrientation::Track && !anyOri)
            throw ValueError(solidsPrefix(s) + "paint.orientation = \"track\" needs worms with an orientation track (pipeline::buildWorms "
                             "with WormRecipe::orientation); or set paint.orientation to motion or fixed");
        if (mP.importanceScale < 1 && !anyImp)
            throw ValueError(solidsPrefix(s) + "paint.importance_scale = " + std::to_string(mP.importanceScale) +
                             " needs worms with an importance track (pipeline::buildWorms with WormRecipe::density); or set it to 1");
        // A fixed drawing order that does not depend on the order of the solids file: larger
        // strokes first (underneath), then by id.
        std::sort(mWorms.begin(), mWorms.end(), [](const Worm& a, const Worm& b) {
            if (a.sizeFactor != b.sizeFactor) return a.sizeFactor > b.sizeFactor;
            return a.solid->id < b.solid->id;
        });
        for (Worm& w : mWorms) {
            const solids::Track* t[kK] = {w.x, w.y, w.r, w.g, w.b, w.ori, w.imp};
            bool same = true;
            for (const auto* k : t)
                if (k && !(k->layout == w.x->layout)) same = false;
            if (!same) continue;
            w.packed = true;
            w.layout = w.x->layout;
            w.off = mCtrl.size();
            const int n = w.layout.count();
            mCtrl.resize(mCtrl.size() + std::size_t(n) * kK, 0.0);
            for (int j = 0; j < n; ++j)
                for (int k = 0; k < kK; ++k) mCtrl[w.off + std::size_t(j) * kK + k] = t[k] ? t[k]->control[j] : 0.0;
            // Each track's range (Track::lo/hi: colour stays within its samples), applied as
            // Track::at applies it.
            w.rangeOff = mRanges.size();
            for (int k = 0; k < kK; ++k) {
                mRanges.push_back(t[k] ? t[k]->lo : -std::numeric_limits<double>::infinity());
                mRanges.push_back(t[k] ? t[k]->hi : std::numeric_limits<double>::infinity());
            }
        }
        for (Worm& w : mWorms) {
            const Pose& pose = mPoses[w.pose];
            if (pose.identity) continue;
            auto tr = std::make_shared<std::pair<solids::Track, solids::Track>>(*w.x, *w.y);
            tr->first.lo = tr->second.lo = -std::numeric_limits<double>::infinity();
            tr->first.hi = tr->second.hi = std::numeric_limits<double>::infinity();
            // the pose maps each control point pair; x and y share a layout in grown worms,
            // else the pose (a rotation mixes x and y) needs both at each knot of either
            if (!(w.x->layout == w.y->layout) && pose.sinA != 0)
                throw ValueError(solidsPrefix(s) + "paint: worm " + std::to_string(w.solid->id) +
                                 " has x and y tracks of different layouts; a rotating transform on a cutting plane "
                                 "needs one layout (regrow the worms)");
            for (std::size_t j = 0; j < w.x->control.size(); ++j) {
                const double yy = w.x->layout == w.y->layout ? w.y->control[j] : pose.cy;
                double ox, oy;
                pose.apply(w.x->control[j], yy, ox, oy);
                tr->first.control[j] = ox;
            }
            for (std::size_t j = 0; j < w.y->control.size(); ++j) {
                const double xx = w.x->layout == w.y->layout ? w.x->control[j] : pose.cx;
                double ox, oy;
                pose.apply(xx, w.y->control[j], ox, oy);
                tr->second.control[j] = oy;
            }
            w.posed = tr;
        }
        mOrient = mP.orientation == StrokeOrientation::Track    ? Orient::Track
                  : mP.orientation == StrokeOrientation::Motion ? Orient::Motion
                                                                : Orient::Fixed;
        mNeedSpeed = mOrient == Orient::Motion || mP.stretch != 0;
        mSelect = mP.brushSelect == BrushSelect::Random        ? Select::Random
                  : mP.brushSelect == BrushSelect::Size        ? Select::Size
                  : mP.brushSelect == BrushSelect::Orientation ? Select::Orientation
                                                               : Select::Time;
        if (mP.atlas.empty())
            mMasks = builtinBrushes();
        else
            for (const auto& f : mP.atlas) mMasks.push_back(sceneTexture(s, f, "paint.atlas"));
        mModulate = sceneTexture(s, mP.texture, "paint.texture");
    }

    DrawList frame(double T) override
    {
        DrawList d;
        frame(T, d);
        return d;
    }

    void frame(double T, DrawList& d) override { frameAtTime(mTime.at(T), T, d); }

    /// The time plane at source time t (what frame(T) draws when the time curve gives t).
    void frameAtTime(double t, double, DrawList& d) override
    {
        // the last frame's sprites stay: each live stroke overwrites its own, and the rest are
        // cut below (no pass that clears them first)
        SpriteLayer layer = begin(d, mW, mH, false);
        std::vector<int> maskIndex;
        for (const auto& m : mMasks) maskIndex.push_back(d.addTexture(m));
        const int mod = mModulate ? d.addTexture(mModulate) : -1;
        const std::size_t n = mWorms.size();
        layer.sprites.resize(n);
        auto& out = layer.sprites;
        mLive.assign(n, 0);
        const double fixedAngle = mP.angle * M_PI / 180;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 512), [&](const tbb::blocked_range<std::size_t>& r) {
            Basis memo; // worms of one layout at one time share the basis (grown worms mostly do)
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const Worm& w = mWorms[i];
                const Pose& pose = mPoses[w.pose];
                const double ts = t + pose.dt;
                if (ts < w.t0 || ts > w.t1) continue;
                const double alpha = opacityAt(w, ts);
                if (!(alpha > 0)) continue;
                double v[kK], dx, dy;
                evaluate(w, ts, v, dx, dy, &memo);
                double cx, cy, vx, vy;
                pose.apply(v[0], v[1], cx, cy);
                pose.applyVector(dx, dy, vx, vy);
                const double imp = w.hasImp ? std::clamp(v[6], 0.0, 1.0) : 0.0;
                const double size = w.sizeFactor * pose.scale * (1 - (1 - mP.importanceScale) * imp) *
                                      (mSizeBy ? mSizeBy->at(w.dataSize->at(ts)) : 1.0);
                const double L = 0.5 * mP.length * size, Wd = 0.5 * mP.width * size;
                // the speed only orients by motion and stretches (stretch 0 stretches by 0
                // whatever the speed, NaN and infinity included: no stroke then moves)
                const double speed = mNeedSpeed ? std::hypot(vx, vy) : 0.0;
                double th;
                if (mOrient == Orient::Track && w.hasOri)
                    th = v[5] + pose.angle;
                else if (mOrient == Orient::Motion && speed > 1e-6)
                    th = std::atan2(vy, vx);
                else
                    th = fixedAngle + pose.angle;
                double ux = std::cos(th) * L, uy = std::sin(th) * L, qx = -std::sin(th) * Wd, qy = std::cos(th) * Wd;
                const double ext = mP.stretch * speed;
                if (ext > 1e-9) { // the anticipatory stretch: grow ahead along the motion
                    const double dx = vx / speed, dy = vy / speed;
                    const double h = std::abs(ux * dx + uy * dy) + std::abs(qx * dx + qy * dy);
                    const double k = ext / (2 * h);
                    const double pu = k * (ux * dx + uy * dy), pq = k * (qx * dx + qy * dy);
                    ux += pu * dx;
                    uy += pu * dy;
                    qx += pq * dx;
                    qy += pq * dy;
                    cx += dx * ext / 2;
                    cy += dy * ext / 2;
                }
                const int nm = int(maskIndex.size());
                const int m = maskOf(w, size, th, ts, nm);
                Sprite& s = out[i];
                s.cx = float(cx);
                s.cy = float(cy);
                s.ux = float(ux);
                s.uy = float(uy);
                s.vx = float(qx);
                s.vy = float(qy);
                s.mask = maskIndex[std::min(m, nm - 1)];
                s.modulate = {mod, textureStrengthAt(w, ts)};
                s.colour = saturate(colourOf(w, ts, v), mP.saturation);
                s.opacity = float(alpha);
                s.id = w.index;
                mLive[i] = 1;
            }
        });
        std::size_t m = 0; // compact in place, in order (no copies while every stroke is live)
        for (std::size_t i = 0; i < n; ++i)
            if (mLive[i]) {
                if (m != i) out[m] = out[i];
                ++m;
            }
        out.resize(m);
        d.layers.emplace_back(std::move(layer));
    }

    /// A stroke's opacity at track time ts: worms born or dying inside the video fade over
    /// paint.fade_frames, so they do not pop.
    double opacityAt(const Worm& w, double ts) const
    {
        double alpha = mP.opacity;
        if (mOpacityBy) alpha *= mOpacityBy->at(w.dataOpacity->at(ts));
        if (mP.fadeFrames > 0) {
            if (w.bornInside) alpha *= std::min(1.0, (ts - w.t0) / mP.fadeFrames);
            if (w.endsInside) alpha *= std::min(1.0, (w.t1 - ts) / mP.fadeFrames);
        }
        return alpha;
    }

    /// The modulation texture's strength at track time ts: paint.texture_strength, times
    /// data.texture's factor where a field sets it, within [0, 1] (the draw list's range).
    float textureStrengthAt(const Worm& w, double ts) const
    {
        if (!mTextureBy) return float(mP.textureStrength);
        return float(std::clamp(mP.textureStrength * mTextureBy->at(w.dataTexture->at(ts)), 0.0, 1.0));
    }

    /// Any plane: a stroke wherever a worm's (posed, time-shifted) trajectory crosses it.
    void frame(const volume::SliceGeometry& plane, double T, DrawList& d) override
    {
        double t = 0;
        if (isTimePlane(plane, mW, mH, t)) return frameAtTime(t, T, d);
        if (plane.width < 1 || plane.height < 1)
            throw ValueError(std::string("paint style: a cutting plane of ") + std::to_string(plane.width) + "x" +
                             std::to_string(plane.height) + " pixels (expected at least 1x1)");
        SpriteLayer layer = begin(d, plane.width, plane.height);
        std::vector<int> maskIndex;
        for (const auto& m : mMasks) maskIndex.push_back(d.addTexture(m));
        const int mod = mModulate ? d.addTexture(mModulate) : -1;
        const PlaneMap pm(plane);
        const std::size_t n = mWorms.size();
        mPerWorm.resize(n);
        const double fixedAngle = mP.angle * M_PI / 180;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 64), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const Worm& w = mWorms[i];
                const Pose& pose = mPoses[w.pose];
                auto& strokes = mPerWorm[i];
                strokes.clear();
                // the worm at track time s lies at plane time s - dt: cut with the plane moved by dt
                const Vec3 o{plane.origin[0], plane.origin[1], plane.origin[2] + pose.dt};
                for (const double ts : solids::planeCrossings(w.px(), w.py(), w.t0, w.t1, o, pm.n)) {
                    const double alpha = opacityAt(w, ts);
                    if (!(alpha > 0)) continue;
                    double v[kK], dx, dy;
                    evaluate(w, ts, v, dx, dy);
                    double cx, cy, vx, vy;
                    pose.apply(v[0], v[1], cx, cy);
                    pose.applyVector(dx, dy, vx, vy);
                    const double imp = w.hasImp ? std::clamp(v[6], 0.0, 1.0) : 0.0;
                    const double size = w.sizeFactor * pose.scale * (1 - (1 - mP.importanceScale) * imp) *
                                      (mSizeBy ? mSizeBy->at(w.dataSize->at(ts)) : 1.0);
                    const double speed = std::hypot(vx, vy);
                    double th;
                    if (mOrient == Orient::Track && w.hasOri)
                        th = v[5] + pose.angle;
                    else if (mOrient == Orient::Motion && speed > 1e-6)
                        th = std::atan2(vy, vx);
                    else
                        th = fixedAngle + pose.angle;
                    // The stroke axis in plane pixels: the frame's direction projected, else the
                    // motion tangent (x', y', 1) projected, else the plane's x axis.
                    double ea, eb;
                    pm.project({std::cos(th), std::sin(th), 0}, ea, eb);
                    if (!(std::hypot(ea, eb) > 1e-9)) pm.project({vx, vy, 1}, ea, eb);
                    if (!(std::hypot(ea, eb) > 1e-9)) ea = 1, eb = 0;
                    const double el = std::hypot(ea, eb);
                    ea /= el;
                    eb /= el;
                    // sizes in frame pixels (voxels) over the voxels a plane pixel spans along each axis
                    const double L = 0.5 * mP.length * size / pm.voxelsPerPixel(ea, eb);
                    const double Wd = 0.5 * mP.width * size / pm.voxelsPerPixel(-eb, ea);
                    double ux = ea * L, uy = eb * L, qx = -eb * Wd, qy = ea * Wd;
                    double a, b;
                    pm.locate({cx, cy, ts - pose.dt}, a, b);
                    // anticipation: stretch * speed frame pixels ahead along the motion's projection
                    double ma, mb;
                    pm.project({vx, vy, 0}, ma, mb);
                    const double ml = std::hypot(ma, mb);
                    if (mP.stretch * speed > 1e-9 && ml > 1e-9) {
                        const double dxp = ma / ml, dyp = mb / ml;
                        const double ext = mP.stretch * speed / pm.voxelsPerPixel(dxp, dyp);
                        const double h = std::abs(ux * dxp + uy * dyp) + std::abs(qx * dxp + qy * dyp);
                        const double k = ext / (2 * h);
                        const double pu = k * (ux * dxp + uy * dyp), pq = k * (qx * dxp + qy * dyp);
                        ux += pu * dxp;
                        uy += pu * dyp;
                        qx += pq * dxp;
                        qy += pq * dyp;
                        a += dxp * ext / 2;
                        b += dyp * ext / 2;
                    }
                    const int nm = int(maskIndex.size());
                    const int m = maskOf(w, size, std::atan2(eb, ea), ts, nm);
                    Sprite s;
                    s.cx = float(a);
                    s.cy = float(b);
                    s.ux = float(ux);
                    s.uy = float(uy);
                    s.vx = float(qx);
                    s.vy = float(qy);
                    s.mask = maskIndex[std::min(m, nm - 1)];
                    s.modulate = {mod, textureStrengthAt(w, ts)};
                    s.colour = saturate(colourOf(w, ts, v), mP.saturation);
                    s.opacity = float(alpha);
                    s.id = w.index;
                    strokes.push_back(s);
                }
            }
        });
        for (const auto& strokes : mPerWorm) layer.sprites.insert(layer.sprites.end(), strokes.begin(), strokes.end());
        d.layers.emplace_back(std::move(layer));
    }

private:
    /// Plane pixel coordinates of index-space points and directions: point
    /// origin + a du + b dv is at draw coordinates (a, b) (pixel (i, j) samples a = i + 0.5).
    struct PlaneMap {
        Vec3 o, du, dv, n;
        double g00, g01, g11, det;
        explicit PlaneMap(const volume::SliceGeometry& p) : o(p.origin), du(p.du), dv(p.dv)
        {
            n = {du[1] * dv[2] - du[2] * dv[1], du[2] * dv[0] - du[0] * dv[2], du[0] * dv[1] - du[1] * dv[0]};
            g00 = dot(du, du);
            g01 = dot(du, dv);
            g11 = dot(dv, dv);
            det = g00 * g11 - g01 * g01;
            if (!(det > 0) || !std::isfinite(det))
                throw ValueError("paint style: a cutting plane whose du and dv are parallel, zero or not finite");
        }
        static double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
        /// Least squares (exact for vectors in the plane): w ~ a du + b dv.
        void project(const Vec3& w, double& a, double& b) const
        {
            const double r0 = dot(du, w), r1 = dot(dv, w);
            a = (g11 * r0 - g01 * r1) / det;
            b = (g00 * r1 - g01 * r0) / det;
        }
        void locate(const Vec3& p, double& a, double& b) const
        {
            project({p[0] - o[0], p[1] - o[1], p[2] - o[2]}, a, b);
        }
        /// Index-space length of one plane pixel along the unit pixel direction (ea, eb).
        double voxelsPerPixel(double ea, double eb) const
        {
            return std::sqrt(ea * ea * g00 + 2 * ea * eb * g01 + eb * eb * g11);
        }
    };

    /// Clears d for a frame of W x H, keeping the sprite layer's storage (and, unless `clear`,
    /// its sprites).
    SpriteLayer begin(DrawList& d, int W, int H, bool clear = true) const
    {
        SpriteLayer layer;
        if (d.layers.size() == 1 && std::holds_alternative<SpriteLayer>(d.layers[0]))
            layer.sprites.swap(std::get<SpriteLayer>(d.layers[0]).sprites);
        if (clear) layer.sprites.clear();
        d.layers.clear();
        d.textures.clear();
        d.width = W;
        d.height = H;
        d.background = mP.background;
        return layer;
    }

    /// The B-spline basis and its derivative at one time for one layout.
    struct Basis {
        bool valid = false;
        solids::BSplineLayout layout{0, 0, 4};
        double ts = 0;
        solids::BasisWeights bw, dw;
    };

    /// The tracks at ts (range-clamped as Track::at clamps) and the velocity of x, y; `memo`
    /// keeps the last packed worm's basis, reused while the layout and ts are the same.
    void evaluate(const Worm& w, double ts, double* v, double& dx, double& dy, Basis* memo = nullptr) const
    {
        if (w.packed) {
            solids::BasisWeights bwOwn, dwOwn;
            if (memo && !(memo->valid && memo->ts == ts && memo->layout == w.layout)) {
                memo->valid = true;
                memo->ts = ts;
                memo->layout = w.layout;
                memo->bw = w.layout.weights(ts);
                memo->dw = w.layout.derivativeWeights(ts);
            } else if (!memo) {
                bwOwn = w.layout.weights(ts);
                dwOwn = w.layout.derivativeWeights(ts);
            }
            const solids::BasisWeights &bw = memo ? memo->bw : bwOwn, &dw = memo ? memo->dw : dwOwn;
            const double* c = mCtrl.data() + w.off + std::size_t(bw.first) * kK;
            const double* range = mRanges.data() + w.rangeOff;
            for (int k = 0; k < kK; ++k)
                v[k] = std::clamp(bw.w[0] * c[k] + bw.w[1] * c[kK + k] + bw.w[2] * c[2 * kK + k] + bw.w[3] * c[3 * kK + k],
                                  range[2 * k], range[2 * k + 1]);
            dx = dw.w[0] * c[0] + dw.w[1] * c[kK] + dw.w[2] * c[2 * kK] + dw.w[3] * c[3 * kK];
            dy = dw.w[0] * c[1] + dw.w[1] * c[kK + 1] + dw.w[2] * c[2 * kK + 1] + dw.w[3] * c[3 * kK + 1];
        } else {
            const solids::Track* t[kK] = {w.x, w.y, w.r, w.g, w.b, w.ori, w.imp};
            for (int k = 0; k < kK; ++k) v[k] = t[k] ? t[k]->at(ts) : 0.0;
            dx = w.x->derivative(ts);
            dy = w.y->derivative(ts);
        }
    }

    /// A stroke's colour: its r, g, b tracks, or data.colour's field through the transfer function.
    Rgb colourOf(const Worm& w, double ts, const double* v) const
    {
        if (!mColourBy) return {float(v[2]), float(v[3]), float(v[4])};
        const auto c = mColourBy->linear(w.dataColour->at(ts));
        return {float(c[0]), float(c[1]), float(c[2])};
    }

    /// The brush of a stroke of `size` at angle th (radians) and track time ts.
    int maskOf(const Worm& w, double size, double th, double ts, int nm) const
    {
        if (mSelect == Select::Random) return int(w.brushUnit * nm);
        if (mSelect == Select::Size) // the largest strokes take the last mask
            return std::clamp(int(size / (1 + mP.sizeJitter) * nm), 0, nm - 1);
        if (mSelect == Select::Orientation) {
            double a = std::fmod(th, M_PI);
            if (a < 0) a += M_PI;
            return std::min(nm - 1, int(a / M_PI * nm));
        } // time: each stroke steps through the atlas every 8 frames
        return int((std::uint64_t(w.brushUnit * nm) + std::uint64_t(std::max(0.0, ts) / 8)) % nm);
    }

    PaintParams mP;
    TimeParams mTime;
    int mW, mH;
    std::vector<Worm> mWorms;
    std::vector<Pose> mPoses; ///< the worms' poses (Worm::pose)
    std::vector<double> mCtrl;
    std::vector<double> mRanges; ///< per packed worm, lo and hi of its kK tracks
    Orient mOrient = Orient::Track;
    bool mNeedSpeed = true; ///< orientation by motion, or a stretch: a time plane's frame needs |velocity|
    Select mSelect = Select::Random;
    std::vector<TexturePtr> mMasks;
    TexturePtr mModulate;
    std::unique_ptr<TransferFunction> mColourBy;
    std::unique_ptr<ScalarMap> mSizeBy, mOpacityBy, mTextureBy;
    std::vector<char> mLive;
    std::vector<std::vector<Sprite>> mPerWorm; ///< a plane's strokes of each worm, in draw order
};

} // namespace

std::unique_ptr<Style> makePaint(const StyleParams& p, const Scene& s) { return std::make_unique<Paint>(p, s); }

} // namespace cubist::style::detail
