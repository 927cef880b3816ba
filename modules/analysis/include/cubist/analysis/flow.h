#pragma once
// Dense optical flow between consecutive frames through OpenCV, stored as a vec3 field
// (dx, dy, 1) in voxels per frame, so that solids can be grown along it (paper section 3.2).
#include <cubist/core/progress.h>
#include <cubist/volume/cube.h>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace cubist::analysis {

inline constexpr const char* kFlowField = "flow"; ///< Vec3 (dx, dy, 1)

/// Dis and Farneback: optical flow of the frames (or of a scalar's slices). IsoDensity: the
/// motion that keeps a scalar field constant as the sweep advances (computeIsoDensityFlow).
enum class FlowMethod { Dis, Farneback, IsoDensity };
/// "dis" | "farneback" | "isodensity"; throws ValueError.
FlowMethod parseFlowMethod(const std::string&);
const char* toString(FlowMethod);

/// What the method's flow is multiplied by before it is stored (issue 12): where nothing
/// observable moves, the worms grown along the flow must hold still.
enum class FlowConfidence {
    None,   ///< the method's flow as it is
    Change, ///< 0 where the two frames differ by no more than their noise (the default)
    /// Change, times 0 where the frame has too little structure (gradient energy) to show
    /// motion; measured to cost moving flat regions their motion (README's trade table).
    ChangeAndStructure,
};
/// "none" | "change" | "change+structure"; throws ValueError.
FlowConfidence parseFlowConfidence(const std::string&);
const char* toString(FlowConfidence);

/// IsoDensity's default regulariser (README's eps trade table).
inline constexpr double kDefaultIsoEps = 1e-3;

struct FlowOptions {
    FlowMethod method = FlowMethod::Dis;
    int disPreset = 1;   ///< DIS: 0 ultrafast, 1 fast, 2 medium
    FlowConfidence confidence = FlowConfidence::Change;
    /// Change: the mean |difference| of the two frames' 8-bit luma over a 15x15 box (the
    /// issue's measure of a static background), in units of the noise sigma: the confidence
    /// is 0 below changeLow, 1 above changeHigh, linear between.
    double changeLow = 1.5, changeHigh = 2.0;
    /// The frames' noise (standard deviation, 8-bit levels). 0: estimated on every frame
    /// (frameNoiseLevel), at least kMinNoiseLevel.
    double noiseLevel = 0;
    std::string field;   ///< colour field (default: the cube's default field); IsoDensity: the scalar
    /// IsoDensity's regulariser, in units of the scalar's range (max - min) per voxel: the
    /// flow is -rho_s grad rho / (|grad rho|^2 + (eps * range)^2).
    double eps = kDefaultIsoEps;
};

/// The least noise level the estimate reports: the rounding of 8-bit codes (0.29 levels) and
/// a little more, so that frames without visible noise still gate differences of 1 level.
inline constexpr double kMinNoiseLevel = 0.3;

/// flow(x, y, t) is the forward motion from frame t to t + 1 of the pixel at (x, y), computed
/// on the frames' sRGB-encoded luma (8-bit, as OpenCV's methods expect) and multiplied by
/// flowConfidence. The last frame repeats the flow of the one before (constant velocity); a
/// one-frame cube gets (0, 0, 1). Adds the grid "flow" to `cube`. Float fields whose range
/// leaves [0, 1] (scalar volumes) are first mapped linearly from their range onto [0, 1].
/// FlowMethod::IsoDensity is computeIsoDensityFlow's.
void computeFlow(volume::Cube& cube, const FlowOptions& = {}, const ProgressFn& = {});

/// What computeFlow hands from one window of a long cube to the next (streamed analysis,
/// ensureFieldsStreamed): DIS starts each pair from the flow of the pair before, its own
/// unconfined flow, so a window that starts at the frame where the last one's final pair
/// ended, given that flow, computes the whole cube's flow exactly. Empty until a window has
/// run; Farneback and IsoDensity keep nothing.
class FlowCarry {
public:
    FlowCarry();
    ~FlowCarry();
    FlowCarry(FlowCarry&&) noexcept;
    FlowCarry& operator=(FlowCarry&&) noexcept;
    struct State;
    std::unique_ptr<State> state;
};

/// computeFlow of a window whose first frame is the last frame of the window `carry` last ran
/// on (so that the window's first pair follows that one's last): DIS starts from the carried
/// flow, and `carry` receives the window's own last. With an empty carry, computeFlow.
void computeFlow(volume::Cube& cube, const FlowOptions&, const ProgressFn&, FlowCarry& carry);

/// The range a field's values are mapped from onto [0, 1] before they are encoded as 8-bit
/// grey for optical flow: a float field's (min, max) when it leaves [0, 1], else (0, 1).
std::array<double, 2> greyRange(const volume::Cube& cube, const std::string& field);

/// The constant-density field of a scalar (the paper's future work: rendering solids grown
/// "along fields of constant density"): with s the sweep axis (z, the cube's depth) and rho
/// the scalar `o.field` (a float field; default: the cube's default field), flow(x, y, s) =
/// (vx, vy, 1) with (vx, vy) = -rho_s grad_xy rho / (|grad_xy rho|^2 + (eps * range)^2), the
/// normal flow of rho's level sets in the plane: to first order rho(p + v ds) = rho(p). The
/// derivatives are central differences in index space (one-sided at the cube's faces); a
/// voxel whose stencil holds a non-finite value gets (0, 0, 1). computeFlow calls it for
/// FlowMethod::IsoDensity. Throws ValueError naming the field and listing the cube's fields
/// when it is absent, and naming it when it is not a float field or eps is outside [0, 1e6].
void computeIsoDensityFlow(volume::Cube& cube, const FlowOptions& o, const ProgressFn& = {});

/// The confidence computeFlow multiplies the flow from frame t to t + 1 by (t + 1 < depth):
/// width*height values in [0, 1], row 0 at the top; all 1 for FlowConfidence::None.
std::vector<float> flowConfidence(const volume::Cube& cube, int t, const FlowOptions& = {});

/// The noise of frame t's 8-bit luma in levels (standard deviation), as computeFlow estimates
/// it: Immerkaer's Laplacian estimate on the flattest tenth of the frame's 16x16 windows, at
/// least kMinNoiseLevel. Spatial: codec flicker on frames without grain reads as low.
double frameNoiseLevel(const volume::Cube& cube, int t, const std::string& field = "");

/// Frame t of `field` (default: the cube's default field) as computeFlow hands it to the
/// method: width*height 8-bit codes, row 0 at the top, each the nearest sRGB code of the luma
/// 0.2126 r + 0.7152 g + 0.0722 b (a float field: its value mapped from greyRange onto [0, 1];
/// NaN and values from 1 up give 255, values up to 0 give 0). The same codes with or without
/// AVX2 (CUBIST_SIMD=scalar asks for the scalar version).
std::vector<std::uint8_t> flowGrey(const volume::Cube& cube, int t, const std::string& field = "");

} // namespace cubist::analysis
