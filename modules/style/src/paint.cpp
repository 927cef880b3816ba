// Paint strokes (Klein et al. 2002, section 4.1, @cite klein2002).
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>
#include <cubist/draw/brushes.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <tbb/parallel_for.h>

namespace cubist::style::detail {

namespace {

struct Worm {
    const solids::Solid* solid;
    const solids::Track *x, *y, *r, *g, *b, *ori = nullptr, *imp = nullptr;
    double sizeFactor; ///< 1 +- size jitter
    bool bornInside, endsInside;
    Pose pose;
    // When all its tracks share one layout (as grown worms do), the control points are
    // packed in draw order, interleaved by control point, so that a frame reads each worm's
    // four active control points of every track from one place and computes the basis once.
    std::uint32_t index = 0; ///< 1 + the solid's index in the scene (the sprite id)
    bool packed = false;
    solids::BSplineLayout layout{0, 0, 4};
    std::size_t off = 0;
    std::size_t rangeOff = 0;
};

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
        bool anyOri = false, anyImp = false;
        for (const auto* so : worms) {
            Worm w{so,
                   &so->track("x"),
                   &so->track("y"),
                   &so->track("r"),
                   &so->track("g"),
                   &so->track("b"),
                   so->hasTrack("orientation") ? &so->track("orientation") : nullptr,
                   so->hasTrack("importance") ? &so->track("importance") : nullptr,
                   1 + mP.sizeJitter * sym(so->id, 101),
                   so->t0 > 0,
                   so->t1 < s.depth - 1,
                   poseOf(p.transform, so->id, s.width, s.height),
                   std::uint32_t(so - s.solids->data()) + 1};
            anyOri |= w.ori != nullptr;
            anyImp |= w.imp != nullptr;
            if (mP.fraction < 1 && unit(so->id, 102) >= mP.fraction) continue;
            mWorms.push_back(w);
        }
        if (mP.orientation == "track" && !anyOri)
            throw ValueError(solidsPrefix(s) + "paint.orientation = \"track\" needs worms with an orientation track (cubist grow "
                             "--orientation); or set paint.orientation to motion or fixed");
        if (mP.importanceScale < 1 && !anyImp)
            throw ValueError(solidsPrefix(s) + "paint.importance_scale = " + std::to_string(mP.importanceScale) +
                             " needs worms with an importance track (cubist grow --density importance); or set it to 1");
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
        mOrient = mP.orientation == "track" ? Orient::Track : mP.orientation == "motion" ? Orient::Motion : Orient::Fixed;
        mSelect = mP.brushSelect == "random"        ? Select::Random
                  : mP.brushSelect == "size"        ? Select::Size
                  : mP.brushSelect == "orientation" ? Select::Orientation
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

    void frame(double T, DrawList& d) override
    {
        // keep the sprite layer's storage, drop everything else
        SpriteLayer layer;
        if (d.layers.size() == 1 && std::holds_alternative<SpriteLayer>(d.layers[0]))
            layer.sprites.swap(std::get<SpriteLayer>(d.layers[0]).sprites);
        d.layers.clear();
        d.textures.clear();
        d.width = mW;
        d.height = mH;
        d.background = mP.background;
        std::vector<int> maskIndex;
        for (const auto& m : mMasks) maskIndex.push_back(d.addTexture(m));
        const int mod = mModulate ? d.addTexture(mModulate) : -1;
        const double t = mTime.at(T);
        const std::size_t n = mWorms.size();
        layer.sprites.resize(n);
        auto& out = layer.sprites;
        mLive.assign(n, 0);
        const double fixedAngle = mP.angle * M_PI / 180;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 512), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const Worm& w = mWorms[i];
                const double ts = t + w.pose.dt;
                if (ts < w.solid->t0 || ts > w.solid->t1) continue;
                double alpha = mP.opacity;
                if (mP.fadeFrames > 0) { // born or dying inside the video: fade, do not pop
                    if (w.bornInside) alpha *= std::min(1.0, (ts - w.solid->t0) / mP.fadeFrames);
                    if (w.endsInside) alpha *= std::min(1.0, (w.solid->t1 - ts) / mP.fadeFrames);
                }
                if (!(alpha > 0)) continue;
                double v[kK], dx, dy;
                if (w.packed) {
                    const auto bw = w.layout.weights(ts), dw = w.layout.derivativeWeights(ts);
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
                double cx, cy, vx, vy;
                w.pose.apply(v[0], v[1], cx, cy);
                w.pose.applyVector(dx, dy, vx, vy);
                const double imp = w.imp ? std::clamp(v[6], 0.0, 1.0) : 0.0;
                const double size = w.sizeFactor * w.pose.scale * (1 - (1 - mP.importanceScale) * imp);
                const double L = 0.5 * mP.length * size, Wd = 0.5 * mP.width * size;
                const double speed = std::hypot(vx, vy);
                double th;
                if (mOrient == Orient::Track && w.ori)
                    th = v[5] + w.pose.angle;
                else if (mOrient == Orient::Motion && speed > 1e-6)
                    th = std::atan2(vy, vx);
                else
                    th = fixedAngle + w.pose.angle;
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
                int m = 0;
                const int nm = int(maskIndex.size());
                if (mSelect == Select::Random)
                    m = int(unit(w.solid->id, 103) * nm);
                else if (mSelect == Select::Size) // the largest strokes take the last mask
                    m = std::clamp(int(size / (1 + mP.sizeJitter) * nm), 0, nm - 1);
                else if (mSelect == Select::Orientation) {
                    double a = std::fmod(th, M_PI);
                    if (a < 0) a += M_PI;
                    m = std::min(nm - 1, int(a / M_PI * nm));
                } else // time: each stroke steps through the atlas every 8 frames
                    m = int((std::uint64_t(unit(w.solid->id, 103) * nm) + std::uint64_t(std::max(0.0, ts) / 8)) % nm);
                Sprite& s = out[i];
                s.cx = float(cx);
                s.cy = float(cy);
                s.ux = float(ux);
                s.uy = float(uy);
                s.vx = float(qx);
                s.vy = float(qy);
                s.mask = maskIndex[std::min(m, nm - 1)];
                s.modulate = {mod, float(mP.textureStrength)};
                s.colour = saturate({float(v[2]), float(v[3]), float(v[4])}, mP.saturation);
                s.opacity = float(alpha);
                s.id = w.index;
                mLive[i] = 1;
            }
        });
        std::size_t m = 0; // compact in place, in order
        for (std::size_t i = 0; i < n; ++i)
            if (mLive[i]) out[m++] = out[i];
        out.resize(m);
        d.layers.emplace_back(std::move(layer));
    }

private:
    PaintParams mP;
    TimeParams mTime;
    int mW, mH;
    std::vector<Worm> mWorms;
    std::vector<double> mCtrl;
    std::vector<double> mRanges; ///< per packed worm, lo and hi of its kK tracks
    Orient mOrient = Orient::Track;
    Select mSelect = Select::Random;
    std::vector<TexturePtr> mMasks;
    TexturePtr mModulate;
    std::vector<char> mLive;
};

} // namespace

std::unique_ptr<Style> makePaint(const StyleParams& p, const Scene& s) { return std::make_unique<Paint>(p, s); }

} // namespace cubist::style::detail
