#pragma once
// Evenly spaced curves grown through time along a vector field (Klein et al. 2002, section
// 3.2, after Jobard and Lefer 1997; @cite klein2002 @cite jobard1997): sweep from the first
// frame forward, keep every live curve of one time slice, advance them all to the next slice
// in unison, end a curve that comes closer than the test distance to an older one (checked
// through a grid of neighbouring cells) or leaves the volume, and seed new curves in the
// interstices so that spacing stays even.
#include <cubist/core/progress.h>
#include <cubist/growth/field.h>
#include <cubist/solids/solid.h>

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace cubist::growth {

class StillMask;

enum class Integrator { Euler, RK2, RK4 };
/// "euler" | "rk2" | "rk4"; throws ValueError.
Integrator parseIntegrator(const std::string&);
const char* toString(Integrator);

/// The finest separation (voxels) and step (frames) a grower takes: below them the field has
/// no more detail to follow, and the work grows without bound.
inline constexpr double kMinSeparation = 0.5;
inline constexpr double kMinStep = 0.01;
/// Where the video holds still (StillMask), a worm within kStillDrift voxels of the point it
/// last sampled at keeps that point's look (makeWorms).
inline constexpr double kStillDrift = 0.5;

struct GrowOptions {
    double separation = 8;   ///< d_sep: new curves start at least this far (voxels) from others
    double testRatio = 0.5;  ///< a curve ends when closer than testRatio * d_sep to an older one
    double step = 1.0;       ///< integration step in frames, in [0.01, 1]; positions are kept per frame
    Integrator integrator = Integrator::RK2;
    int minFrames = 2;       ///< curves that live fewer frames are dropped
    /// Importance-driven density: where importance reaches `importanceRef`, d_sep falls to
    /// `minSeparation` (linearly from `separation` at importance 0). Off when importance is null.
    const volume::Cube* importance = nullptr;
    std::string importanceField = "importance";
    double minSeparation = 0;
    double importanceRef = 0; ///< 0: the field's stored maximum
    /// Where the mask holds (issue 12) no curve is born and none ends for coming too close (it
    /// may still leave the frame): on a static background the worms of frame 0 stay, whatever
    /// the field says there (where the video does not change, motion is not observable: a
    /// flow's vectors there are its noise). Null: a StillMask of the field's cube
    /// (VectorField::cube, a grid of it such as its optical flow) when the cube has a "color"
    /// field, else none (constant, function and shard fields); an empty mask: none.
    const StillMask* still = nullptr;
    /// Level keeping (issue 14): when set, a float field of a cube of the field's extent; each
    /// curve keeps the value the field had where it was born. After each frame's step it moves
    /// along the field's in-plane gradient (central differences one voxel apart) onto that
    /// value: Newton steps, at most kLevelIterations, each at most kLevelStep voxels, none
    /// where the gradient's square is below 1e-12 of the field's range squared. A corrector
    /// for integrating a constant-density field, whose steps drift off the level set.
    const volume::Cube* level = nullptr;
    std::string levelField;
};

inline constexpr int kLevelIterations = 2;
inline constexpr double kLevelStep = 0.5;

/// A grown curve: positions (x, y) at frames t0, t0 + 1, ...
struct Curve {
    std::uint64_t id = 0;
    int t0 = 0;
    std::vector<std::array<double, 2>> xy;
    int t1() const { return t0 + int(xy.size()) - 1; }
};

struct GrowStats {
    std::int64_t born = 0, tooClose = 0, leftVolume = 0, dropped = 0;
    std::int64_t keptStill = 0;  ///< curves too close to an older one, kept where the video holds still
    std::int64_t seedsStill = 0; ///< free lattice points not seeded because the video holds still there
};

/// Grows curves through the whole extent of the field. Deterministic. Throws ValueError for
/// a separation (or minimum separation) below kMinSeparation or larger than the frame, a step
/// outside [kMinStep, 1], a field whose time component is not positive and finite where a
/// curve is (naming the point), and (checkMemory) when the estimated curves would not fit the
/// memory budget.
std::vector<Curve> growCurves(VectorField& field, const GrowOptions& = {}, GrowStats* stats = nullptr,
                              const ProgressFn& = {});

/// One window of a cube too long to hold, for streamed growth (issue 15, item 4): frames
/// [first, first + cube->info.depth) of the video at z 0, 1, ... (what volume::loadCube with
/// LoadOptions::frames gives), with the grids the growth reads: its colour, the flow, and
/// importance and orientation where the worms use them. Fields' stored ranges are the whole
/// cube's (a window of a cache file keeps them).
struct GrowWindow {
    std::shared_ptr<const volume::Cube> cube;
    int first = 0;
};

/// growCurves then makeWorms of a W x H x D video, swept a window at a time (issue 15, item
/// 4): the same solids, bit for bit, as growCurves on a gridField of the whole cube's
/// `flowField` (with GrowOptions::still the whole cube's StillMask and, with `density`,
/// GrowOptions::importance the whole cube) followed by makeWorms(curves, &whole, spacing,
/// still), without holding the whole. `windowFor(t)` is called when the sweep reaches frame
/// t = 0 and every frame past the last window's: it returns a window holding frames t - 1
/// (for t > 0) and t (ValueError otherwise), and the sweep lets go of the last window before
/// it asks. Each window's colour gives its StillMask, which reads frame t - 1 for frame t:
/// the windows' masks are the whole's. `o`'s importance, still and level must be null
/// (ValueError); `density` seeds by each window's o.importanceField. Memory: one window, the
/// live curves with their samples and the finished solids. With `sink`, each worm goes to it
/// as its curve ends (in that order, not by id: solids::SolidsWriter orders them) and none is
/// held or returned.
std::vector<solids::Solid> growWormsStreamed(int W, int H, int D, const std::function<GrowWindow(int t)>& windowFor,
                                             const GrowOptions& o, bool density, const std::string& flowField,
                                             double spacing = 4.0, GrowStats* stats = nullptr, const ProgressFn& = {},
                                             const std::function<void(solids::Solid&&)>& sink = {});

/// The two other ways the paper makes worms (section 3.2): a position that stays still over
/// frames t0..t1, and points placed at key frames, linear between keys and held outside them.
/// keys: (t, x, y) in any order; throws ValueError for no keys, non-finite values, or t1 < t0.
Curve constantCurve(double x, double y, int t0, int t1, std::uint64_t id = 0);
Curve keyframedCurve(std::vector<std::array<double, 3>> keys, int t0, int t1, std::uint64_t id = 0);

/// Worm solids from curves: tracks "x", "y" fitted with control points every `spacing`
/// frames, plus "r", "g", "b" sampled from the cube's colour along the curve and, when the
/// cube has it, "orientation" (unwrapped along the curve so that the track is continuous) and
/// "importance" (divided by the field's stored maximum, so in [0, 1]). Where `still` says the
/// video holds still at a curve's point (frames after its first) and the curve lies within
/// kStillDrift of the point it last sampled at, the point takes the previous point's colour,
/// orientation and importance instead of sampling noise. `still` null: computed from
/// `colour` (StillMask(*colour), defaults); an empty mask holds nothing.
std::vector<solids::Solid> makeWorms(const std::vector<Curve>& curves, const volume::Cube* colour,
                                     double spacing = 4.0, const StillMask* still = nullptr);

/// A scalar volume's look (issue 14): the worms record the data of a float field and take
/// their colour from it.
struct ValueLook {
    std::string field;                                  ///< a float field of the cube
    std::function<std::array<double, 3>(double)> colour; ///< the value's linear-light colour
    /// > 0: an "importance" track, |grad_xy field| / gradientRef clamped to [0, 1] (the
    /// gradient as the orientation's); 0: none.
    double gradientRef = 0;
};

/// The q-quantile (in [0, 1]) of |grad_xy field| over a float field's voxels, central
/// differences in index space (one-sided at the faces): a scale for ValueLook::gradientRef.
double gradientQuantile(const volume::Cube& cube, const std::string& field, double q = 0.99);

/// Worm solids on a scalar volume: tracks "x", "y", "value" (the field sampled trilinearly
/// along the curve, the data as it is), "r", "g", "b" (look.colour of each sample) and
/// "orientation" (along the field's level line in the plane: its gradient, by central
/// differences one voxel apart, turned by pi/2; unwrapped) and, with look.gradientRef, an
/// "importance" track, fitted as makeWorms fits them. Throws ValueError naming the field and listing the cube's fields
/// when it is absent, and naming it when it is not a float field.
std::vector<solids::Solid> makeValueWorms(const std::vector<Curve>& curves, const volume::Cube& cube,
                                          const ValueLook& look, double spacing = 4.0);

} // namespace cubist::growth
