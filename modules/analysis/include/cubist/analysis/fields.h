#pragma once
// Importance and stroke orientation of a video cube (Klein et al. 2002, section 3.2,
// @cite klein2002): computed frame by frame with a sliding temporal window, so memory holds a
// few frames, not the video.
#include <cubist/core/progress.h>
#include <cubist/volume/cube.h>

#include <cstddef>
#include <memory>
#include <string>

namespace cubist::analysis {

inline constexpr const char* kImportanceField = "importance";   ///< Float >= 0
inline constexpr const char* kOrientationField = "orientation"; ///< Float, radians
inline constexpr const char* kCoherenceField = "coherence";     ///< Float in [0, 1]

/// Leaves of field grids no longer needed, kept for the next computation that is given the
/// stock: it takes its grids' leaves from here before it allocates any, and every voxel and
/// mask bit of a leaf taken is written again, so the grids are the same bits. Their memory is
/// faulted in already: a streamed analysis that recycles each window's grids into the next
/// window's computation takes no fresh memory for them after the first window. Not
/// thread-safe: one computation at a time.
class FieldLeafStock {
public:
    FieldLeafStock();
    ~FieldLeafStock();
    FieldLeafStock(const FieldLeafStock&) = delete;
    FieldLeafStock& operator=(const FieldLeafStock&) = delete;
    /// Takes the leaves of `cube`'s float grids named importance, orientation and coherence,
    /// where nothing else holds them (the cube's grid list and the grid are its own, not shared
    /// with a copy of the cube or another cube); `cube` is left empty either way.
    void recycle(volume::Cube&& cube);
    /// Leaves held.
    std::size_t size() const;

    struct Impl;
    Impl* impl() { return mImpl.get(); } ///< for the computations (opaque outside fields.cpp)

private:
    std::unique_ptr<Impl> mImpl;
};

/// Scales in voxels (x, y) and frames (t). Defaults suit 320x240 to 640x480 video.
struct FieldOptions {
    double derivativeSigma = 1.0; ///< Gaussian pre-smoothing of colour before derivatives (0: none)
    double spatialSigma = 2.0;    ///< Gaussian integration scale in x and y (0: none)
    double temporalSigma = 1.0;   ///< Gaussian integration scale in t, frames (0: none)
    std::string field;            ///< colour field (default: the cube's default field)
};

/// Importance I(x, y, t) = G_{s,t} * |grad_{x,y,t} C_d|: the Gaussian-weighted local mean
/// (spatial sigma s, temporal sigma t) of the magnitude of the spatio-temporal gradient of
/// the colour C_d (linear RGB pre-smoothed in x, y by the derivative sigma; central
/// differences, one-sided at the cube's faces; summed over channels in quadrature).
/// Units: linear-light colour per voxel. 0 exactly on constant video; never NaN. Computed in
/// double, so it scales with the field from 1e-30 to 1e30 (a gradient beyond FLT_MAX, only
/// for fields near it, is stored as FLT_MAX).
/// Adds the grid "importance" to `cube`. Parallel (TBB/OpenCV) and deterministic.
/// `stock`: leaves to take first (FieldLeafStock); none by default.
void computeImportance(volume::Cube& cube, const FieldOptions& = {}, const ProgressFn& = {},
                       FieldLeafStock* stock = nullptr);

/// Dominant stroke orientation from the colour structure tensor J = G_{s,t} * sum_c
/// grad C_c grad C_c^T (spatial gradients of the pre-smoothed frames, integrated over
/// space and time). "orientation" is the angle of the direction along edges (perpendicular
/// to the dominant gradient), in radians in (-pi/2, pi/2], measured from +x towards +y
/// (image rows run down). "coherence" = (l1 - l2) / (l1 + l2) of J's eigenvalues, in [0, 1];
/// where the image is flat (trace of J below 1e-10 m^2, m the field's peak |value| from its
/// recorded range, so that the result does not depend on the field's units), coherence is 0
/// and orientation 0: the grids say "undefined" that way, never NaN.
void computeOrientation(volume::Cube& cube, const FieldOptions& = {}, const ProgressFn& = {},
                        FieldLeafStock* stock = nullptr);

/// Both of the above in one sweep, sharing the smoothed frames and their gradients.
void computeImportanceAndOrientation(volume::Cube& cube, const FieldOptions& = {}, const ProgressFn& = {},
                                     FieldLeafStock* stock = nullptr);

} // namespace cubist::analysis
