#pragma once
// A rendering solid (Klein et al. 2002, section 3.1, @cite klein2002): a function over a time
// interval [t0, t1] whose value at t is the parameters of one primitive, stored as named
// B-spline tracks. Worms keep their position in tracks "x" and "y"; shards and kd-tree cells
// (issue 4) keep theirs by kind.
#include <cubist/solids/bspline.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace cubist::solids {

enum class SolidKind { Worm, Shard, KdCell };
const char* toString(SolidKind);

struct Solid {
    SolidKind kind = SolidKind::Worm;
    std::uint64_t id = 0;
    double t0 = 0, t1 = 0;
    std::vector<std::pair<std::string, Track>> tracks; ///< in a fixed order, names unique

    bool contains(double t) const { return t >= t0 && t <= t1; }
    /// The track called `name`; throws ValueError naming the solid when absent.
    const Track& track(const std::string& name) const;
    bool hasTrack(const std::string& name) const;
    /// Every track's value at t, in track order (t is clamped into the interval).
    std::vector<double> evaluate(double t) const;
};

} // namespace cubist::solids
