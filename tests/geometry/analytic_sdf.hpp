#pragma once
// Analytic signed distance functions the geometry tests compare against.
#include <Eigen/Core>
#include <algorithm>

namespace eti::geometry::testing {
/// Exact signed distance to an axis-aligned box centred at the origin (negative inside).
inline double box_sdf(const Eigen::Vector3d& p, const Eigen::Vector3d& half) {
  const Eigen::Vector3d q = p.cwiseAbs() - half;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}
}  // namespace eti::geometry::testing
