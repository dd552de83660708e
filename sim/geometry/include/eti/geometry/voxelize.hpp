#pragma once
// Particles filling a closed triangle mesh on a regular lattice (seed 5.4.1: a particle at each occupied voxel).
#include <Eigen/Core>
#include <vector>

#include "eti/geometry/triangle_mesh.hpp"

namespace eti::geometry {
struct VoxelizeOptions {
  double spacing_m = 0.0;        // lattice spacing = particle spacing (> 0)
  double surface_inset_m = 0.0;  // keep only lattice points at least this deep inside (>= 0; e.g. a particle radius)
};

/// Lattice points (voxel centres) inside the mesh, x fastest then y then z. The lattice is centred on the mesh's
/// bounding box, so a symmetric solid gives a symmetric particle set. The inside test is the pseudo-normal sign of
/// the closest surface point (exact for closed meshes; for an open mesh the generalized winding number is used).
/// Throws eti::Error for bad options or more than 50 million lattice points.
std::vector<Eigen::Vector3d> voxelize_interior(const TriangleMesh& mesh, const VoxelizeOptions& options);
}  // namespace eti::geometry
