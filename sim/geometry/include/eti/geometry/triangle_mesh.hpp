#pragma once
// An immutable triangle mesh with a bounding-volume hierarchy for closest-point, signed-distance, inside and ray
// queries. Shared between shapes through std::shared_ptr<const TriangleMesh>; all queries are const and thread-safe.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#include "eti/geometry/aabb.hpp"

namespace eti::geometry {
/// Plain mesh data: what builders produce and what TriangleMesh is built from. Triangles are counter-clockwise
/// seen from outside (outward normals by the right-hand rule). `triangle_labels` is empty or one label per triangle
/// (e.g. which anatomical part a triangle belongs to, so a ray can name what it hits).
struct MeshData {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<std::int32_t> triangle_labels;
};

/// Which feature of the triangle the closest point lies on (decides the pseudo-normal used for the sign).
enum class TriangleFeature : std::uint8_t { face, edge01, edge12, edge20, vertex0, vertex1, vertex2 };

struct MeshClosestPoint {
  std::int32_t triangle = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double squared_distance_m2 = 0.0;
  TriangleFeature feature = TriangleFeature::face;
};

struct MeshRayHit {
  double t_m = 0.0;  // distance along the unit direction
  std::int32_t triangle = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d face_normal = Eigen::Vector3d::Zero();  // unit, outward by the triangle's winding
};

class TriangleMesh {
 public:
  /// Validates (indices in range, finite coordinates, labels count, at least one non-degenerate triangle) and builds
  /// the BVH and pseudo-normals. Throws eti::Error on bad input.
  explicit TriangleMesh(MeshData data);
  static std::shared_ptr<const TriangleMesh> build(MeshData data) {
    return std::make_shared<const TriangleMesh>(std::move(data));
  }

  const std::vector<Eigen::Vector3d>& vertices() const { return data_.vertices; }
  const std::vector<Eigen::Vector3i>& triangles() const { return data_.triangles; }
  const MeshData& data() const { return data_; }
  std::size_t triangle_count() const { return data_.triangles.size(); }
  /// Label of a triangle, or -1 when the mesh has no labels.
  std::int32_t label(std::int32_t triangle) const {
    return data_.triangle_labels.empty() ? -1 : data_.triangle_labels[static_cast<std::size_t>(triangle)];
  }
  const Eigen::Vector3d& face_normal(std::int32_t triangle) const {
    return face_normals_[static_cast<std::size_t>(triangle)];
  }
  /// True when every edge is shared by exactly two triangles with opposite orientation (a closed, consistently
  /// oriented 2-manifold surface). Only then is the signed distance defined.
  bool is_closed() const { return closed_; }
  const Aabb& bounds() const { return bounds_; }
  std::size_t bvh_node_count() const { return nodes_.size(); }

  /// Closest point on the surface within `max_distance_m` (nullopt when none is that close). BVH-accelerated.
  std::optional<MeshClosestPoint> closest_point(const Eigen::Vector3d& point,
                                                double max_distance_m = std::numeric_limits<double>::infinity()) const;
  /// Same answer by visiting every triangle (reference for tests and benchmarks).
  MeshClosestPoint closest_point_brute_force(const Eigen::Vector3d& point) const;
  /// Outward unit pseudo-normal at a closest point (angle-weighted at vertices, averaged at edges, Baerentzen &
  /// Aanaes 2005): its sign against (point - closest) is a provably robust inside test for closed meshes.
  Eigen::Vector3d pseudo_normal(const MeshClosestPoint& closest) const;
  /// Signed distance (negative inside). Requires is_closed(); throws eti::Error otherwise.
  double signed_distance(const Eigen::Vector3d& point) const;
  /// Generalized winding number (Jacobson et al. 2013): ~1 inside, ~0 outside, meaningful for open or
  /// imperfect meshes too. O(triangles) per query.
  double winding_number(const Eigen::Vector3d& point) const;
  /// Inside test: pseudo-normal sign when closed, winding number >= 0.5 otherwise.
  bool contains(const Eigen::Vector3d& point) const;
  /// Fast inside test: each of up to three rays (fixed, generic directions) classifies the point by whether the
  /// first surface it meets is left (facing along the ray) or entered; the majority wins. Cheap (pruned BVH ray
  /// casts) and right except when rays graze edges; used to skip the unbounded closest-point search for points that
  /// are far outside. contains() is the robust test.
  bool contains_by_rays(const Eigen::Vector3d& point) const;
  /// First intersection with t in [0, max_t_m] along the unit `direction` (both faces count).
  std::optional<MeshRayHit> ray_cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& unit_direction,
                                     double max_t_m) const;

 private:
  struct BvhNode {
    Aabb box;
    std::int32_t first = 0;  // leaf: first index into triangle_order_; inner: index of the left child
    std::int32_t count = 0;  // leaf: number of triangles (> 0); inner: 0 (right child = left + 1 is not assumed)
    std::int32_t right = -1;
  };
  std::int32_t build_node(std::int32_t first, std::int32_t count, std::vector<Eigen::Vector3d>& centroids);
  MeshClosestPoint closest_on_triangle(std::int32_t triangle, const Eigen::Vector3d& point) const;

  MeshData data_;
  std::vector<Eigen::Vector3d> face_normals_;
  std::vector<Eigen::Vector3d> vertex_pseudo_normals_;
  std::vector<std::array<Eigen::Vector3d, 3>> edge_pseudo_normals_;  // per triangle, edges 01, 12, 20
  std::vector<std::int32_t> triangle_order_;
  std::vector<BvhNode> nodes_;
  Aabb bounds_;
  bool closed_ = false;
};
}  // namespace eti::geometry
