#pragma once
// Procedural closed, outward-oriented triangle meshes (for scenes and tests), and small mesh utilities.
#include <Eigen/Core>
#include <span>

#include "eti/geometry/pose.hpp"
#include "eti/geometry/triangle_mesh.hpp"

namespace eti::geometry {
/// Box centred at the origin; each face split into `cells_per_edge` x `cells_per_edge` quads (>= 1).
MeshData make_box_mesh(const Eigen::Vector3d& half_extents_m, int cells_per_edge = 1);
/// Icosahedron subdivided `subdivisions` times (20 * 4^s triangles), vertices on the sphere.
MeshData make_icosphere(double radius_m, int subdivisions);
/// Latitude/longitude sphere: `segments` >= 3 around, `rings` >= 2 from pole to pole (poles on the y axis).
MeshData make_uv_sphere(double radius_m, int segments, int rings);
/// Capsule with its axis on local x (like geometry::Capsule): `segments` >= 3 around, `cap_rings` >= 1 per cap.
MeshData make_capsule_mesh(double radius_m, double half_length_m, int segments, int cap_rings);
/// Capped cylinder with its axis on local x from -half_length to +half_length.
MeshData make_cylinder_mesh(double radius_m, double half_length_m, int segments);
/// Capped tube of constant radius along a polyline (>= 2 points, no zero-length segments), with rotation-minimizing
/// frames and mitred joints (the ETT, the airway). Sharp turns (> ~120 degrees) or a radius larger than the local
/// radius of curvature self-intersect; that is the caller's to avoid.
MeshData make_tube_mesh(std::span<const Eigen::Vector3d> polyline_m, double radius_m, int segments);

/// Applies `pose` to every vertex.
void transform_mesh(MeshData& mesh, const Pose& pose);
/// Appends `other` to `mesh` (indices shifted; labels kept when both or neither are labelled, else -1 filled).
void append_mesh(MeshData& mesh, const MeshData& other);
/// Flips every triangle (inward <-> outward).
void flip_orientation(MeshData& mesh);
/// Per-vertex area-weighted unit normals.
std::vector<Eigen::Vector3d> vertex_normals(const MeshData& mesh);
}  // namespace eti::geometry
