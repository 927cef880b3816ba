#pragma once
// Importance of any float field of a cube (issue 14, item 3): the paper's importance (section
// 3.2, @cite klein2002), the Gaussian-weighted local mean of the spatio-temporal gradient
// magnitude, of a scalar instead of the colour, so that a kd-tree balances, say, a density's
// gradient on a volume without colour. Its summed-area table is SummedAreaTable::build on the
// frames returned here.
#include <cubist/analysis/fields.h>
#include <cubist/core/progress.h>
#include <cubist/volume/cube.h>

#include <string>
#include <vector>

namespace cubist::analysis {

/// I(x, y, t) = G_{s,t} * |grad_{x,y,t} rho_d| of the float field `field`: rho pre-smoothed in
/// x and y by FieldOptions::derivativeSigma, central differences (one-sided at the cube's
/// faces), the magnitude blurred in x and y by spatialSigma and in t by temporalSigma (Gaussian
/// weights renormalised at the cube's ends): computeImportance's definition, for one channel
/// (FieldOptions::field is not read). Units: the field's per voxel; 0 exactly on a constant
/// field, and a linear field's |gradient| wherever the blurs do not reach a face. Frames t = 0..D-1, W x H each, row-major.
/// Throws ValueError naming the field for one the cube lacks (listing those it has), a vec3
/// field, or a value that is NaN or infinite; checks the memory budget (three float copies).
std::vector<float> scalarImportance(const volume::Cube&, const std::string& field, const FieldOptions& = {});

/// scalarImportance of `field` stored in the cube as the float grid `grid` (computeImportance's
/// "importance", the pipeline's "importance.FIELD"), with progress over its frames. Throws as
/// scalarImportance does.
void addScalarImportance(volume::Cube&, const std::string& field, const std::string& grid, const FieldOptions& = {},
                         const ProgressFn& = {});

} // namespace cubist::analysis
