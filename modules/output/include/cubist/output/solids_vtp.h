#pragma once
// Rendering solids as VTK PolyData (.vtp) for ParaView: each worm as a polyline through
// (x(t), y(t), t) sampled every frame of its interval, in the cube's index space, with its
// other tracks as point data and its id as cell data.
#include <cubist/solids/solid.h>

#include <string>
#include <vector>

namespace cubist::output {

/// Writes atomically; throws IoError naming the path. Solids other than worms are skipped
/// (shard and kd-tree surfaces come with issue 4's remaining kinds).
void writeSolidsVtp(const std::vector<solids::Solid>&, const std::string& path);

} // namespace cubist::output
