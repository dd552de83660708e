#include "eti/recorder/trial_snapshot.hpp"

#include <fmt/format.h>

#include "byte_codec.hpp"
#include "eti/common/error.hpp"
#include "eti/recorder/state_serialization.hpp"

namespace eti::recorder {
namespace {
using eti::geometry::Pose;

// An ETI scene's trial part (trial_snapshot.hpp gives the layout).
void write_controls(ByteWriter& w, const interaction::HandControlsState& c) {
  w.put_doubles({c.controls.head_elevation_rad, c.controls.jaw_opening_rad, c.controls.table_angle_rad});
  for (bool moving : c.moving) w.put<std::uint8_t>(moving);
  w.put<std::uint8_t>(c.suction_on);
}
interaction::HandControlsState read_controls(ByteReader& r) {
  interaction::HandControlsState c;
  c.controls.head_elevation_rad = r.get<double>();
  c.controls.jaw_opening_rad = r.get<double>();
  c.controls.table_angle_rad = r.get<double>();
  for (bool& moving : c.moving) moving = r.get_flag();
  c.suction_on = r.get_flag();
  return c;
}

void write_rigid_layer(ByteWriter& w, const interaction::RigidLayerState& s) {
  for (float v : s.proxy_transform) w.put(v);
  for (float v : s.proxy_linear_velocity_m_per_s) w.put(v);
  for (float v : s.proxy_angular_velocity_rad_per_s) w.put(v);
  const interaction::RigidLayerTrack& t = s.track;
  for (const Pose* pose : {&t.kinematic_previous, &t.kinematic_current, &t.kinematic_target, &t.last_non_colliding})
    w.put_pose(*pose);
  w.put_vector(t.kinematic_velocity_m_per_s);
  w.put<std::uint64_t>(t.step_count);
}
interaction::RigidLayerState read_rigid_layer(ByteReader& r) {
  interaction::RigidLayerState s;
  for (float& v : s.proxy_transform) v = r.get<float>();
  for (float& v : s.proxy_linear_velocity_m_per_s) v = r.get<float>();
  for (float& v : s.proxy_angular_velocity_rad_per_s) v = r.get<float>();
  interaction::RigidLayerTrack& t = s.track;
  for (Pose* pose : {&t.kinematic_previous, &t.kinematic_current, &t.kinematic_target, &t.last_non_colliding})
    *pose = r.pose();
  t.kinematic_velocity_m_per_s = r.vector();
  t.step_count = r.get<std::uint64_t>();
  return s;
}

void write_interaction(ByteWriter& w, const interaction::SceneInteractionState& s) {
  write_rigid_layer(w, s.rigid);
  w.put<std::uint64_t>(s.soft_mesh_frames_at_refit.size());
  for (const std::vector<Pose>& frames : s.soft_mesh_frames_at_refit) {
    w.put<std::uint64_t>(frames.size());
    for (const Pose& frame : frames) w.put_pose(frame);
  }
  w.put<std::uint8_t>(s.have_previous_tip);
  w.put_vector(s.previous_tip_m);
  w.put(s.previous_time_s);
}
interaction::SceneInteractionState read_interaction(ByteReader& r) {
  constexpr std::size_t pose_bytes = 7 * sizeof(double);
  interaction::SceneInteractionState s;
  s.rigid = read_rigid_layer(r);
  s.soft_mesh_frames_at_refit.resize(r.bounded_count(sizeof(std::uint64_t), "collision meshes"));
  for (std::vector<Pose>& frames : s.soft_mesh_frames_at_refit) {
    frames.resize(r.bounded_count(pose_bytes, "cluster frames"));
    for (Pose& frame : frames) frame = r.pose();
  }
  s.have_previous_tip = r.get_flag();
  s.previous_tip_m = r.vector();
  s.previous_time_s = r.get<double>();
  return s;
}

void write_physics_snapshot(ByteWriter& w, const interaction::PhysicsSnapshot& s) {
  w.put<std::uint64_t>(s.frame);
  w.put(s.time_s);
  w.put_vector(s.proxy_position_m);
  w.put_vector(s.proxy_velocity_m_per_s);
  w.put_vector(s.soft_force_N);
  w.put<std::uint8_t>(s.valid);
}
interaction::PhysicsSnapshot read_physics_snapshot(ByteReader& r) {
  interaction::PhysicsSnapshot s;
  s.frame = r.get<std::uint64_t>();
  s.time_s = r.get<double>();
  s.proxy_position_m = r.vector();
  s.proxy_velocity_m_per_s = r.vector();
  s.soft_force_N = r.vector();
  s.valid = r.get_flag();
  return s;
}

// The rest positions are written against the state's current ones (put_xor_vectors): most tissue is near where it
// rested.
void write_rigid(ByteWriter& w, const trial::RigidTrialState& s, const std::vector<Eigen::Vector3d>& positions_m) {
  w.put<std::uint8_t>(s.proxy_placed);
  w.put_vector(s.previous_hip_m);
  w.put<std::uint64_t>(s.next_haptic_tick);
  write_physics_snapshot(w, s.haptic_snapshot);
  w.put_xor_vectors(s.soft_rest_positions_m, positions_m);
  write_interaction(w, s.interaction);
}
trial::RigidTrialState read_rigid(ByteReader& r, const std::vector<Eigen::Vector3d>& positions_m) {
  trial::RigidTrialState s;
  s.proxy_placed = r.get_flag();
  s.previous_hip_m = r.vector();
  s.next_haptic_tick = r.get<std::uint64_t>();
  s.haptic_snapshot = read_physics_snapshot(r);
  s.soft_rest_positions_m = r.xor_vectors(positions_m, "rest positions");
  s.interaction = read_interaction(r);
  return s;
}

// A snapshot's previous-frame probes: none (before the first frame) or every probe at its width.
void check_probe_shapes(const trial::TrialModel& model, const std::vector<std::vector<double>>& probes) {
  if (probes.empty()) return;
  const std::vector<trial::ProbeSpec>& specs = model.probe_specs();
  bool fits = probes.size() == specs.size();
  for (std::size_t i = 0; fits && i < specs.size(); ++i)
    fits = probes[i].size() == static_cast<std::size_t>(specs[i].width);
  if (!fits)
    throw Error(fmt::format("{} snapshot: its previous frame's probes do not fit the scene", kTrialStateFormat));
}

std::vector<std::uint8_t> airway_trial_part(const trial::TrialState& state) {
  ByteWriter w;
  write_controls(w, state.controls);
  w.put<std::uint8_t>(state.ett_placed);
  w.put_lists(state.previous_probes);
  w.put<std::uint8_t>(state.rigid.has_value());
  if (state.rigid) write_rigid(w, *state.rigid, state.engine.positions_m);
  return std::move(w.out);
}

void read_airway_trial_part(const trial::TrialModel& model, std::span<const std::uint8_t> part,
                            trial::TrialState& state) {
  const airway::AirwayScene& scene = *model.airway();
  ByteReader r(part, kTrialStateFormat);
  // Angles clamped to the scene's limits, as the hand controls hold them.
  interaction::HandControls controls(scene.limits, scene.initial_controls);
  controls.restore(read_controls(r));
  state.controls = controls.state();
  state.ett_placed = r.get_flag();
  state.previous_probes = r.lists();
  check_probe_shapes(model, state.previous_probes);
  if (r.get_flag() != model.virtual_coupling())
    throw Error(fmt::format("{} snapshot: its laryngoscope coupling is not this scene's", kTrialStateFormat));
  if (model.virtual_coupling()) state.rigid = read_rigid(r, state.engine.positions_m);
  if (!r.at_end()) throw Error(fmt::format("{} snapshot has trailing bytes", kTrialStateFormat));
  const std::size_t meshes =
      model.initial_state().rigid ? model.initial_state().rigid->interaction.soft_mesh_frames_at_refit.size() : 0;
  if (state.rigid && state.rigid->interaction.soft_mesh_frames_at_refit.size() != meshes)
    throw Error(fmt::format("{} snapshot: it has {} collision meshes, the scene {}", kTrialStateFormat,
                            state.rigid->interaction.soft_mesh_frames_at_refit.size(), meshes));
}

// The capsule-pusher scene's trial part: the last frame's contact (0 no, 1 yes, 2 before any frame).
std::uint8_t pusher_trial_part(const trial::TrialState& state) {
  return state.pusher_in_contact ? static_cast<std::uint8_t>(*state.pusher_in_contact) : 2;
}
void read_pusher_trial_part(std::span<const std::uint8_t> part, trial::TrialState& state) {
  if (part.size() != 1 || part[0] > 2)
    throw Error(
        fmt::format("{} snapshot: the capsule-pusher scene's trial part is one byte 0, 1 or 2", kTrialStateFormat));
  state.pusher_in_contact = part[0] == 2 ? std::nullopt : std::optional<bool>(part[0] == 1);
}
}  // namespace

std::vector<std::uint8_t> snapshot_trial(const trial::TrialModel& model, const trial::TrialState& state) {
  if (!model.airway()) {
    const std::uint8_t contact = pusher_trial_part(state);
    return pack_trial_state(model.sim_model(), state.engine, std::span(&contact, 1));
  }
  return pack_trial_state(model.sim_model(), state.engine, airway_trial_part(state));
}

trial::TrialState restore_trial(const trial::TrialModel& model, std::span<const std::uint8_t> bytes) {
  TrialStateParts parts = unpack_trial_state(model.sim_model(), bytes);
  trial::TrialState state;
  state.engine = std::move(parts.engine);
  if (model.airway())
    read_airway_trial_part(model, parts.trial_part, state);
  else
    read_pusher_trial_part(parts.trial_part, state);
  return state;
}
}  // namespace eti::recorder
