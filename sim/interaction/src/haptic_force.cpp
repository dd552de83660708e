#include "eti/interaction/haptic_force.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "eti/common/error.hpp"

namespace eti::interaction {
Eigen::Vector3d rigid_force_N(const RigidForceGains& gains, const Eigen::Vector3d& proxy_position_m,
                              const Eigen::Vector3d& hip_position_m, const Eigen::Vector3d& proxy_velocity_m_per_s,
                              const Eigen::Vector3d& hip_velocity_m_per_s) {
  return gains.stiffness_N_per_m * (proxy_position_m - hip_position_m) +
         gains.damping_N_s_per_m * (proxy_velocity_m_per_s - hip_velocity_m_per_s);
}

SoftTissueForce::SoftTissueForce(std::vector<std::int32_t> particle_tissue, std::vector<double> stiffness_N_per_m,
                                 std::vector<std::int32_t> instrument_shapes)
    : particle_tissue_(std::move(particle_tissue)),
      stiffness_N_per_m_(std::move(stiffness_N_per_m)),
      instrument_shapes_(std::move(instrument_shapes)),
      seen_stamp_(particle_tissue_.size(), 0) {
  for (std::size_t t = 0; t < stiffness_N_per_m_.size(); ++t)
    if (!std::isfinite(stiffness_N_per_m_[t]) || stiffness_N_per_m_[t] < 0.0)
      throw eti::Error(fmt::format("soft tissue force: tissue {} has stiffness {}", t, stiffness_N_per_m_[t]));
  for (std::size_t i = 0; i < particle_tissue_.size(); ++i)
    if (particle_tissue_[i] < -1 || particle_tissue_[i] >= static_cast<std::int32_t>(stiffness_N_per_m_.size()))
      throw eti::Error(fmt::format("soft tissue force: particle {} has unknown tissue {}", i, particle_tissue_[i]));
  std::sort(instrument_shapes_.begin(), instrument_shapes_.end());
}

void SoftTissueForce::reset_rest_positions(std::span<const Eigen::Vector3d> positions_m) {
  if (positions_m.size() != particle_tissue_.size())
    throw eti::Error(fmt::format("soft tissue force: {} rest positions for {} particles", positions_m.size(),
                                 particle_tissue_.size()));
  rest_positions_m_.assign(positions_m.begin(), positions_m.end());
}

Eigen::Vector3d SoftTissueForce::force_N(std::span<const eti::sim::Contact> contacts,
                                         std::span<const Eigen::Vector3d> positions_m,
                                         std::span<const Eigen::Vector3d> other_tissue_forces_N) const {
  if (positions_m.size() != particle_tissue_.size() || rest_positions_m_.size() != particle_tissue_.size())
    throw eti::Error("soft tissue force: positions or rest positions do not match the particle count");
  // Small fixed number of tissue types: accumulate per type, then average the per-type forces.
  std::vector<Eigen::Vector3d> displacement_sum(stiffness_N_per_m_.size(), Eigen::Vector3d::Zero());
  std::vector<std::size_t> count(stiffness_N_per_m_.size(), 0);
  if (++evaluation_ == 0) {  // stamp wrapped: clear so old stamps cannot collide
    std::fill(seen_stamp_.begin(), seen_stamp_.end(), 0);
    evaluation_ = 1;
  }
  for (const eti::sim::Contact& contact : contacts) {
    if (contact.particle < 0 || static_cast<std::size_t>(contact.particle) >= particle_tissue_.size()) continue;
    if (!std::binary_search(instrument_shapes_.begin(), instrument_shapes_.end(), contact.shape)) continue;
    const auto particle = static_cast<std::size_t>(contact.particle);
    const std::int32_t tissue = particle_tissue_[particle];
    if (tissue < 0 || seen_stamp_[particle] == evaluation_) continue;
    seen_stamp_[particle] = evaluation_;
    displacement_sum[static_cast<std::size_t>(tissue)] += rest_positions_m_[particle] - positions_m[particle];
    ++count[static_cast<std::size_t>(tissue)];
  }
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  int tissues_in_contact = 0;
  for (std::size_t t = 0; t < count.size(); ++t) {
    if (count[t] == 0) continue;
    total += stiffness_N_per_m_[t] * displacement_sum[t] / static_cast<double>(count[t]);
    ++tissues_in_contact;
  }
  for (const Eigen::Vector3d& force : other_tissue_forces_N) {
    total += force;
    ++tissues_in_contact;
  }
  return tissues_in_contact == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(total / tissues_in_contact);
}
}  // namespace eti::interaction
