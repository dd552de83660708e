#include "eti/trial/trial_state.hpp"

#include <bit>

namespace eti::trial {
namespace {
// Exact bits, so -0.0 differs from 0.0 and a NaN equals itself.
bool same(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }
bool same(float a, float b) { return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b); }
template <typename T>
requires std::is_integral_v<T> || std::is_enum_v<T>
bool same(T a, T b) { return a == b; }
bool same(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return same(a.x(), b.x()) && same(a.y(), b.y()) && same(a.z(), b.z());
}
bool same(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return same(a.w(), b.w()) && same(a.x(), b.x()) && same(a.y(), b.y()) && same(a.z(), b.z());
}
bool same(const sim::Pose& a, const sim::Pose& b) {
  return same(a.position, b.position) && same(a.orientation, b.orientation);
}
bool same(const sim::EmitterCounters& a, const sim::EmitterCounters& b) {
  return a.requested == b.requested && a.emitted == b.emitted && a.dropped == b.dropped && a.removed == b.removed &&
         a.active == b.active;
}
template <typename T, std::size_t N>
bool same(const std::array<T, N>& a, const std::array<T, N>& b) {
  for (std::size_t i = 0; i < N; ++i)
    if (!same(a[i], b[i])) return false;
  return true;
}
template <typename T>
bool same(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!same(a[i], b[i])) return false;
  return true;
}

// The physical part of the engine state (sim/state.hpp): what state_hash() covers and a snapshot holds.
bool same_engine(const sim::State& a, const sim::State& b) {
  return same(a.time_s, b.time_s) && a.frame == b.frame && same(a.positions_m, b.positions_m) &&
         same(a.velocities_m_per_s, b.velocities_m_per_s) && same(a.frame_poses, b.frame_poses) &&
         same(a.cluster_rotations, b.cluster_rotations) && same(a.distance_lambdas, b.distance_lambdas) &&
         same(a.attachment_lambdas, b.attachment_lambdas) && same(a.bending_lambdas, b.bending_lambdas) &&
         same(a.frame_attachment_lambdas, b.frame_attachment_lambdas) && a.rng_state == b.rng_state &&
         a.particle_active == b.particle_active && same(a.emitter_counters, b.emitter_counters) &&
         a.removed_fluid_particles == b.removed_fluid_particles && a.status == b.status && a.failure == b.failure;
}

bool same(const interaction::HandControlsState& a, const interaction::HandControlsState& b) {
  return same(a.controls.head_elevation_rad, b.controls.head_elevation_rad) &&
         same(a.controls.jaw_opening_rad, b.controls.jaw_opening_rad) &&
         same(a.controls.table_angle_rad, b.controls.table_angle_rad) && a.moving == b.moving &&
         a.suction_on == b.suction_on;
}

bool same(const interaction::RigidLayerState& a, const interaction::RigidLayerState& b) {
  const interaction::RigidLayerTrack &s = a.track, &t = b.track;
  return same(a.proxy_transform, b.proxy_transform) &&
         same(a.proxy_linear_velocity_m_per_s, b.proxy_linear_velocity_m_per_s) &&
         same(a.proxy_angular_velocity_rad_per_s, b.proxy_angular_velocity_rad_per_s) &&
         same(s.kinematic_previous, t.kinematic_previous) && same(s.kinematic_current, t.kinematic_current) &&
         same(s.kinematic_target, t.kinematic_target) && same(s.last_non_colliding, t.last_non_colliding) &&
         same(s.kinematic_velocity_m_per_s, t.kinematic_velocity_m_per_s) && s.step_count == t.step_count;
}

bool same(const interaction::SceneInteractionState& a, const interaction::SceneInteractionState& b) {
  return same(a.rigid, b.rigid) && same(a.soft_mesh_frames_at_refit, b.soft_mesh_frames_at_refit) &&
         a.have_previous_tip == b.have_previous_tip && same(a.previous_tip_m, b.previous_tip_m) &&
         same(a.previous_time_s, b.previous_time_s);
}

bool same(const interaction::PhysicsSnapshot& a, const interaction::PhysicsSnapshot& b) {
  return a.frame == b.frame && same(a.time_s, b.time_s) && same(a.proxy_position_m, b.proxy_position_m) &&
         same(a.proxy_velocity_m_per_s, b.proxy_velocity_m_per_s) && same(a.soft_force_N, b.soft_force_N) &&
         a.valid == b.valid;
}
}  // namespace

bool operator==(const RigidTrialState& a, const RigidTrialState& b) {
  return a.proxy_placed == b.proxy_placed && same(a.previous_hip_m, b.previous_hip_m) &&
         a.next_haptic_tick == b.next_haptic_tick && same(a.haptic_snapshot, b.haptic_snapshot) &&
         same(a.soft_rest_positions_m, b.soft_rest_positions_m) && same(a.interaction, b.interaction);
}

bool operator==(const TrialState& a, const TrialState& b) {
  return same_engine(a.engine, b.engine) && same(a.controls, b.controls) && a.ett_placed == b.ett_placed &&
         same(a.previous_probes, b.previous_probes) && a.rigid == b.rigid && a.pusher_in_contact == b.pusher_in_contact;
}
}  // namespace eti::trial
