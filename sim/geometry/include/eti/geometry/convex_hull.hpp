#pragma once
// A convex polytope built from a point cloud: its vertices, outward triangles and (deduplicated) face planes.
#include <Eigen/Core>
#include <memory>
#include <span>
#include <vector>

#include "eti/geometry/triangle_mesh.hpp"

namespace eti::geometry {
struct FacePlane {
  Eigen::Vector3d normal;  // outward unit normal
  double offset_m;         // normal . x == offset_m on the face; < offset_m inside
};

class ConvexHull {
 public:
  /// Quickhull-style incremental hull of `points` (>= 4 points not all coplanar). Points within `tolerance_m` of the
  /// hull (default: 1e-9 of the cloud's size) are treated as on it. Throws eti::Error for degenerate input.
  static std::shared_ptr<const ConvexHull> build(std::span<const Eigen::Vector3d> points, double tolerance_m = -1.0);

  const std::vector<Eigen::Vector3d>& vertices() const { return vertices_; }
  /// Outward (counter-clockwise from outside) triangles over vertices(); coplanar triangles share a plane.
  const std::vector<Eigen::Vector3i>& triangles() const { return triangles_; }
  const std::vector<FacePlane>& planes() const { return planes_; }
  /// Signed distance of a local point to the largest-violation plane: exact inside, a lower bound outside.
  double plane_distance(const Eigen::Vector3d& point, std::size_t* plane_index = nullptr) const;

  /// The hull's surface as a closed triangle mesh (BVH closest points for outside queries, ray casts).
  const TriangleMesh& surface() const { return *surface_; }

  /// Used by build(); `triangles` must form a closed outward surface over `vertices`.
  ConvexHull(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles,
             std::vector<FacePlane> planes);

 private:
  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Eigen::Vector3i> triangles_;
  std::vector<FacePlane> planes_;
  std::shared_ptr<const TriangleMesh> surface_;
};
}  // namespace eti::geometry
