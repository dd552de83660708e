#pragma once
// Axis-aligned bounding box. An empty box has min > max; unbounded sides (a plane's half-space) are +-infinity.
#include <Eigen/Core>
#include <limits>

namespace eti::geometry {
struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());

  static Aabb empty() { return {}; }
  static Aabb everything() {
    const double inf = std::numeric_limits<double>::infinity();
    return {Eigen::Vector3d::Constant(-inf), Eigen::Vector3d::Constant(inf)};
  }
  bool is_empty() const { return (min.array() > max.array()).any(); }
  void expand(const Eigen::Vector3d& point) {
    min = min.cwiseMin(point);
    max = max.cwiseMax(point);
  }
  void expand(const Aabb& other) {
    min = min.cwiseMin(other.min);
    max = max.cwiseMax(other.max);
  }
  /// Grows every side by `margin_m` (>= 0).
  Aabb inflated(double margin_m) const {
    return {min - Eigen::Vector3d::Constant(margin_m), max + Eigen::Vector3d::Constant(margin_m)};
  }
  bool overlaps(const Aabb& other) const {
    return (min.array() <= other.max.array()).all() && (other.min.array() <= max.array()).all();
  }
  bool contains(const Eigen::Vector3d& point) const {
    return (min.array() <= point.array()).all() && (point.array() <= max.array()).all();
  }
  Eigen::Vector3d center() const { return 0.5 * (min + max); }
  Eigen::Vector3d extent() const { return max - min; }
  /// Squared distance from `point` to the box (0 inside).
  double squared_distance(const Eigen::Vector3d& point) const {
    const Eigen::Vector3d outside = (min - point).cwiseMax(point - max).cwiseMax(0.0);
    return outside.squaredNorm();
  }
};
}  // namespace eti::geometry
