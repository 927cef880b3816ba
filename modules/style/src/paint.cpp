// Paint strokes (Klein et al. 2002, section 4.1, @cite klein2002).
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/core/error.h>
#include <cubist/style/brushes.h>

#include <algorithm>
#include <cmath>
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
};

class Paint final : public Style {
public:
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
                   poseOf(p.transform, so->id, s.width, s.height)};
            anyOri |= w.ori != nullptr;
            anyImp |= w.imp != nullptr;
            if (mP.fraction < 1 && unit(so->id, 102) >= mP.fraction) continue;
            mWorms.push_back(w);
        }
        if (mP.orientation == "track" && !anyOri)
            throw ValueError("paint.orientation = \"track\" needs worms with an orientation track (cubist grow "
                             "--orientation); or set paint.orientation to motion or fixed");
        if (mP.importanceScale < 1 && !anyImp)
            throw ValueError("paint.importance_scale = " + std::to_string(mP.importanceScale) +
                             " needs worms with an importance track (cubist grow --density importance); or set it to 1");
        // A fixed drawing order that does not depend on the order of the solids file: larger
        // strokes first (underneath), then by id.
        std::sort(mWorms.begin(), mWorms.end(), [](const Worm& a, const Worm& b) {
            if (a.sizeFactor != b.sizeFactor) return a.sizeFactor > b.sizeFactor;
            return a.solid->id < b.solid->id;
        });
        if (mP.atlas.empty())
            mMasks = builtinBrushes();
        else
            for (const auto& f : mP.atlas) mMasks.push_back(loadMask(f));
        mModulate = textureByName(mP.texture);
        mIndex.resize(s.solids->size());
        for (std::size_t i = 0; i < mWorms.size(); ++i)
            mIndex[i] = std::uint32_t(mWorms[i].solid - s.solids->data()) + 1;
    }

    DrawList frame(double T) override
    {
        DrawList d;
        d.width = mW;
        d.height = mH;
        d.background = mP.background;
        std::vector<int> maskIndex;
        for (const auto& m : mMasks) maskIndex.push_back(d.addTexture(m));
        const int mod = mModulate ? d.addTexture(mModulate) : -1;
        const double t = mTime.at(T);
        const std::size_t n = mWorms.size();
        mScratch.resize(n);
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
                double cx, cy, vx, vy;
                w.pose.apply(w.x->at(ts), w.y->at(ts), cx, cy);
                w.pose.applyVector(w.x->derivative(ts), w.y->derivative(ts), vx, vy);
                const double imp = w.imp ? std::clamp(w.imp->at(ts), 0.0, 1.0) : 0.0;
                const double size = w.sizeFactor * w.pose.scale * (1 - (1 - mP.importanceScale) * imp);
                const double L = 0.5 * mP.length * size, Wd = 0.5 * mP.width * size;
                const double speed = std::hypot(vx, vy);
                double th;
                if (mP.orientation == "track" && w.ori)
                    th = w.ori->at(ts) + w.pose.angle;
                else if (mP.orientation == "motion" && speed > 1e-6)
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
                if (mP.brushSelect == "random")
                    m = int(unit(w.solid->id, 103) * nm);
                else if (mP.brushSelect == "size") // the largest strokes take the last mask
                    m = std::clamp(int(size / (1 + mP.sizeJitter) * nm), 0, nm - 1);
                else if (mP.brushSelect == "orientation") {
                    double a = std::fmod(th, M_PI);
                    if (a < 0) a += M_PI;
                    m = std::min(nm - 1, int(a / M_PI * nm));
                } else // time: each stroke steps through the atlas every 8 frames
                    m = int((std::uint64_t(unit(w.solid->id, 103) * nm) + std::uint64_t(std::max(0.0, ts) / 8)) % nm);
                Sprite& s = mScratch[i];
                s.cx = float(cx);
                s.cy = float(cy);
                s.ux = float(ux);
                s.uy = float(uy);
                s.vx = float(qx);
                s.vy = float(qy);
                s.mask = maskIndex[std::min(m, nm - 1)];
                s.modulate = {mod, float(mP.textureStrength)};
                s.colour = saturate({float(w.r->at(ts)), float(w.g->at(ts)), float(w.b->at(ts))}, mP.saturation);
                s.opacity = float(alpha);
                s.id = mIndex[i];
                mLive[i] = 1;
            }
        });
        SpriteLayer layer;
        layer.sprites.reserve(n);
        for (std::size_t i = 0; i < n; ++i)
            if (mLive[i]) layer.sprites.push_back(mScratch[i]);
        d.layers.emplace_back(std::move(layer));
        return d;
    }

private:
    PaintParams mP;
    TimeParams mTime;
    int mW, mH;
    std::vector<Worm> mWorms;
    std::vector<std::uint32_t> mIndex;
    std::vector<TexturePtr> mMasks;
    TexturePtr mModulate;
    std::vector<Sprite> mScratch;
    std::vector<char> mLive;
};

} // namespace

std::unique_ptr<Style> makePaint(const StyleParams& p, const Scene& s) { return std::make_unique<Paint>(p, s); }

} // namespace cubist::style::detail
