#pragma once
// Meshes drawn from a simulator State: the ETT as a tube along its particles and the saliva particles as small
// spheres. Each keeps its topology from frame to frame (so a renderer mesh is uploaded once and updated).
#include <Eigen/Core>
#include <cstddef>
#include <span>
#include <vector>

#include "eti/airway/scene.hpp"
#include "eti/geometry/triangle_mesh.hpp"
#include "eti/sim/state.hpp"

namespace eti::render {

/// Centres of the ETT's particle rings (three particles a ring, connector first); empty when the scene has no ETT.
std::vector<Eigen::Vector3d> ett_centreline(const airway::AirwayScene& scene, const sim::State& state);

/// A closed tube of the ETT's outer radius along its centreline (`segments` around). Throws eti::Error when the
/// scene has no ETT or the centreline folds (a segment of zero length or a turn over 120 degrees).
geometry::MeshData ett_tube_mesh(const airway::AirwayScene& scene, const sim::State& state, int segments = 12);

/// One icosahedron of `radius_m` per saliva particle slot, in slot order (20 triangles each). Inactive slots sit
/// on the first active particle (hidden inside its sphere); `active_count` says how many are active (0: draw
/// nothing).
geometry::MeshData saliva_spheres_mesh(const airway::AirwayScene& scene, const sim::State& state, double radius_m,
                                       std::size_t& active_count);
}  // namespace eti::render
