// Voronoi cells (Klein et al. 2002, section 4.2, @cite klein2002): each worm present at t
// contributes the tangent line through its position along its velocity; the back end gives
// every pixel the colour of the nearest line within the cone radius (Hoff et al.'s cones,
// computed exactly on the CPU).
#include "detail/common.h"
#include "detail/styles_impl.h"

#include <cubist/draw/brushes.h>

#include <algorithm>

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
                              std::uint32_t(so - s.solids->data()) + 1});
        }
        std::sort(mWorms.begin(), mWorms.end(), [](const W& a, const W& b) { return a.solid->id < b.solid->id; });
        mModulate = sceneTexture(s, mP.texture, "voronoi.texture");
    }

    DrawList frame(double T) override
    {
        DrawList d;
        d.width = mW;
        d.height = mH;
        d.background = mP.background;
        CellLayer layer;
        layer.radius = mP.radius;
        if (mModulate) layer.modulate = {d.addTexture(mModulate), float(mP.textureStrength)};
        layer.modScale = mP.textureScale;
        const double t = mTime.at(T);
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
        return d;
    }

private:
    struct W {
        const solids::Solid* solid;
        const solids::Track *x, *y, *r, *g, *b;
        Pose pose;
        std::uint32_t index;
    };
    VoronoiParams mP;
    TimeParams mTime;
    int mW, mH;
    std::vector<W> mWorms;
    TexturePtr mModulate;
};

} // namespace

std::unique_ptr<Style> makeVoronoi(const StyleParams& p, const Scene& s) { return std::make_unique<Voronoi>(p, s); }

} // namespace cubist::style::detail
