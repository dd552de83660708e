#pragma once
// Queries of a posed shape in world coordinates: closest surface point with signed distance, world bounding box,
// and ray casts.
#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include "eti/geometry/aabb.hpp"
#include "eti/geometry/pose.hpp"
#include "eti/geometry/shapes.hpp"

namespace eti::geometry {
struct SurfacePoint {
  double signed_distance_m;  // negative inside the solid (open meshes: unsigned, >= 0)
  Eigen::Vector3d point;     // closest surface point, world frame
  Eigen::Vector3d normal;    // outward unit normal at `point`, world frame (points from the surface toward outside)
};

/// The closest surface point of `shape` posed at `pose`, or nullopt when `world_point` is farther outside than
/// `max_distance_m` (signed_distance_m > max_distance_m). Points inside are always answered, however deep.
/// For SDF grids the answer is the grid's: distance = trilinear value, normal = normalized gradient,
/// point = world_point - distance * normal.
std::optional<SurfacePoint> closest_surface(const ShapeGeometry& shape, const Pose& pose,
                                            const Eigen::Vector3d& world_point, double max_distance_m);

/// Axis-aligned world bounds of the posed shape (conservative for rotated boxes/capsules/grids: the box of the
/// transformed local box, exact for spheres; planes are unbounded except along an axis-aligned normal).
Aabb world_aabb(const ShapeGeometry& shape, const Pose& pose);

struct RayHit {
  double t_m;                  // distance from the origin along the unit direction
  Eigen::Vector3d point;       // world frame
  Eigen::Vector3d normal;      // outward unit surface normal at the hit, world frame
  std::int32_t triangle = -1;  // meshes: the triangle hit; -1 otherwise
  std::int32_t label = -1;     // meshes: that triangle's label (-1 if unlabelled); -1 otherwise
};

/// First surface crossing with 0 <= t <= max_t_m from `origin` along `direction` (normalized here; must be
/// non-zero and finite). A ray starting inside a solid reports where it leaves.
std::optional<RayHit> ray_cast(const ShapeGeometry& shape, const Pose& pose, const Eigen::Vector3d& origin,
                               const Eigen::Vector3d& direction, double max_t_m);
}  // namespace eti::geometry
