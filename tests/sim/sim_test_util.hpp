#pragma once
// Small helpers shared by the sim tests.
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <vector>

#include "eti/sim/builder.hpp"
#include "eti/sim/step.hpp"

namespace eti::sim::testing {
/// Runs `frames` steps and fails the test (via the returned status) on the first solver failure.
inline SolverStatus run(const Model& model, State& state, int frames, const ExecutionOptions& options = {}) {
  for (int f = 0; f < frames; ++f)
    if (step(model, state, {}, options) != SolverStatus::ok) return state.status;
  return state.status;
}

/// Best rigid fit (Kabsch) of rest -> current over `members`; returns the largest |x - (R x0 + c)|.
inline double rigid_fit_error(const std::vector<Eigen::Vector3d>& rest, const std::vector<Eigen::Vector3d>& current,
                              const std::vector<std::int32_t>& members) {
  Eigen::Vector3d rest_centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto i : members) {
    rest_centre += rest[static_cast<std::size_t>(i)];
    centre += current[static_cast<std::size_t>(i)];
  }
  rest_centre /= static_cast<double>(members.size());
  centre /= static_cast<double>(members.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto i : members)
    covariance +=
        (current[static_cast<std::size_t>(i)] - centre) * (rest[static_cast<std::size_t>(i)] - rest_centre).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();
  correction(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d rotation = svd.matrixU() * correction * svd.matrixV().transpose();
  double worst = 0.0;
  for (const auto i : members)
    worst = std::max(worst, (current[static_cast<std::size_t>(i)] -
                             (rotation * (rest[static_cast<std::size_t>(i)] - rest_centre) + centre))
                                .norm());
  return worst;
}

/// Particles on an nx x ny x nz lattice; returns their indices.
inline std::vector<std::int32_t> add_block(ModelBuilder& builder, const Eigen::Vector3d& origin, int nx, int ny, int nz,
                                           double spacing, double mass, const Phase& phase = {},
                                           const Eigen::Vector3d& velocity = Eigen::Vector3d::Zero()) {
  std::vector<std::int32_t> ids;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        ids.push_back(builder.add_particle(origin + spacing * Eigen::Vector3d(i, j, k), mass, phase, velocity));
  return ids;
}
}  // namespace eti::sim::testing
