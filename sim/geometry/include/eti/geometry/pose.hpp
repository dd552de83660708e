#pragma once
// A rigid transform (rotation then translation) from a shape's local frame to the world frame.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace eti::geometry {
struct Pose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // kept unit by whoever sets it

  static Pose identity() { return {}; }

  /// local -> world for a point.
  Eigen::Vector3d apply(const Eigen::Vector3d& local_point) const { return orientation * local_point + position; }
  /// world -> local for a point.
  Eigen::Vector3d inverse_apply(const Eigen::Vector3d& world_point) const {
    return orientation.conjugate() * (world_point - position);
  }
  /// local -> world for a direction (no translation).
  Eigen::Vector3d rotate(const Eigen::Vector3d& local_vector) const { return orientation * local_vector; }
  /// world -> local for a direction.
  Eigen::Vector3d inverse_rotate(const Eigen::Vector3d& world_vector) const {
    return orientation.conjugate() * world_vector;
  }
  /// The pose that undoes this one.
  Pose inverse() const {
    const Eigen::Quaterniond inverse_rotation = orientation.conjugate();
    return {inverse_rotation * (-position), inverse_rotation};
  }
  /// Composition: (this * inner).apply(x) == this->apply(inner.apply(x)).
  Pose operator*(const Pose& inner) const {
    return {orientation * inner.position + position, orientation * inner.orientation};
  }
};
}  // namespace eti::geometry
