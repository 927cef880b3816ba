#pragma once
// Rendering solids as VTK PolyData (.vtp) for ParaView: each worm as a polyline through
// (x(t), y(t), t) sampled every frame of its interval, in the cube's index space, with its
// other tracks as point data and its id as cell data. Points are in the cube's index space, or,
// given the cube's CubeInfo, in the dataset's world (CubeInfo::toWorld: spacing, origin and
// the axes of a turned cube), so that they land on the dataset in ParaView.
#include <cubist/solids/shards.h>
#include <cubist/volume/cube.h>
#include <cubist/solids/solid.h>

#include <string>
#include <vector>

namespace cubist::output {

/// Writes atomically; throws IoError naming the path. Worms become polylines; kd-tree cells
/// with a "cut" track become the swept surface of their cut (a ribbon of quads through the
/// segment across the cell at every frame); shards are drawn by writeCuttingSurfacesVtp.
void writeSolidsVtp(const std::vector<solids::Solid>&, const std::string& path, const volume::CubeInfo* world = nullptr);

/// The swept surfaces of key-framed cutting lines over frames 0..D-1 of a W x H frame: each
/// line clipped to the frame at every frame, joined into a ribbon of quads, cell data "line".
void writeCuttingSurfacesVtp(const std::vector<solids::CuttingSurface>&, int W, int H, int D, const std::string& path,
                             const volume::CubeInfo* world = nullptr);

} // namespace cubist::output
