#include "eti/recorder/trial_snapshot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>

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

// The collision meshes' cluster frames are sections of their own (collision_mesh_section).
void write_interaction(ByteWriter& w, const interaction::SceneInteractionState& s) {
  write_rigid_layer(w, s.rigid);
  w.put<std::uint8_t>(s.have_previous_tip);
  w.put_vector(s.previous_tip_m);
  w.put(s.previous_time_s);
}
interaction::SceneInteractionState read_interaction(ByteReader& r) {
  interaction::SceneInteractionState s;
  s.rigid = read_rigid_layer(r);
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

// The soft-force rest positions and the cluster frames are sections (airway_sections).
void write_rigid(ByteWriter& w, const trial::RigidTrialState& s) {
  w.put<std::uint8_t>(s.proxy_placed);
  w.put_vector(s.previous_hip_m);
  w.put<std::uint64_t>(s.next_haptic_tick);
  write_physics_snapshot(w, s.haptic_snapshot);
  write_interaction(w, s.interaction);
}
trial::RigidTrialState read_rigid(ByteReader& r) {
  trial::RigidTrialState s;
  s.proxy_placed = r.get_flag();
  s.previous_hip_m = r.vector();
  s.next_haptic_tick = r.get<std::uint64_t>();
  s.haptic_snapshot = read_physics_snapshot(r);
  s.interaction = read_interaction(r);
  return s;
}

// Sections of a trial with virtual coupling: the soft-force rest positions (u64 count, then per coordinate its f64
// bits XOR those of the model's rest position), then per collision mesh its cluster frames at the last refit (u64
// count, poses). They change only when an adjustment ends or a mesh is refitted.
std::vector<std::vector<std::uint8_t>> airway_sections(const trial::TrialModel& model,
                                                       const trial::RigidTrialState& s) {
  std::vector<std::vector<std::uint8_t>> sections;
  ByteWriter rest;
  rest.put_xor_vectors(s.soft_rest_positions_m, model.sim_model().rest_positions_m);
  sections.push_back(std::move(rest.out));
  for (const std::vector<Pose>& frames : s.interaction.soft_mesh_frames_at_refit) {
    ByteWriter w;
    w.put<std::uint64_t>(frames.size());
    for (const Pose& frame : frames) w.put_pose(frame);
    sections.push_back(std::move(w.out));
  }
  return sections;
}

std::size_t collision_mesh_count(const trial::TrialModel& model) {
  const std::optional<trial::RigidTrialState>& rigid = model.initial_state().rigid;
  return rigid ? rigid->interaction.soft_mesh_frames_at_refit.size() : 0;
}

void read_airway_sections(const trial::TrialModel& model, const std::vector<SnapshotSection>& sections,
                          trial::RigidTrialState& s) {
  const std::size_t meshes = collision_mesh_count(model);
  if (sections.size() != meshes + 1)
    throw Error(fmt::format("{} snapshot has {} sections, the scene {} (rest positions and {} collision meshes)",
                            kTrialStateFormat, sections.size(), meshes + 1, meshes));
  ByteReader rest(sections[0].bytes, kTrialStateFormat);
  s.soft_rest_positions_m = rest.xor_vectors(model.sim_model().rest_positions_m, "rest positions");
  if (!rest.at_end())
    throw Error(fmt::format("{} snapshot: its rest positions have trailing bytes", kTrialStateFormat));
  constexpr std::size_t pose_bytes = 7 * sizeof(double);
  s.interaction.soft_mesh_frames_at_refit.resize(meshes);
  for (std::size_t m = 0; m < meshes; ++m) {
    ByteReader r(sections[m + 1].bytes, kTrialStateFormat);
    std::vector<Pose>& frames = s.interaction.soft_mesh_frames_at_refit[m];
    frames.resize(r.bounded_count(pose_bytes, "cluster frames"));
    for (Pose& frame : frames) frame = r.pose();
    if (!r.at_end()) throw Error(fmt::format("{} snapshot: its cluster frames have trailing bytes", kTrialStateFormat));
  }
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
  if (state.rigid) write_rigid(w, *state.rigid);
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
  if (model.virtual_coupling()) state.rigid = read_rigid(r);
  if (!r.at_end()) throw Error(fmt::format("{} snapshot has trailing bytes", kTrialStateFormat));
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

// The sections a trial state is stored in (none without virtual coupling).
std::vector<std::vector<std::uint8_t>> sections_of(const trial::TrialModel& model, const trial::TrialState& state) {
  if (!model.airway() || !state.rigid) return {};
  return airway_sections(model, *state.rigid);
}

// The engine's positions are written against the soft-force rest positions when the trial has them: most tissue is
// where it rested, bit for bit.
const std::vector<Eigen::Vector3d>& reference_positions(const trial::TrialModel& model,
                                                        const trial::TrialState& state) {
  return state.rigid ? state.rigid->soft_rest_positions_m : model.sim_model().rest_positions_m;
}

std::vector<std::uint8_t> pack(const trial::TrialModel& model, const trial::TrialState& state,
                               std::vector<SnapshotSection> sections) {
  const std::vector<std::uint8_t> engine =
      serialize_state(model.sim_model(), state.engine, reference_positions(model, state));
  const std::uint8_t contact = model.airway() ? 0 : pusher_trial_part(state);
  const std::vector<std::uint8_t> trial_part =
      model.airway() ? airway_trial_part(state) : std::vector<std::uint8_t>{contact};
  return pack_trial_state({std::move(sections), engine, trial_part});
}

// Sections kept by reference, replaced by the bytes of the earlier snapshot that holds them (each read once).
void resolve_sections(std::vector<SnapshotSection>& sections, const EarlierSnapshot& earlier) {
  std::map<std::int64_t, std::vector<SnapshotSection>> held_by;
  for (std::size_t i = 0; i < sections.size(); ++i) {
    if (!sections[i].earlier_tick) continue;
    const std::int64_t tick = *sections[i].earlier_tick;
    if (!earlier)
      throw Error(fmt::format("{} snapshot refers to the snapshot of frame {}, and no earlier snapshot is at hand",
                              kTrialStateFormat, tick));
    auto found = held_by.find(tick);
    if (found == held_by.end()) found = held_by.emplace(tick, unpack_trial_state(earlier(tick)).sections).first;
    const std::vector<SnapshotSection>& held = found->second;
    if (held.size() != sections.size() || held[i].earlier_tick)
      throw Error(fmt::format("{} snapshot refers its section {} to the snapshot of frame {}, which does not hold it",
                              kTrialStateFormat, i, tick));
    sections[i].bytes = held[i].bytes;
    sections[i].earlier_tick.reset();
  }
}
}  // namespace

std::vector<std::uint8_t> snapshot_trial(const trial::TrialModel& model, const trial::TrialState& state) {
  std::vector<SnapshotSection> sections;
  for (std::vector<std::uint8_t>& bytes : sections_of(model, state)) sections.push_back({std::move(bytes), {}});
  return pack(model, state, std::move(sections));
}

std::vector<std::uint8_t> SnapshotEncoder::encode(const trial::TrialModel& model, const trial::TrialState& state,
                                                  std::int64_t tick) {
  std::vector<std::vector<std::uint8_t>> current = sections_of(model, state);
  held_.resize(current.size());
  std::vector<SnapshotSection> sections(current.size());
  for (std::size_t i = 0; i < current.size(); ++i) {
    if (held_[i].tick && held_[i].bytes == current[i]) {
      sections[i].earlier_tick = held_[i].tick;
      continue;
    }
    sections[i].bytes = current[i];
    held_[i] = {tick, std::move(current[i])};
  }
  return pack(model, state, std::move(sections));
}

trial::TrialState restore_trial(const trial::TrialModel& model, std::span<const std::uint8_t> bytes,
                                const EarlierSnapshot& earlier) {
  TrialStateBytes parts = unpack_trial_state(bytes);
  resolve_sections(parts.sections, earlier);
  trial::TrialState state;
  if (!model.airway()) {
    if (!parts.sections.empty())
      throw Error(fmt::format("{} snapshot has sections; the capsule-pusher scene has none", kTrialStateFormat));
    state.engine = deserialize_state(model.sim_model(), parts.engine);
    read_pusher_trial_part(parts.trial_part, state);
    return state;
  }
  read_airway_trial_part(model, parts.trial_part, state);
  if (state.rigid) read_airway_sections(model, parts.sections, *state.rigid);
  if (!state.rigid && !parts.sections.empty())
    throw Error(fmt::format("{} snapshot has sections; this scene keeps none", kTrialStateFormat));
  state.engine = deserialize_state(model.sim_model(), parts.engine, reference_positions(model, state));
  return state;
}

EarlierSnapshot earlier_snapshots(const schema::TrialLogReader& file, const schema::SnapshotIndex& index) {
  return [&file, &index](std::int64_t tick) {
    const auto at = std::lower_bound(index.ticks.begin(), index.ticks.end(), tick);
    const auto s = static_cast<std::size_t>(at - index.ticks.begin());
    if (at == index.ticks.end() || *at != tick || !schema::snapshot_flushed(index, s))
      throw Error(fmt::format("{}: a snapshot refers to the snapshot of frame {}, which the log does not hold",
                              file.path().string(), tick));
    return file.snapshot_bytes(index, s);
  };
}
schema::SnapshotIndex restorable_snapshot_index(const schema::TrialLogReader& file, std::string& unread_format) {
  schema::SnapshotIndex index = file.snapshot_index();
  unread_format.clear();
  if (index.empty() || index.format == kTrialStateFormat) return index;
  unread_format = index.format.empty() ? std::string("unnamed") : index.format;
  return {};
}
}  // namespace eti::recorder
