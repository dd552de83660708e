#pragma once
// Implicit solids (signed distance, negative inside) the procedural anatomy is made of, and marching tetrahedra to
// turn one into a closed, outward triangle mesh.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "eti/geometry/aabb.hpp"
#include "eti/geometry/triangle_mesh.hpp"

namespace eti::airway::implicit {
using Field = std::function<double(const Eigen::Vector3d&)>;

/// Distance from `point` to the polyline minus `radius_m` (a tube swept by a sphere, with round ends).
double swept_sphere(const std::vector<Eigen::Vector3d>& polyline_m, double radius_m, const Eigen::Vector3d& point);
/// Approximate signed distance of an ellipsoid (exact on the surface, first order nearby) in a local frame given by
/// centre and orthonormal axes (columns).
double ellipsoid(const Eigen::Vector3d& center_m, const Eigen::Matrix3d& axes, const Eigen::Vector3d& semi_axes_m,
                 const Eigen::Vector3d& point);
/// Half-space { n . (x - p) <= 0 } as a signed distance (n unit).
inline double half_space(const Eigen::Vector3d& on_plane_m, const Eigen::Vector3d& outward_normal,
                         const Eigen::Vector3d& point) {
  return outward_normal.dot(point - on_plane_m);
}
inline double unite(double a, double b) { return a < b ? a : b; }
inline double intersect(double a, double b) { return a > b ? a : b; }
inline double subtract(double a, double b) { return a > -b ? a : -b; }

/// Closed outward mesh of { field < 0 } within `bounds` (padded by two cells so the surface closes), every triangle
/// labelled `label`. Throws eti::Error when the field has no interior in the bounds.
eti::geometry::MeshData marching_tetrahedra(const Field& field, const eti::geometry::Aabb& bounds, double cell_m,
                                            std::int32_t label);
}  // namespace eti::airway::implicit
