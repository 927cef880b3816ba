#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/growth/grower.h>
#include <cubist/growth/still.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/slice.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

namespace cubist::growth {

Integrator parseIntegrator(const std::string& s)
{
    if (s == "euler") return Integrator::Euler;
    if (s == "rk2") return Integrator::RK2;
    if (s == "rk4") return Integrator::RK4;
    throw ValueError("GrowOptions::integrator '" + s + "': expected euler, rk2 or rk4");
}

const char* toString(Integrator i)
{
    switch (i) {
    case Integrator::Euler: return "euler";
    case Integrator::RK2: return "rk2";
    case Integrator::RK4: return "rk4";
    }
    return "?";
}

namespace {

struct Live {
    std::uint64_t id;
    int t0;
    std::vector<std::array<double, 2>> xy;
    double level = 0; ///< GrowOptions::level's value where the curve was born
};

/// GrowOptions::level: moves (x, y) at frame t onto the level `value` of the field.
class LevelKeeper {
public:
    LevelKeeper(const volume::Cube& cube, const std::string& field) : mS(cube, field, volume::Interp::Linear)
    {
        if (cube.fieldType(field) != volume::FieldType::Float)
            throw ValueError(cube.info.source + ": GrowOptions::levelField '" + field + "' is vec3; expected a float field");
        double range = 0;
        for (const auto& f : cube.fields())
            if (f.name == field) range = f.max - f.min;
        mTiny = 1e-12 * range * range;
    }
    double at(double x, double y, double t) { return mS.at({x, y, t})[0]; }
    void project(double& x, double& y, double t, double value)
    {
        for (int k = 0; k < kLevelIterations; ++k) {
            const double v = at(x, y, t) - value;
            const double gx = 0.5 * (at(x + 1, y, t) - at(x - 1, y, t)), gy = 0.5 * (at(x, y + 1, t) - at(x, y - 1, t));
            const double g2 = gx * gx + gy * gy;
            if (!(g2 > mTiny) || !std::isfinite(v)) return;
            double dx = -v * gx / g2, dy = -v * gy / g2;
            const double len = std::hypot(dx, dy);
            if (len > kLevelStep) {
                dx *= kLevelStep / len;
                dy *= kLevelStep / len;
            }
            x += dx;
            y += dy;
        }
    }

private:
    volume::FieldSampler mS;
    double mTiny = 0;
};

inline bool inFrame(double x, double y, int W, int H)
{
    return x >= -0.5 && x <= W - 0.5 && y >= -0.5 && y <= H - 0.5;
}

/// The in-plane velocity (dx/dt, dy/dt) of the field at (x, y, t).
inline std::array<double, 2> velocity(VectorField& f, double x, double y, double t)
{
    const Vec3 v = f.at({x, y, t});
    if (!(v.z > 0) || !std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) {
        std::ostringstream s;
        s << "vector field at (" << x << ", " << y << ", " << t << ") is (" << v.x << ", " << v.y << ", " << v.z
          << "); growth needs a finite field with a positive time component (a dataset's vector field, a velocity "
             "say, grows projected into the plane: projected:NAME)";
        throw ValueError(s.str());
    }
    return {v.x / v.z, v.y / v.z};
}

/// Advances (x, y) from frame t to t + 1; false when the curve leaves the frame on the way.
bool advance(VectorField& f, const GrowOptions& o, int W, int H, double t, double& x, double& y)
{
    const int n = int(std::ceil(1.0 / o.step - 1e-9));
    const double h = 1.0 / n;
    for (int s = 0; s < n; ++s) {
        const double ts = t + s * h;
        if (o.integrator == Integrator::Euler) {
            const auto k1 = velocity(f, x, y, ts);
            x += h * k1[0];
            y += h * k1[1];
        } else if (o.integrator == Integrator::RK2) { // midpoint
            const auto k1 = velocity(f, x, y, ts);
            const double mx = x + 0.5 * h * k1[0], my = y + 0.5 * h * k1[1];
            if (!inFrame(mx, my, W, H)) return false;
            const auto k2 = velocity(f, mx, my, ts + 0.5 * h);
            x += h * k2[0];
            y += h * k2[1];
        } else {
            const auto k1 = velocity(f, x, y, ts);
            double px = x + 0.5 * h * k1[0], py = y + 0.5 * h * k1[1];
            if (!inFrame(px, py, W, H)) return false;
            const auto k2 = velocity(f, px, py, ts + 0.5 * h);
            px = x + 0.5 * h * k2[0];
            py = y + 0.5 * h * k2[1];
            if (!inFrame(px, py, W, H)) return false;
            const auto k3 = velocity(f, px, py, ts + 0.5 * h);
            px = x + h * k3[0];
            py = y + h * k3[1];
            if (!inFrame(px, py, W, H)) return false;
            const auto k4 = velocity(f, px, py, ts + h);
            x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]);
            y += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]);
        }
        if (!inFrame(x, y, W, H)) return false;
    }
    return true;
}

/// Points of one time slice in a uniform grid of cells (linked lists in flat arrays).
class CellGrid {
public:
    CellGrid(int W, int H, double cell) : mCell(cell), mNx(int(std::ceil((W + 1) / cell)) + 1), mNy(int(std::ceil((H + 1) / cell)) + 1),
                                          mHead(std::size_t(mNx) * mNy, -1) {}
    void clear()
    {
        std::fill(mHead.begin(), mHead.end(), -1);
        mX.clear();
        mY.clear();
        mNext.clear();
    }
    void insert(double x, double y)
    {
        const int c = cellOf(x, y);
        mX.push_back(x);
        mY.push_back(y);
        mNext.push_back(mHead[c]);
        mHead[c] = int(mX.size()) - 1;
    }
    /// True when a stored point lies closer than r to (x, y).
    bool anyWithin(double x, double y, double r) const
    {
        const int reach = int(std::ceil(r / mCell));
        const int cx = cellX(x), cy = cellY(y);
        const double r2 = r * r;
        for (int j = std::max(0, cy - reach); j <= std::min(mNy - 1, cy + reach); ++j)
            for (int i = std::max(0, cx - reach); i <= std::min(mNx - 1, cx + reach); ++i)
                for (int k = mHead[std::size_t(j) * mNx + i]; k >= 0; k = mNext[k]) {
                    const double dx = mX[k] - x, dy = mY[k] - y;
                    if (dx * dx + dy * dy < r2) return true;
                }
        return false;
    }

private:
    double mCell;
    int mNx, mNy;
    std::vector<int> mHead, mNext;
    std::vector<double> mX, mY;
    int cellX(double x) const { return std::clamp(int((x + 0.5) / mCell), 0, mNx - 1); }
    int cellY(double y) const { return std::clamp(int((y + 0.5) / mCell), 0, mNy - 1); }
    int cellOf(double x, double y) const { return cellY(y) * mNx + cellX(x); }
};

} // namespace

std::vector<Curve> growCurves(VectorField& field, const GrowOptions& o, GrowStats* statsOut, const ProgressFn& progress)
{
    const auto [W, H, D] = field.extent();
    const double maxSep = std::max(W, H);
    auto num = [](double v) {
        std::ostringstream s;
        s << v;
        return s.str();
    };
    // Below half a voxel, d_sep asks for more curves than the field has detail (its seeds
    // would be a quarter voxel apart): 1e-15 once grew 350,669 worms in 1 GB on 64x48x30.
    if (!(o.separation >= kMinSeparation) || o.separation > maxSep)
        throw ValueError("GrowOptions::separation " + num(o.separation) + " is outside [" + num(kMinSeparation) + ", " +
                         num(maxSep) + "] voxels (half a voxel to the frame's larger side)");
    if (!(o.testRatio > 0 && o.testRatio <= 1))
        throw ValueError("test ratio " + std::to_string(o.testRatio) + " is outside (0, 1]");
    // 100 sub-steps a frame at most: RK4 at 0.25 is already within 3e-9 voxels of exact
    // paths (README, "Grower integration"); 1e-9 once ran for minutes.
    if (!(o.step >= kMinStep && o.step <= 1))
        throw ValueError("GrowOptions::step " + num(o.step) + " is outside [" + num(kMinStep) + ", 1] frames");
    double minSep = o.separation;
    std::unique_ptr<volume::FieldSampler> imp;
    double impRef = 1;
    if (o.importance) {
        if (!(o.minSeparation >= kMinSeparation && o.minSeparation <= o.separation))
            throw ValueError("GrowOptions::minSeparation " + num(o.minSeparation) + " is outside [" + num(kMinSeparation) +
                             ", " + num(o.separation) + "] voxels (half a voxel to the separation)");
        minSep = o.minSeparation;
        imp = std::make_unique<volume::FieldSampler>(*o.importance, o.importanceField, volume::Interp::Linear);
        impRef = o.importanceRef;
        if (!(impRef > 0))
            for (const auto& f : o.importance->fields())
                if (f.name == o.importanceField && f.rangeKnown) impRef = f.max;
        if (!(impRef > 0)) impRef = 1;
    }
    // The work, estimated before it starts: evenly spaced curves take about one per d_sep^2 of
    // frame (twice that, for the curves that end and are replaced), and each frame of a
    // curve about 32 bytes (its position, its share of the tracks and of the grid).
    const double perFrame = 2.0 * double(W) * H / (minSep * minSep);
    checkMemory(perFrame * D * 32.0, "growing curves " + num(minSep) + " voxels apart through " + std::to_string(W) + "x" +
                                         std::to_string(H) + "x" + std::to_string(D) + " (about " +
                                         std::to_string(std::llround(perFrame)) + " curves a frame)");
    auto sepAt = [&](double x, double y, double t) {
        if (!imp) return o.separation;
        const double s = std::clamp(double(imp->at({x, y, t})[0]) / impRef, 0.0, 1.0);
        return o.separation + (minSep - o.separation) * s;
    };

    std::unique_ptr<StillMask> ownStill;
    const StillMask* still = o.still;
    if (!still && field.cube() && field.cube()->hasField(volume::kColorField)) {
        ownStill = std::make_unique<StillMask>(*field.cube());
        still = ownStill.get();
    }
    if (still && still->empty()) still = nullptr;
    if (still && (still->width() != W || still->height() != H || still->depth() != D))
        throw ValueError("GrowOptions::still is " + std::to_string(still->width()) + "x" + std::to_string(still->height()) +
                         "x" + std::to_string(still->depth()) + "; expected the field's " + std::to_string(W) + "x" +
                         std::to_string(H) + "x" + std::to_string(D));

    std::unique_ptr<LevelKeeper> level;
    if (o.level) {
        if (o.level->info.width != W || o.level->info.height != H || o.level->info.depth != D)
            throw ValueError("GrowOptions::level is " + std::to_string(o.level->info.width) + "x" +
                             std::to_string(o.level->info.height) + "x" + std::to_string(o.level->info.depth) +
                             "; expected the field's " + std::to_string(W) + "x" + std::to_string(H) + "x" + std::to_string(D));
        level = std::make_unique<LevelKeeper>(*o.level, o.levelField);
    }

    GrowStats stats;
    std::vector<Curve> done;
    std::vector<Live> live;
    std::uint64_t nextId = 0;
    CellGrid grid(W, H, std::max(0.25, o.testRatio * minSep));
    const double lattice = std::max(0.5, 0.5 * minSep);
    auto finish = [&](Live&& c) {
        if (int(c.xy.size()) < o.minFrames) {
            ++stats.dropped;
            return;
        }
        done.push_back({c.id, c.t0, std::move(c.xy)});
    };

    for (int t = 0; t < D; ++t) {
        // 1. Advance every live curve to this slice, in unison.
        std::vector<std::array<double, 2>> pos(live.size());
        std::vector<bool> alive(live.size(), true);
        if (t > 0)
            for (std::size_t k = 0; k < live.size(); ++k) {
                double x = live[k].xy.back()[0], y = live[k].xy.back()[1];
                bool in = advance(field, o, W, H, t - 1, x, y);
                if (in && level) {
                    level->project(x, y, t, live[k].level);
                    in = inFrame(x, y, W, H);
                }
                if (!in) {
                    alive[k] = false;
                    ++stats.leftVolume;
                }
                pos[k] = {x, y};
            }
        // 2. End curves that come too close to older ones (live is kept oldest first).
        grid.clear();
        std::vector<Live> next;
        next.reserve(live.size());
        for (std::size_t k = 0; k < live.size(); ++k) {
            if (alive[k]) {
                const double x = pos[k][0], y = pos[k][1];
                const bool close = grid.anyWithin(x, y, o.testRatio * sepAt(x, y, t));
                if (!close || (still && still->at(x, y, t))) {
                    stats.keptStill += close;
                    grid.insert(x, y);
                    live[k].xy.push_back(pos[k]);
                    next.push_back(std::move(live[k]));
                    continue;
                }
                ++stats.tooClose;
            }
            finish(std::move(live[k]));
        }
        live = std::move(next);
        // 3. Seed new curves in the interstices, on a fixed lattice, in a fixed order.
        for (double y = lattice / 2 - 0.5; y < H - 0.5; y += lattice)
            for (double x = lattice / 2 - 0.5; x < W - 0.5; x += lattice) {
                if (grid.anyWithin(x, y, sepAt(x, y, t))) continue;
                if (still && still->at(x, y, t)) {
                    ++stats.seedsStill;
                    continue;
                }
                grid.insert(x, y);
                live.push_back({nextId++, t, {{x, y}}, level ? level->at(x, y, t) : 0.0});
                ++stats.born;
            }
        reportProgress(progress, t + 1, D);
    }
    for (auto& c : live) finish(std::move(c));
    std::sort(done.begin(), done.end(), [](const Curve& a, const Curve& b) { return a.id < b.id; });
    if (statsOut) *statsOut = stats;
    return done;
}

Curve constantCurve(double x, double y, int t0, int t1, std::uint64_t id)
{
    return keyframedCurve({{double(t0), x, y}}, t0, t1, id);
}

Curve keyframedCurve(std::vector<std::array<double, 3>> keys, int t0, int t1, std::uint64_t id)
{
    if (keys.empty()) throw ValueError("keyframed worm " + std::to_string(id) + ": no keys");
    if (t1 < t0) throw ValueError("keyframed worm " + std::to_string(id) + ": frames " + std::to_string(t0) + ".." +
                                  std::to_string(t1) + " are empty");
    for (const auto& k : keys)
        if (!std::isfinite(k[0]) || !std::isfinite(k[1]) || !std::isfinite(k[2]))
            throw ValueError("keyframed worm " + std::to_string(id) + ": a key is not finite");
    std::stable_sort(keys.begin(), keys.end(), [](const auto& a, const auto& b) { return a[0] < b[0]; });
    Curve c;
    c.id = id;
    c.t0 = t0;
    for (int t = t0; t <= t1; ++t) {
        std::array<double, 2> p{keys.front()[1], keys.front()[2]};
        if (t >= keys.back()[0]) {
            p = {keys.back()[1], keys.back()[2]};
        } else if (t > keys.front()[0]) {
            std::size_t i = 0;
            while (keys[i + 1][0] <= t) ++i;
            const double s = (t - keys[i][0]) / (keys[i + 1][0] - keys[i][0]);
            p = {keys[i][1] + s * (keys[i + 1][1] - keys[i][1]), keys[i][2] + s * (keys[i + 1][2] - keys[i][2])};
        }
        c.xy.push_back(p);
    }
    return c;
}

namespace {

/// An orientation (defined modulo pi) unwrapped against the previous one along a curve.
double unwrapHalfTurn(double th, double prev)
{
    while (th - prev > M_PI / 2) th -= M_PI;
    while (th - prev < -M_PI / 2) th += M_PI;
    return th;
}

/// A worm of a curve: its id, life and x and y tracks, fitted at `spacing`.
solids::Solid wormOf(const Curve& c, const std::vector<double>& xs, const std::vector<double>& ys, double spacing)
{
    solids::Solid s;
    s.kind = solids::SolidKind::Worm;
    s.id = c.id;
    s.t0 = c.t0;
    s.t1 = c.t1();
    s.tracks.emplace_back("x", solids::fitFrames(c.t0, xs, spacing));
    s.tracks.emplace_back("y", solids::fitFrames(c.t0, ys, spacing));
    return s;
}

} // namespace

std::vector<solids::Solid> makeWorms(const std::vector<Curve>& curves, const volume::Cube* colour, double spacing,
                                     const StillMask* still)
{
    std::vector<solids::Solid> out;
    out.reserve(curves.size());
    std::unique_ptr<StillMask> ownStill;
    if (colour && !still) {
        ownStill = std::make_unique<StillMask>(*colour);
        still = ownStill.get();
    }
    if (still && still->empty()) still = nullptr;
    std::unique_ptr<volume::FieldSampler> col, ori, imp;
    double impScale = 1;
    if (colour) {
        col = std::make_unique<volume::FieldSampler>(*colour, colour->defaultField(), volume::Interp::Linear);
        if (colour->hasField("orientation"))
            ori = std::make_unique<volume::FieldSampler>(*colour, "orientation", volume::Interp::Nearest);
        if (colour->hasField("importance")) {
            imp = std::make_unique<volume::FieldSampler>(*colour, "importance", volume::Interp::Linear);
            for (const auto& f : colour->fields())
                if (f.name == "importance" && f.max > 0) impScale = 1 / f.max;
        }
    }
    for (const Curve& c : curves) {
        const std::size_t n = c.xy.size();
        std::vector<double> xs(n), ys(n);
        for (std::size_t i = 0; i < n; ++i) {
            xs[i] = c.xy[i][0];
            ys[i] = c.xy[i][1];
        }
        solids::Solid s = wormOf(c, xs, ys, spacing);
        if (col) {
            std::vector<double> r(n), g(n), b(n), a(n), im(n);
            std::size_t anchor = 0; // the point whose samples are held
            for (std::size_t i = 0; i < n; ++i) {
                // Where the video holds still and the worm has not moved from the point it last
                // sampled at, it keeps that point's colour, orientation and importance (new
                // samples would differ by noise only, and the stroke would flicker).
                if (i > 0 && still && std::hypot(xs[i] - xs[anchor], ys[i] - ys[anchor]) <= kStillDrift &&
                    still->at(xs[i], ys[i], c.t0 + int(i))) {
                    r[i] = r[i - 1];
                    g[i] = g[i - 1];
                    b[i] = b[i - 1];
                    im[i] = im[i - 1];
                    a[i] = a[i - 1];
                    continue;
                }
                anchor = i;
                const auto v = col->at({xs[i], ys[i], double(c.t0 + int(i))});
                r[i] = v[0];
                g[i] = v[1];
                b[i] = v[2];
                if (imp) im[i] = std::clamp(imp->at({xs[i], ys[i], double(c.t0 + int(i))})[0] * impScale, 0.0, 1.0);
                if (ori) {
                    double th = ori->at({xs[i], ys[i], double(c.t0 + int(i))})[0];
                    a[i] = i > 0 ? unwrapHalfTurn(th, a[i - 1]) : th;
                }
            }
            s.tracks.emplace_back("r", solids::fitFrames(c.t0, r, spacing, solids::kColourFit));
            s.tracks.emplace_back("g", solids::fitFrames(c.t0, g, spacing, solids::kColourFit));
            s.tracks.emplace_back("b", solids::fitFrames(c.t0, b, spacing, solids::kColourFit));
            if (ori) s.tracks.emplace_back("orientation", solids::fitFrames(c.t0, a, spacing));
            if (imp) s.tracks.emplace_back("importance", solids::fitFrames(c.t0, im, spacing, solids::kColourFit));
        }
        out.push_back(std::move(s));
    }
    return out;
}

std::vector<solids::Solid> makeValueWorms(const std::vector<Curve>& curves, const volume::Cube& cube,
                                          const ValueLook& look, double spacing)
{
    if (cube.fieldType(look.field) != volume::FieldType::Float) // fieldType lists the fields when absent
        throw ValueError(cube.info.source + ": field '" + look.field + "' is vec3; a worm's value track needs a float field");
    if (!look.colour) throw ValueError("ValueLook::colour: no colour map");
    volume::FieldSampler val(cube, look.field, volume::Interp::Linear);
    std::vector<solids::Solid> out;
    out.reserve(curves.size());
    for (const Curve& c : curves) {
        const std::size_t n = c.xy.size();
        std::vector<double> xs(n), ys(n), v(n), r(n), g(n), b(n), a(n), im(n);
        for (std::size_t i = 0; i < n; ++i) {
            xs[i] = c.xy[i][0];
            ys[i] = c.xy[i][1];
            const double t = double(c.t0 + int(i));
            v[i] = val.at({xs[i], ys[i], t})[0];
            // Along the level line: the in-plane gradient (central differences one voxel apart)
            // turned by pi/2, unwrapped along the curve; where it vanishes, the last direction.
            const double gx = double(val.at({xs[i] + 1, ys[i], t})[0]) - val.at({xs[i] - 1, ys[i], t})[0];
            const double gy = double(val.at({xs[i], ys[i] + 1, t})[0]) - val.at({xs[i], ys[i] - 1, t})[0];
            const double th = gx == 0 && gy == 0 ? (i > 0 ? a[i - 1] : 0.0) : std::atan2(gy, gx) + M_PI / 2;
            a[i] = i > 0 ? unwrapHalfTurn(th, a[i - 1]) : th;
            if (look.gradientRef > 0) im[i] = std::clamp(0.5 * std::hypot(gx, gy) / look.gradientRef, 0.0, 1.0);
            const auto rgb = look.colour(v[i]);
            r[i] = rgb[0];
            g[i] = rgb[1];
            b[i] = rgb[2];
        }
        solids::Solid s = wormOf(c, xs, ys, spacing);
        s.tracks.emplace_back("value", solids::fitFrames(c.t0, v, spacing));
        s.tracks.emplace_back("r", solids::fitFrames(c.t0, r, spacing, solids::kColourFit));
        s.tracks.emplace_back("g", solids::fitFrames(c.t0, g, spacing, solids::kColourFit));
        s.tracks.emplace_back("b", solids::fitFrames(c.t0, b, spacing, solids::kColourFit));
        s.tracks.emplace_back("orientation", solids::fitFrames(c.t0, a, spacing));
        if (look.gradientRef > 0) s.tracks.emplace_back("importance", solids::fitFrames(c.t0, im, spacing, solids::kColourFit));
        out.push_back(std::move(s));
    }
    return out;
}

double gradientQuantile(const volume::Cube& cube, const std::string& field, double q)
{
    if (cube.fieldType(field) != volume::FieldType::Float)
        throw ValueError(cube.info.source + ": field '" + field + "' is vec3; expected a float field");
    const int W = cube.info.width, H = cube.info.height, D = cube.info.depth;
    const std::size_t plane = std::size_t(W) * H;
    checkMemory(4.0 * double(plane) * D + 8.0 * double(plane), "the gradient of '" + field + "'");
    std::vector<float> mags(plane * std::size_t(std::max(0, D)));
    std::vector<float> s;
    for (int z = 0; z < D; ++z) {
        volume::readFrame(cube, field, z, s);
        for (int y = 0; y < H; ++y) {
            const int yu = std::max(y - 1, 0), yd = std::min(y + 1, H - 1);
            for (int x = 0; x < W; ++x) {
                const int xl = std::max(x - 1, 0), xr = std::min(x + 1, W - 1);
                const double gx = xr > xl ? (double(s[std::size_t(y) * W + xr]) - s[std::size_t(y) * W + xl]) / (xr - xl) : 0.0;
                const double gy = yd > yu ? (double(s[std::size_t(yd) * W + x]) - s[std::size_t(yu) * W + x]) / (yd - yu) : 0.0;
                const double m = std::hypot(gx, gy);
                mags[std::size_t(z) * plane + std::size_t(y) * W + x] = std::isfinite(m) ? float(m) : 0.0f;
            }
        }
    }
    if (mags.empty()) return 0;
    const auto k = mags.begin() + std::ptrdiff_t(std::clamp(q, 0.0, 1.0) * double(mags.size() - 1));
    std::nth_element(mags.begin(), k, mags.end());
    return *k;
}

} // namespace cubist::growth
