#pragma once
// Small solids for the style and render tests.
#include <cubist/solids/bspline.h>
#include <cubist/solids/solid.h>
#include <cubist/style/styles.h>

#include <array>
#include <functional>

namespace cubist::test {

/// A worm over integer frames t0..t1 at pos(t), constant colour, orientation `ori` radians.
inline solids::Solid worm(std::uint64_t id, int t0, int t1, const std::function<std::array<double, 2>(double)>& pos,
                          std::array<double, 3> colour = {0.5, 0.2, 0.1}, double ori = 0, double importance = -1)
{
    solids::Solid s;
    s.kind = solids::SolidKind::Worm;
    s.id = id;
    s.t0 = t0;
    s.t1 = t1;
    std::vector<double> xs, ys, r, g, b, o, im;
    for (int t = t0; t <= t1; ++t) {
        const auto p = pos(t);
        xs.push_back(p[0]);
        ys.push_back(p[1]);
        r.push_back(colour[0]);
        g.push_back(colour[1]);
        b.push_back(colour[2]);
        o.push_back(ori);
        im.push_back(importance);
    }
    s.tracks.emplace_back("x", solids::fitFrames(t0, xs));
    s.tracks.emplace_back("y", solids::fitFrames(t0, ys));
    s.tracks.emplace_back("r", solids::fitFrames(t0, r));
    s.tracks.emplace_back("g", solids::fitFrames(t0, g));
    s.tracks.emplace_back("b", solids::fitFrames(t0, b));
    s.tracks.emplace_back("orientation", solids::fitFrames(t0, o));
    if (importance >= 0) s.tracks.emplace_back("importance", solids::fitFrames(t0, im));
    return s;
}

/// A scene of `s` over a W x H x D video.
inline style::Scene sceneOf(const std::vector<solids::Solid>& s, int W = 64, int H = 48, int D = 20)
{
    style::Scene sc;
    sc.width = W;
    sc.height = H;
    sc.depth = D;
    sc.solids = &s;
    return sc;
}

} // namespace cubist::test
