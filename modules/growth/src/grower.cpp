#include <cubist/core/error.h>
#include <cubist/core/memory.h>
#include <cubist/growth/grower.h>
#include <cubist/growth/still.h>
#include <cubist/volume/frames.h>
#include <cubist/volume/slice.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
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

/// A worm's look sampled along its curve as the sweep passes (growWormsStreamed): makeWorms'
/// samples, point by point.
struct Look {
    std::vector<double> r, g, b, a, im;
    std::size_t anchor = 0; ///< the point whose samples are held (where the video holds still)
};

struct Live {
    std::uint64_t id;
    int t0;
    std::vector<std::array<double, 2>> xy;
    double level = 0; ///< GrowOptions::level's value where the curve was born
    Look look;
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

namespace {

std::string num(double v)
{
    std::ostringstream s;
    s << v;
    return s.str();
}

/// What growing slice t reads, each in its own frame numbers (a window's frame z is the
/// video's first + z).
struct SliceInputs {
    VectorField* field = nullptr; ///< in the video's frames; answers at [t - 1, t]
    volume::FieldSampler* importance = nullptr;
    int importanceFirst = 0;
    const StillMask* still = nullptr;
    int stillFirst = 0;
    LevelKeeper* level = nullptr;
};

/// The time sweep of growCurves, one slice at a time: growCurves runs it over the whole
/// field, growWormsStreamed a window at a time; the same steps make the same curves.
class Sweep {
public:
    /// Checks the options (the separations, the test ratio and the step), as growCurves names them.
    Sweep(int W, int H, int D, const GrowOptions& o, bool withImportance) : mO(o), mW(W), mH(H), mD(D)
    {
        const double maxSep = std::max(W, H);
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
        mMinSep = o.separation;
        if (withImportance) {
            if (!(o.minSeparation >= kMinSeparation && o.minSeparation <= o.separation))
                throw ValueError("GrowOptions::minSeparation " + num(o.minSeparation) + " is outside [" + num(kMinSeparation) +
                                 ", " + num(o.separation) + "] voxels (half a voxel to the separation)");
            mMinSep = o.minSeparation;
        }
        mGrid.emplace(W, H, std::max(0.25, o.testRatio * mMinSep));
    }

    /// The work, estimated before it starts: evenly spaced curves take about one per d_sep^2
    /// of frame (twice that, for the curves that end and are replaced), and each frame of a
    /// curve about `bytesPerFrame` (its position, its share of the tracks and of the grid).
    void checkWork(double bytesPerFrame = 32.0) const
    {
        const double perFrame = 2.0 * double(mW) * mH / (mMinSep * mMinSep);
        checkMemory(perFrame * mD * bytesPerFrame, "growing curves " + num(mMinSep) + " voxels apart through " +
                                                       std::to_string(mW) + "x" + std::to_string(mH) + "x" +
                                                       std::to_string(mD) + " (about " +
                                                       std::to_string(std::llround(perFrame)) + " curves a frame)");
    }

    void setImportanceRef(double ref) { mImpRef = ref; }

    /// Grows slice t (0, 1, ... in order): every live curve advanced to it, those too close to
    /// an older one or out of the frame handed to `finish`, new curves seeded.
    template <class Finish>
    void step(int t, const SliceInputs& in, Finish&& finish)
    {
        const GrowOptions& o = mO;
        auto sepAt = [&](double x, double y, double tt) {
            if (!in.importance) return o.separation;
            const double s = std::clamp(double(in.importance->at({x, y, tt - in.importanceFirst})[0]) / mImpRef, 0.0, 1.0);
            return o.separation + (mMinSep - o.separation) * s;
        };
        auto stillAt = [&](double x, double y, int tt) { return in.still && in.still->at(x, y, tt - in.stillFirst); };
        // 1. Advance every live curve to this slice, in unison.
        std::vector<std::array<double, 2>> pos(mLive.size());
        std::vector<bool> alive(mLive.size(), true);
        if (t > 0)
            for (std::size_t k = 0; k < mLive.size(); ++k) {
                double x = mLive[k].xy.back()[0], y = mLive[k].xy.back()[1];
                bool in2 = advance(*in.field, o, mW, mH, t - 1, x, y);
                if (in2 && in.level) {
                    in.level->project(x, y, t, mLive[k].level);
                    in2 = inFrame(x, y, mW, mH);
                }
                if (!in2) {
                    alive[k] = false;
                    ++stats.leftVolume;
                }
                pos[k] = {x, y};
            }
        // 2. End curves that come too close to older ones (live is kept oldest first).
        mGrid->clear();
        std::vector<Live> next;
        next.reserve(mLive.size());
        for (std::size_t k = 0; k < mLive.size(); ++k) {
            if (alive[k]) {
                const double x = pos[k][0], y = pos[k][1];
                const bool close = mGrid->anyWithin(x, y, o.testRatio * sepAt(x, y, t));
                if (!close || stillAt(x, y, t)) {
                    stats.keptStill += close;
                    mGrid->insert(x, y);
                    mLive[k].xy.push_back(pos[k]);
                    next.push_back(std::move(mLive[k]));
                    continue;
                }
                ++stats.tooClose;
            }
            end(std::move(mLive[k]), finish);
        }
        mLive = std::move(next);
        // 3. Seed new curves in the interstices, on a fixed lattice, in a fixed order.
        const double lattice = std::max(0.5, 0.5 * mMinSep);
        for (double y = lattice / 2 - 0.5; y < mH - 0.5; y += lattice)
            for (double x = lattice / 2 - 0.5; x < mW - 0.5; x += lattice) {
                if (mGrid->anyWithin(x, y, sepAt(x, y, t))) continue;
                if (stillAt(x, y, t)) {
                    ++stats.seedsStill;
                    continue;
                }
                mGrid->insert(x, y);
                mLive.push_back({mNextId++, t, {{x, y}}, in.level ? in.level->at(x, y, t) : 0.0, {}});
                ++stats.born;
            }
    }

    /// Ends the curves still alive after the last slice.
    template <class Finish>
    void endAll(Finish&& finish)
    {
        for (auto& c : mLive) end(std::move(c), finish);
        mLive.clear();
    }

    std::vector<Live>& live() { return mLive; }
    GrowStats stats;

private:
    const GrowOptions& mO;
    int mW, mH, mD;
    double mMinSep = 0, mImpRef = 1;
    std::vector<Live> mLive;
    std::uint64_t mNextId = 0;
    std::optional<CellGrid> mGrid;

    template <class Finish>
    void end(Live&& c, Finish& finish)
    {
        if (int(c.xy.size()) < mO.minFrames) {
            ++stats.dropped;
            return;
        }
        finish(std::move(c));
    }
};

} // namespace

std::vector<Curve> growCurves(VectorField& field, const GrowOptions& o, GrowStats* statsOut, const ProgressFn& progress)
{
    const auto [W, H, D] = field.extent();
    Sweep sweep(W, H, D, o, o.importance != nullptr);
    std::unique_ptr<volume::FieldSampler> imp;
    if (o.importance) {
        imp = std::make_unique<volume::FieldSampler>(*o.importance, o.importanceField, volume::Interp::Linear);
        double impRef = o.importanceRef;
        if (!(impRef > 0))
            for (const auto& f : o.importance->fields())
                if (f.name == o.importanceField && f.rangeKnown) impRef = f.max;
        if (!(impRef > 0)) impRef = 1;
        sweep.setImportanceRef(impRef);
    }
    sweep.checkWork();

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

    std::vector<Curve> done;
    auto finish = [&](Live&& c) { done.push_back({c.id, c.t0, std::move(c.xy)}); };
    SliceInputs in;
    in.field = &field;
    in.importance = imp.get();
    in.still = still;
    in.level = level.get();
    for (int t = 0; t < D; ++t) {
        sweep.step(t, in, finish);
        reportProgress(progress, t + 1, D);
    }
    sweep.endAll(finish);
    std::sort(done.begin(), done.end(), [](const Curve& a, const Curve& b) { return a.id < b.id; });
    if (statsOut) *statsOut = sweep.stats;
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

namespace {

/// makeWorms' samplers of a colour cube: its colour, and its orientation and importance where
/// it has them (importance divided by its stored maximum).
struct LookSamplers {
    std::unique_ptr<volume::FieldSampler> col, ori, imp;
    double impScale = 1;
    explicit LookSamplers(const volume::Cube& colour)
    {
        col = std::make_unique<volume::FieldSampler>(colour, colour.defaultField(), volume::Interp::Linear);
        if (colour.hasField("orientation"))
            ori = std::make_unique<volume::FieldSampler>(colour, "orientation", volume::Interp::Nearest);
        if (colour.hasField("importance")) {
            imp = std::make_unique<volume::FieldSampler>(colour, "importance", volume::Interp::Linear);
            for (const auto& f : colour.fields())
                if (f.name == "importance" && f.max > 0) impScale = 1 / f.max;
        }
    }
};

/// Samples point i of a curve (frame t = t0 + i; the samplers' and the mask's frame t - first)
/// into `l`, whose points 0..i-1 are sampled.
void samplePoint(Look& l, LookSamplers& s, const StillMask* still, int first, const std::vector<std::array<double, 2>>& xy,
                 std::size_t i, int t)
{
    const double x = xy[i][0], y = xy[i][1];
    // Where the video holds still and the worm has not moved from the point it last sampled
    // at, it keeps that point's colour, orientation and importance (new samples would differ
    // by noise only, and the stroke would flicker).
    if (i > 0 && still && std::hypot(x - xy[l.anchor][0], y - xy[l.anchor][1]) <= kStillDrift && still->at(x, y, t - first)) {
        for (auto* v : {&l.r, &l.g, &l.b, &l.im, &l.a}) v->push_back(v->back());
        return;
    }
    l.anchor = i;
    const Vec3 p{x, y, double(t - first)};
    const auto v = s.col->at(p);
    l.r.push_back(v[0]);
    l.g.push_back(v[1]);
    l.b.push_back(v[2]);
    l.im.push_back(s.imp ? std::clamp(s.imp->at(p)[0] * s.impScale, 0.0, 1.0) : 0.0);
    if (s.ori) {
        const double th = s.ori->at(p)[0];
        l.a.push_back(i > 0 ? unwrapHalfTurn(th, l.a.back()) : th);
    } else {
        l.a.push_back(0.0);
    }
}

/// The worm of a curve and its sampled look (none: x and y alone).
solids::Solid wormFrom(const Curve& c, const Look* l, bool ori, bool imp, double spacing)
{
    const std::size_t n = c.xy.size();
    std::vector<double> xs(n), ys(n);
    for (std::size_t i = 0; i < n; ++i) {
        xs[i] = c.xy[i][0];
        ys[i] = c.xy[i][1];
    }
    solids::Solid s = wormOf(c, xs, ys, spacing);
    if (l) {
        s.tracks.emplace_back("r", solids::fitFrames(c.t0, l->r, spacing, solids::kColourFit));
        s.tracks.emplace_back("g", solids::fitFrames(c.t0, l->g, spacing, solids::kColourFit));
        s.tracks.emplace_back("b", solids::fitFrames(c.t0, l->b, spacing, solids::kColourFit));
        if (ori) s.tracks.emplace_back("orientation", solids::fitFrames(c.t0, l->a, spacing));
        if (imp) s.tracks.emplace_back("importance", solids::fitFrames(c.t0, l->im, spacing, solids::kColourFit));
    }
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
    std::optional<LookSamplers> look;
    if (colour) look.emplace(*colour);
    for (const Curve& c : curves) {
        Look l;
        if (look)
            for (std::size_t i = 0; i < c.xy.size(); ++i) samplePoint(l, *look, still, 0, c.xy, i, c.t0 + int(i));
        out.push_back(wormFrom(c, look ? &l : nullptr, look && look->ori, look && look->imp, spacing));
    }
    return out;
}

std::vector<solids::Solid> growWormsStreamed(int W, int H, int D, const std::function<GrowWindow(int t)>& windowFor,
                                             const GrowOptions& o, bool density, const std::string& flowField,
                                             double spacing, GrowStats* statsOut, const ProgressFn& progress,
                                             const std::function<void(solids::Solid&&)>& sink)
{
    if (o.importance || o.still || o.level)
        throw ValueError("growWormsStreamed: GrowOptions::importance, still and level are each window's (expected them null)");
    if (W < 1 || H < 1 || D < 1)
        throw ValueError("growWormsStreamed: a " + std::to_string(W) + "x" + std::to_string(H) + "x" + std::to_string(D) +
                         " video (expected at least one voxel)");
    Sweep sweep(W, H, D, o, density);
    // What is held: the live curves with their samples, and the finished worms' control points
    // (about a quarter of a curve's frames, seven tracks): about 16 bytes a curve's frame.
    sweep.checkWork(16.0);

    // The current window and what reads it, let go of (samplers first) before the next is asked for.
    struct Window {
        GrowWindow w;
        std::unique_ptr<VectorField> field;
        std::unique_ptr<volume::FieldSampler> importance;
        std::unique_ptr<StillMask> still;
        std::optional<LookSamplers> look;
    };
    std::optional<Window> win;
    // A window's field, answering in the video's frames.
    class Shifted : public VectorField {
    public:
        Shifted(VectorField& f, int first, std::array<int, 3> ext) : mF(f), mFirst(first), mExt(ext) {}
        Vec3 at(const Vec3& p) override { return mF.at({p.x, p.y, p.z - mFirst}); }
        std::array<int, 3> extent() const override { return mExt; }

    private:
        VectorField& mF;
        int mFirst;
        std::array<int, 3> mExt;
    };
    std::unique_ptr<Shifted> shifted;
    bool lookOri = false, lookImp = false, lookSet = false;

    std::vector<solids::Solid> done;
    auto finish = [&](Live&& c) {
        const Curve curve{c.id, c.t0, std::move(c.xy)};
        if (sink) sink(wormFrom(curve, &c.look, lookOri, lookImp, spacing));
        else done.push_back(wormFrom(curve, &c.look, lookOri, lookImp, spacing));
    };
    SliceInputs in;
    for (int t = 0; t < D; ++t) {
        if (!win || t >= win->w.first + win->w.cube->info.depth) {
            in = SliceInputs{};
            shifted.reset();
            win.reset(); // the samplers, then the cube (unless the caller holds it)
            GrowWindow next = windowFor(t);
            const int need = t > 0 ? t - 1 : 0;
            if (!next.cube || next.first > need || next.first + next.cube->info.depth <= t ||
                next.cube->info.width != W || next.cube->info.height != H)
                throw ValueError("growWormsStreamed: the window for frame " + std::to_string(t) + " holds " +
                                 (next.cube ? std::to_string(next.cube->info.width) + "x" + std::to_string(next.cube->info.height) +
                                                  " frames " + std::to_string(next.first) + " to " +
                                                  std::to_string(next.first + next.cube->info.depth - 1)
                                            : std::string("nothing")) +
                                 " (expected " + std::to_string(W) + "x" + std::to_string(H) + " frames " +
                                 std::to_string(need) + " to " + std::to_string(t) + ")");
            win.emplace();
            win->w = std::move(next);
            const volume::Cube& c = *win->w.cube;
            win->field = gridField(c, flowField);
            shifted = std::make_unique<Shifted>(*win->field, win->w.first, std::array<int, 3>{W, H, D});
            if (density) {
                win->importance = std::make_unique<volume::FieldSampler>(c, o.importanceField, volume::Interp::Linear);
                double impRef = o.importanceRef;
                if (!(impRef > 0))
                    for (const auto& f : c.fields())
                        if (f.name == o.importanceField && f.rangeKnown) impRef = f.max;
                if (!(impRef > 0)) impRef = 1;
                sweep.setImportanceRef(impRef);
            }
            if (c.hasField(volume::kColorField)) {
                win->still = std::make_unique<StillMask>(c);
                win->look.emplace(c);
                if (!lookSet) {
                    lookOri = bool(win->look->ori);
                    lookImp = bool(win->look->imp);
                    lookSet = true;
                } else if (lookOri != bool(win->look->ori) || lookImp != bool(win->look->imp)) {
                    throw ValueError("growWormsStreamed: the window for frame " + std::to_string(t) +
                                     " holds other fields than the first window (expected the same grids in every window)");
                }
            }
            in.field = shifted.get();
            in.importance = win->importance.get();
            in.importanceFirst = win->w.first;
            in.still = win->still && !win->still->empty() ? win->still.get() : nullptr;
            in.stillFirst = win->w.first;
        }
        sweep.step(t, in, finish);
        if (win->look)
            for (Live& c : sweep.live())
                samplePoint(c.look, *win->look, in.still, win->w.first, c.xy, c.xy.size() - 1, t);
        reportProgress(progress, t + 1, D);
    }
    sweep.endAll(finish);
    win.reset();
    std::sort(done.begin(), done.end(), [](const solids::Solid& a, const solids::Solid& b) { return a.id < b.id; });
    if (statsOut) *statsOut = sweep.stats;
    return done;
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
