#pragma once
// Kd-tree rendering solids (Klein et al. 2002, section 3.2, @cite klein2002): alternating
// vertical and horizontal swept surfaces whose position at each time t splits the importance
// of a slab [t - s, t + s] (s = 0.25 s in the paper) equally between their sides, found by
// bisection on the summed-area table. The cut positions are smooth B-spline tracks; a cell's
// rectangle at t follows from its ancestors' tracks, so the cells of one depth tile every
// frame exactly.
#include <cubist/core/progress.h>
#include <cubist/solids/solid.h>
#include <cubist/volume/cube.h>

#include <vector>

namespace cubist::analysis {
class SummedAreaTable;
}

namespace cubist::solids {

struct KdTreeOptions {
    int depth = 6;              ///< levels below the frame (the paper: 6)
    double slabHalfWidth = -1;  ///< frames either side of t; < 0: a quarter second at the cube's fps
    double balance = 0.1;       ///< a cut stays within [balance, 1 - balance] of its cell's side,
                                ///< so that aspect ratios stay even where importance is lopsided
    double spacing = 4;         ///< control points of the cut tracks every `spacing` frames
};

/// Cells of every depth 1..depth as KdCell solids over the whole cube: id (1 << d) | path
/// (path bits: 0 left/top, 1 right/bottom, root first), tracks "x0", "y0", "x1", "y1" (the
/// rectangle in voxel units, [x0, x1) x [y0, y1)), "cut" for inner cells, and, when `colour`
/// is given, "r", "g", "b": the cell's mean linear colour per frame. Throws ValueError for a
/// depth outside 1..16 or a balance outside [0, 0.5).
std::vector<Solid> buildKdTree(const analysis::SummedAreaTable& importance, const volume::Cube* colour,
                               double fps, const KdTreeOptions& = {}, const ProgressFn& = {});

} // namespace cubist::solids
