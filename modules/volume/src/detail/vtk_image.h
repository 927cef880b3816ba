#pragma once
// Internal: VTK images into cubes, shared by the VTK image readers (io_vtk.cpp) and the
// readers that resample grids onto an image (io_grids.cpp). Only .cpp files that use VTK
// include it.
#include "loaders.h"

#include <string>
#include <vector>

class vtkImageData;

namespace cubist::volume::detail {

/// The point arrays of `img` with 1 or 3 components as the cube's fields (LoadOptions::fields
/// selects them; the arrays in `always` are kept whatever it says, those in `skip` never),
/// z slices by LoadOptions::frames, the image's spacing and origin as the cube's. Throws
/// naming `path` for an array of another length than the points, a field asked for and
/// absent, no array to load, or a spacing that is not positive.
Cube imageToCube(vtkImageData* img, const std::string& path, const LoadOptions& opts,
                 const std::vector<std::string>& always = {}, const std::vector<std::string>& skip = {});

} // namespace cubist::volume::detail
