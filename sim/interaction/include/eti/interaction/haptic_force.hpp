#pragma once
// Haptic force (seed 3.8, 5.6). Rigid contacts: the virtual-coupling spring between the proxy and the haptic
// interface point, eq. 3.1, in the device workspace. Soft tissue: per tissue type in contact, its stiffness mu times
// the mean displacement (rest - current) of its contacting particles, eq. 3.2, then averaged over the tissue types.
// A tissue the particles do not carry (the upper gums, a rigid-layer surface) joins that average with the force its
// own measurement gives (the gum-force probe's, from the same stiffness).
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "eti/sim/state.hpp"

namespace eti::interaction {
struct RigidForceGains {
  double stiffness_N_per_m = 300.0;  // k_s
  double damping_N_s_per_m = 1.0;    // k_d
};

/// Eq. 3.1, the virtual coupling as a passive spring-damper. With e = p_proxy - p_HIP, the force on the device (the
/// one rendered to the user, and the one this returns) is f = k_s e + k_d de/dt; the proxy feels -f. The coupling's
/// energy V = k_s |e|^2 / 2 changes at dV/dt = P - k_d |de/dt|^2, where P = f . (v_proxy - v_HIP) is the power the
/// proxy and the device deliver to it, so the damper only removes energy. The seed prints the damper as -k_d de/dt,
/// which gives dV/dt = P + k_d |de/dt|^2: energy fed in whenever e changes, e.g. while the HIP moves and the proxy is
/// held against a wall. The rigid layer pulls its proxy toward the kinematic instrument with the same signs
/// (CouplingGains). All in the device workspace.
Eigen::Vector3d rigid_force_N(const RigidForceGains& gains, const Eigen::Vector3d& proxy_position_m,
                              const Eigen::Vector3d& hip_position_m, const Eigen::Vector3d& proxy_velocity_m_per_s,
                              const Eigen::Vector3d& hip_velocity_m_per_s);

/// Eq. 3.2 over the particles touching the instrument. Particles carry a tissue type (-1: not a tissue, e.g. the ETT
/// or saliva); rest positions are backed up at initialization and after every head / jaw / table adjustment.
class SoftTissueForce {
 public:
  /// `particle_tissue[i]` is particle i's tissue type (index into `stiffness_N_per_m`) or -1; `instrument_shapes` are
  /// the collision shapes of the instrument whose contacts count. Throws eti::Error on an unknown tissue index or a
  /// negative / non-finite stiffness.
  SoftTissueForce(std::vector<std::int32_t> particle_tissue, std::vector<double> stiffness_N_per_m,
                  std::vector<std::int32_t> instrument_shapes);

  /// Backs up the rest positions (size must match the particle count).
  void reset_rest_positions(std::span<const Eigen::Vector3d> positions_m);
  const std::vector<Eigen::Vector3d>& rest_positions() const { return rest_positions_m_; }

  /// The force on the instrument (world frame). Each particle counts once per tissue even when it touches several
  /// instrument shapes. `other_tissue_forces_N` are the forces of further tissue types in contact, measured
  /// elsewhere (the gums'); each is one more term of the average. Zero without contacts. Not for concurrent calls on
  /// one object (it reuses scratch stamps).
  Eigen::Vector3d force_N(std::span<const eti::sim::Contact> contacts, std::span<const Eigen::Vector3d> positions_m,
                          std::span<const Eigen::Vector3d> other_tissue_forces_N = {}) const;

 private:
  std::vector<std::int32_t> particle_tissue_;
  std::vector<double> stiffness_N_per_m_;
  std::vector<std::int32_t> instrument_shapes_;
  std::vector<Eigen::Vector3d> rest_positions_m_;
  mutable std::vector<std::uint32_t> seen_stamp_;  // per particle: last evaluation that counted it (dedupe)
  mutable std::uint32_t evaluation_ = 0;
};
}  // namespace eti::interaction
