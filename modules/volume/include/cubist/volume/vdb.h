#pragma once
// The OpenVDB face of a Cube, for modules that work on grids directly. Heavy: include it only
// in .cpp files.
#include <cubist/volume/cube.h>

#include <openvdb/openvdb.h>

namespace cubist::volume {

struct CubeGrids {
    std::vector<openvdb::GridBase::Ptr> grids;
};

/// Calls openvdb::initialize() once; thread-safe.
void initOpenVdb();

/// The grid called `name`; throws ValueError listing the fields present when absent.
openvdb::GridBase::Ptr findGrid(const Cube&, const std::string& name);
openvdb::FloatGrid::Ptr floatGrid(const Cube&, const std::string& name);
openvdb::Vec3fGrid::Ptr vec3Grid(const Cube&, const std::string& name);
/// Adds `grid` (named) or replaces the grid of the same name.
void setGrid(Cube&, openvdb::GridBase::Ptr grid);

/// The index-to-world transform a cube's grids carry (spacing and origin).
openvdb::math::Transform::Ptr cubeTransform(const CubeInfo&);

/// Writes CubeInfo as grid metadata ("cubist_*" keys) and reads it back.
void writeInfoMetadata(const CubeInfo&, openvdb::MetaMap&);
CubeInfo readInfoMetadata(const openvdb::MetaMap&, const std::string& path);

} // namespace cubist::volume
