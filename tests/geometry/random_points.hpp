#pragma once
// Deterministic random points, rotations and poses for the geometry tests.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <random>

#include "eti/geometry/pose.hpp"

namespace eti::geometry::testing {
class Random {
 public:
  explicit Random(std::uint64_t seed) : generator_(seed) {}
  double uniform(double low, double high) {
    return low + (high - low) * (static_cast<double>(generator_() >> 11) * 0x1.0p-53);
  }
  Eigen::Vector3d in_box(const Eigen::Vector3d& low, const Eigen::Vector3d& high) {
    return {uniform(low.x(), high.x()), uniform(low.y(), high.y()), uniform(low.z(), high.z())};
  }
  Eigen::Vector3d in_cube(double half) {
    return in_box(Eigen::Vector3d::Constant(-half), Eigen::Vector3d::Constant(half));
  }
  Eigen::Vector3d unit_vector() {
    while (true) {
      const Eigen::Vector3d v = in_cube(1.0);
      const double n = v.norm();
      if (n > 0.1 && n <= 1.0) return v / n;
    }
  }
  Eigen::Quaterniond rotation() {
    Eigen::Vector4d q;
    do q = Eigen::Vector4d(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    while (q.norm() < 0.1 || q.norm() > 1.0);
    q.normalize();
    return Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  }
  Pose pose(double translation_range) { return Pose{in_cube(translation_range), rotation()}; }

 private:
  std::mt19937_64 generator_;
};
}  // namespace eti::geometry::testing
