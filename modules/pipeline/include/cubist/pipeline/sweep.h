#pragma once
// The sweep axis of a scientific volume (issue 14, item 1): any axis of a volume can play the
// role of a video's t, by turning the cube so that the axis becomes its depth. Growth, the
// constant-density field and the styles then sweep along it like along time.
#include <cubist/volume/cube.h>

#include <string>

namespace cubist::pipeline {

enum class SweepAxis { X, Y, Z };
/// "x" | "y" | "z"; throws ValueError naming `what` (e.g. "--sweep").
SweepAxis parseSweepAxis(const std::string& text, const std::string& what = "sweep axis");
const char* toString(SweepAxis);

/// The cube turned so that `axis` is its depth, by a cyclic permutation of the index axes (so
/// that a right-handed frame stays right-handed): sweep x gives index (i', j', k') = (j, k, i)
/// of the source's (i, j, k), sweep y (k, i, j), sweep z the cube itself. Every float and
/// vec3 field is permuted (vec3 components stay the source's: a velocity's x is still the
/// dataset's x), as are width/height/depth, spacing and origin, so that voxel (i', j', k')
/// keeps the world spacing of the source axis it came from; CubeInfo::axes records the
/// permutation (composed with the source's), so CubeInfo::toWorld gives the dataset's world
/// position of any index-space point, and the .vti (a direction matrix) and .vtp outputs land
/// on the original dataset. Voxels are read densely: checks the
/// memory budget. Throws ValueError for a video (its t is time already).
volume::Cube sweepCube(const volume::Cube& cube, SweepAxis axis);

} // namespace cubist::pipeline
