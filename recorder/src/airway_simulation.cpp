#include "eti/recorder/airway_simulation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <optional>
#include <span>

#include "byte_codec.hpp"
#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/interaction/controls.hpp"
#include "eti/interaction/haptic_force.hpp"
#include "eti/interaction/haptic_loop.hpp"
#include "eti/interaction/probes.hpp"
#include "eti/interaction/scene_interaction.hpp"
#include "eti/recorder/state_serialization.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/log_probes.hpp"
#include "eti/schema/scene.hpp"

namespace eti::recorder {
namespace {
using eti::geometry::Pose;

using schema::Probe;
// A frame's probes are indexed in the schema's probe order (eti/schema/log_probes.hpp).
constexpr std::size_t at(Probe probe) { return schema::index(probe); }

// Soft-tissue stiffness mu of eq. 3.2 per particle tissue type (N/m), in particle_tissues' order: body tissue,
// tongue, epiglottis; the scene's (schema::tissue_stiffness). The gums' stiffness reaches the soft force through the
// gum-force probe (SceneInteraction::gum_force_on_blade_N).
std::vector<double> tissue_stiffness_N_per_m(const schema::SceneDescription& description) {
  const schema::TissueStiffness mu = schema::tissue_stiffness(description);
  return {mu.body_N_per_m, mu.tongue_N_per_m, mu.epiglottis_N_per_m};
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }
// CPU time of the calling thread: the rigid layer and the probes run on it alone, and unlike wall time it does not
// grow when other processes share the cores.
double thread_cpu_s() {
  timespec now{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
}

std::array<double, 3> array_of(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The haptic stylus as the lock-step loop reads it: the HIP moves linearly from the previous frame's scope pose to
// this frame's over the frame (offline inputs have no 1 kHz samples), and every force sent is kept for the log.
class FrameHapticDevice final : public interaction::HapticDevice {
 public:
  void set_segment(double from_time_s, const Eigen::Vector3d& from_m, double to_time_s, const Eigen::Vector3d& to_m) {
    from_time_s_ = from_time_s;
    to_time_s_ = to_time_s;
    from_m_ = from_m;
    to_m_ = to_m;
  }
  interaction::DeviceState read_state(double time_s) override {
    interaction::DeviceState state;
    const double span_s = to_time_s_ - from_time_s_;
    const double alpha = span_s > 0.0 ? std::clamp((time_s - from_time_s_) / span_s, 0.0, 1.0) : 1.0;
    state.position_m = from_m_ + alpha * (to_m_ - from_m_);
    state.velocity_m_per_s = span_s > 0.0 ? Eigen::Vector3d((to_m_ - from_m_) / span_s) : Eigen::Vector3d::Zero();
    return state;
  }
  void send_force(const interaction::HapticTick& tick) override {
    rows.push_back({tick.time_s, array_of(tick.force_N), array_of(tick.force_rigid_N), array_of(tick.force_soft_N)});
  }
  std::vector<HapticRow> rows;

 private:
  double from_time_s_ = 0.0, to_time_s_ = 0.0;
  Eigen::Vector3d from_m_ = Eigen::Vector3d::Zero(), to_m_ = Eigen::Vector3d::Zero();
};

// The interaction layer of a virtual-coupling scene: Bullet proxy, probes, soft force and the lock-step haptics.
struct RigidPath {
  RigidPath(const airway::AirwayScene& scene, const sim::State& state)
      : interaction(scene, state),
        soft(particle_tissues(scene, state), tissue_stiffness_N_per_m(scene.description),
             sorted(scene.shapes.blade_capsules)),
        haptics(device, {}, 1.0 / (scene.description.haptics ? scene.description.haptics->rate_hz : 1000.0)) {
    soft.reset_rest_positions(state.positions_m);
  }
  static std::vector<std::int32_t> particle_tissues(const airway::AirwayScene& scene, const sim::State& state) {
    std::vector<std::int32_t> tissue(state.positions_m.size(), -1);
    const airway::ParticleRange* ranges[] = {&scene.bodies.tissue, &scene.bodies.tongue, &scene.bodies.epiglottis};
    for (std::int32_t t = 0; t < 3; ++t)
      for (std::int32_t i = 0; i < ranges[t]->count; ++i) tissue[static_cast<size_t>(ranges[t]->first + i)] = t;
    return tissue;
  }
  static std::vector<std::int32_t> sorted(std::vector<std::int32_t> v) {
    std::sort(v.begin(), v.end());
    return v;
  }
  interaction::SceneInteraction interaction;
  interaction::SoftTissueForce soft;
  FrameHapticDevice device;
  interaction::LockstepHaptics haptics;
  interaction::PhysicsSnapshot snapshot;  // published at the end of the previous frame
  bool proxy_placed = false;
  Eigen::Vector3d previous_hip_m = Eigen::Vector3d::Zero();
};

Pose pose_of(const SensorSample& s) {
  Pose pose;
  pose.position = {s.position_m[0], s.position_m[1], s.position_m[2]};
  pose.orientation =
      Eigen::Quaterniond(s.orientation_wxyz[0], s.orientation_wxyz[1], s.orientation_wxyz[2], s.orientation_wxyz[3]);
  return pose;
}

// The airway scene's trial part of a snapshot (after the engine part; see airway_simulation.hpp for the layout).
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

// A RigidPath's changing part, read whole before any of it is applied.
struct RigidPathState {
  bool proxy_placed = false;
  Eigen::Vector3d previous_hip_m = Eigen::Vector3d::Zero();
  std::uint64_t next_haptic_tick = 1;
  interaction::PhysicsSnapshot snapshot;
  std::vector<Eigen::Vector3d> soft_rest_positions_m;
  interaction::SceneInteractionState interaction;
};

// The rest positions are written against the state's current ones (put_xor_vectors): most tissue is near where it
// rested.
void write_rigid_path(ByteWriter& w, const RigidPath& path, const std::vector<Eigen::Vector3d>& positions_m) {
  w.put<std::uint8_t>(path.proxy_placed);
  w.put_vector(path.previous_hip_m);
  w.put<std::uint64_t>(path.haptics.ticks());
  write_physics_snapshot(w, path.snapshot);
  w.put_xor_vectors(path.soft.rest_positions(), positions_m);
  write_interaction(w, path.interaction.state());
}
RigidPathState read_rigid_path(ByteReader& r, const std::vector<Eigen::Vector3d>& positions_m) {
  RigidPathState s;
  s.proxy_placed = r.get_flag();
  s.previous_hip_m = r.vector();
  s.next_haptic_tick = r.get<std::uint64_t>();
  s.snapshot = read_physics_snapshot(r);
  s.soft_rest_positions_m = r.xor_vectors(positions_m, "rest positions");
  s.interaction = read_interaction(r);
  return s;
}
// Restores in place: the Bullet world and the meshes' BVHs are caches that follow from the state (rigid_layer.hpp),
// so the path continues as a new one would, without rebuilding its meshes.
void apply_rigid_path(const RigidPathState& s, RigidPath& path) {
  path.soft.reset_rest_positions(s.soft_rest_positions_m);
  path.interaction.restore(s.interaction);
  path.proxy_placed = s.proxy_placed;
  path.previous_hip_m = s.previous_hip_m;
  path.haptics.restore_next_tick(s.next_haptic_tick);
  path.snapshot = s.snapshot;
  path.device.rows.clear();
}

class AirwaySimulation final : public Simulation {
 public:
  explicit AirwaySimulation(std::string_view scene_text)
      : scene_(airway::build_airway_scene(schema::parse_scene(scene_text, "scene"))) {
    if (!scene_.laryngoscope || !scene_.ett)
      throw Error(fmt::format("scene '{}': the recorder needs a laryngoscope and an ETT", scene_.description.name));
    state_ = sim::initial_state(scene_.model);
    fingerprint_ = fingerprint_model(scene_.model);
    controls_.emplace(scene_.limits, scene_.initial_controls);
    if (scene_.description.laryngoscope->coupling == "virtual") rigid_ = std::make_unique<RigidPath>(scene_, state_);
  }

  std::string scene_name() const override { return scene_.description.name; }
  std::uint64_t model_fingerprint() const override { return fingerprint_; }
  const sim::Model& model() const override { return scene_.model; }
  const sim::State& state() const override { return state_; }
  std::vector<std::uint8_t> snapshot() const override {
    ByteWriter w;
    write_controls(w, controls_->state());
    w.put<std::uint8_t>(ett_placed_);
    w.put_lists(previous_probes_);
    w.put<std::uint8_t>(rigid_ != nullptr);
    if (rigid_) write_rigid_path(w, *rigid_, state_.positions_m);
    return pack_trial_state(scene_.model, state_, w.out);
  }
  void restore(std::span<const std::uint8_t> bytes) override {
    TrialStateParts parts = unpack_trial_state(scene_.model, bytes);
    ByteReader r(parts.trial_part, kTrialStateFormat);
    const interaction::HandControlsState controls = read_controls(r);
    const bool ett_placed = r.get_flag();
    std::vector<std::vector<double>> previous_probes = r.lists();
    check_probe_shapes(previous_probes);
    if (r.get_flag() != (rigid_ != nullptr))
      throw Error(fmt::format("{} snapshot: its laryngoscope coupling is not this scene's", kTrialStateFormat));
    std::optional<RigidPathState> rigid;
    if (rigid_) rigid = read_rigid_path(r, parts.engine.positions_m);
    if (!r.at_end()) throw Error(fmt::format("{} snapshot has trailing bytes", kTrialStateFormat));
    if (rigid) apply_rigid_path(*rigid, *rigid_);
    state_ = std::move(parts.engine);
    controls_->restore(controls);
    ett_placed_ = ett_placed;
    previous_probes_ = std::move(previous_probes);
  }
  std::vector<InstrumentSpec> instruments() const override {
    return {{"laryngoscope", rigid_ != nullptr}, {"ett", false}};
  }
  bool has_haptics() const override { return rigid_ != nullptr && scene_.description.haptics.has_value(); }
  std::vector<std::string> probe_labels() const override {
    return rigid_ ? interaction::SceneInteraction::label_names() : std::vector<std::string>{};
  }
  bool has_controls() const override { return true; }
  std::vector<ProbeSpec> probe_specs() const override {
    std::vector<ProbeSpec> specs;
    for (const schema::ProbeInfo& probe : schema::kProbes)
      if (rigid_ || !probe.virtual_coupling_only)
        specs.push_back({std::string(probe.name), static_cast<int>(probe.width)});
    return specs;
  }

  void bind_sensors(const std::vector<SensorInfo>& sensors) override {
    scope_ = ett_ = hand_ = -1;
    for (size_t i = 0; i < sensors.size(); ++i) {
      if (sensors[i].id == scene_.description.laryngoscope->sensor) scope_ = static_cast<int>(i);
      if (sensors[i].id == scene_.description.ett->sensor) ett_ = static_cast<int>(i);
      if (sensors[i].kind == "hand_controller") hand_ = static_cast<int>(i);
    }
    if (scope_ < 0)
      throw Error(fmt::format("scene '{}' needs the laryngoscope sensor '{}'", scene_.description.name,
                              scene_.description.laryngoscope->sensor));
    if (ett_ < 0)
      throw Error(
          fmt::format("scene '{}' needs the ETT sensor '{}'", scene_.description.name, scene_.description.ett->sensor));
  }

  FrameRecord advance(std::span<const SensorSample* const> latest, const sim::ExecutionOptions& options) override {
    const double dt = scene_.model.settings.frame_dt_s;
    FrameRecord record;
    record.tick = static_cast<std::int64_t>(state_.frame);
    std::vector<interaction::ControlEvent> control_events;
    if (hand_ >= 0 && latest[hand_] != nullptr) control_events = controls_->update(latest[hand_]->activation, dt);
    airway::InstrumentPoses tools;
    if (latest[scope_] != nullptr) tools.laryngoscope = pose_of(*latest[scope_]);
    if (latest[ett_] != nullptr) tools.ett_connector = pose_of(*latest[ett_]);
    tools.suction_on = controls_->suction_on();
    if (tools.ett_connector && !ett_placed_) {
      // The first ETT pose puts the tube in the hand at rest: no jump for its springs to absorb (a speed spike).
      airway::place_ett(scene_, state_, *tools.ett_connector);
      ett_placed_ = true;
    }
    const double frame_end_s = static_cast<double>(record.tick + 1) * dt;
    if (rigid_) {
      // Fixed order per frame (seed fig. 5.10): haptic ticks of this frame on the previous frame's snapshot, then the
      // rigid layer follows the meshes and steps the proxy toward the sensor, then the PBD step with the blade at the
      // proxy's last non-colliding pose.
      RigidPath& r = *rigid_;
      interaction::RigidLayer& layer = r.interaction.rigid_layer();
      if (tools.laryngoscope && !r.proxy_placed) {
        // The first sensor pose places the instruments: no spring-loaded jump from the scene's initial pose.
        layer.reset_proxy(*tools.laryngoscope);
        r.previous_hip_m = tools.laryngoscope->position;
        r.proxy_placed = true;
      }
      const Pose scope_target = tools.laryngoscope ? *tools.laryngoscope : layer.kinematic_pose();
      r.device.rows.clear();
      const auto rigid_start = Clock::now();
      const double rigid_cpu_start = thread_cpu_s();
      if (has_haptics()) {
        r.device.set_segment(frame_end_s - dt, r.previous_hip_m, frame_end_s, scope_target.position);
        r.haptics.run_until(frame_end_s, r.snapshot);
      }
      r.previous_hip_m = scope_target.position;
      r.interaction.update(state_, scope_target, dt);
      tools.laryngoscope = r.interaction.blade_pose_for_pbd();
      cost_.rigid_s += seconds_since(rigid_start);
      cost_.rigid_cpu_s += thread_cpu_s() - rigid_cpu_start;
    }
    const auto step_start = Clock::now();
    const double step_cpu_start = thread_cpu_s();
    const sim::StepInputs inputs = airway::make_step_inputs(scene_, state_, controls_->controls(), tools);
    sim::step(scene_.model, state_, inputs, options);
    cost_.step_s += seconds_since(step_start);
    cost_.step_cpu_s += thread_cpu_s() - step_cpu_start;
    ++cost_.frames;
    if (!state_.ok()) throw Error(fmt::format("simulation failed at frame {}: {}", record.tick, state_.failure));
    if (rigid_) {
      const auto probe_start = Clock::now();
      advance_rigid(record, control_events, controls_->adjustment_ended());
      previous_probes_ = record.probes;
      cost_.probes_s += seconds_since(probe_start);
      return record;
    }

    record.time_s = static_cast<double>(record.tick + 1) * dt;
    record.state_hash = sim::state_hash(state_);
    const airway::Controls& c = controls_->controls();
    record.controls_rad = std::array<double, 3>{c.head_elevation_rad, c.jaw_opening_rad, c.table_angle_rad};
    const Pose scope = state_.frame_poses[scene_.frames.laryngoscope];
    const Pose connector = state_.frame_poses[scene_.frames.ett_connector];
    record.instruments = {{scope, std::nullopt}, {connector, std::nullopt}};

    const interaction::ProbeFrame p = interaction::measure_state_probes(scene_, state_, scope);
    fill_probes(record, p);
    add_events(record, control_events);
    previous_probes_ = record.probes;
    return record;
  }

  // A snapshot's previous-frame probes: none (before the first frame) or every probe at its width.
  void check_probe_shapes(const std::vector<std::vector<double>>& probes) const {
    if (probes.empty()) return;
    const std::vector<ProbeSpec> specs = probe_specs();
    bool fits = probes.size() == specs.size();
    for (std::size_t i = 0; fits && i < specs.size(); ++i)
      fits = probes[i].size() == static_cast<std::size_t>(specs[i].width);
    if (!fits)
      throw Error(fmt::format("{} snapshot: its previous frame's probes do not fit the scene", kTrialStateFormat));
  }

  // The frame's probes in probe_specs() order. The ETT velocity is the tip's motion since the previous frame's probe.
  void fill_probes(FrameRecord& record, const interaction::ProbeFrame& p) const {
    const double dt = scene_.model.settings.frame_dt_s;
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
    if (!previous_probes_.empty()) {
      const auto& q = previous_probes_[at(Probe::ett_tip_position_m)];
      velocity = (p.ett_tip_position_m - Eigen::Vector3d(q[0], q[1], q[2])) / dt;
    }
    auto vec = [](const Eigen::Vector3d& v) { return std::vector<double>{v.x(), v.y(), v.z()}; };
    record.probes.resize(rigid_ ? schema::kProbeCount : schema::direct_probe_count());
    record.probes[at(Probe::blade_in_mouth)] = {static_cast<double>(p.blade_in_mouth)};
    record.probes[at(Probe::insertion_depth_m)] = {p.insertion_depth_m};
    record.probes[at(Probe::blade_pitch_rad)] = {p.blade_pitch_rad};
    record.probes[at(Probe::blade_yaw_rad)] = {p.blade_yaw_rad};
    record.probes[at(Probe::blade_roll_rad)] = {p.blade_roll_rad};
    record.probes[at(Probe::blade_tip_position_m)] = vec(p.blade_tip_position_m);
    record.probes[at(Probe::glottic_opening_frac)] = {p.glottic_opening_frac};
    record.probes[at(Probe::blade_on_epiglottis)] = {static_cast<double>(p.blade_on_epiglottis)};
    record.probes[at(Probe::ett_tip_position_m)] = vec(p.ett_tip_position_m);
    record.probes[at(Probe::ett_tip_velocity_m_per_s)] = vec(velocity);
    record.probes[at(Probe::ett_in_mouth)] = {static_cast<double>(p.ett_in_mouth)};
    record.probes[at(Probe::ett_in_airway)] = {static_cast<double>(p.ett_in_airway)};
    record.probes[at(Probe::ett_in_esophagus)] = {static_cast<double>(p.ett_in_esophagus)};
    if (!rigid_) return;
    record.probes[at(Probe::gum_penetration_m)] = {p.gum_penetration_m};
    record.probes[at(Probe::gum_force_N)] = {p.gum_force_N};
    record.probes[at(Probe::sightline_hit_m)] = vec(p.sightline_hit_m);
    record.probes[at(Probe::sightline_label)] = {static_cast<double>(p.sightline_label)};
  }

  void add_events(FrameRecord& record, const std::vector<interaction::ControlEvent>& control_events) const {
    using schema::EventKind;
    if (previous_probes_.empty()) record.events.push_back({code(EventKind::trial_start), 0.0});
    for (const auto& event : control_events) record.events.push_back({code(event.kind), event.value});
    auto edge = [&](Probe probe, EventKind on, std::optional<EventKind> off) {
      const double was = previous_probes_.empty() ? 0.0 : previous_probes_[at(probe)][0];
      const double now = record.probes[at(probe)][0];
      if (was == 0.0 && now != 0.0) record.events.push_back({code(on), 0.0});
      if (was != 0.0 && now == 0.0 && off) record.events.push_back({code(*off), 0.0});
    };
    edge(Probe::blade_in_mouth, EventKind::blade_insertion, EventKind::blade_withdrawal);
    edge(Probe::ett_in_mouth, EventKind::ett_insertion, EventKind::ett_withdrawal);
    edge(Probe::blade_on_epiglottis, EventKind::epiglottis_contact_start, EventKind::epiglottis_contact_end);
    edge(Probe::ett_in_airway, EventKind::ett_placed, std::nullopt);
  }

  // After the PBD step of a virtual-coupling scene: the probes from the interaction layer, the logged poses, and the
  // snapshot the next frame's haptic ticks read.
  void advance_rigid(FrameRecord& record, const std::vector<interaction::ControlEvent>& control_events,
                     bool adjustment_ended) {
    RigidPath& r = *rigid_;
    const double dt = scene_.model.settings.frame_dt_s;
    record.time_s = static_cast<double>(record.tick + 1) * dt;
    record.state_hash = sim::state_hash(state_);
    const airway::Controls& c = controls_->controls();
    record.controls_rad = std::array<double, 3>{c.head_elevation_rad, c.jaw_opening_rad, c.table_angle_rad};
    const interaction::RigidLayer& layer = r.interaction.rigid_layer();
    record.instruments = {{layer.kinematic_pose(), layer.proxy_pose()},
                          {state_.frame_poses[scene_.frames.ett_connector], std::nullopt}};
    const interaction::ProbeFrame p = r.interaction.measure(state_);
    fill_probes(record, p);
    add_events(record, control_events);

    if (adjustment_ended) r.soft.reset_rest_positions(state_.positions_m);
    // The gums are one more tissue in contact, with the force the gum-force probe measured.
    const Eigen::Vector3d gum_force = r.interaction.gum_force_on_blade_N();
    const Eigen::Vector3d soft_force =
        r.soft.force_N(state_.contacts, state_.positions_m,
                       r.interaction.gums_in_contact() ? std::span<const Eigen::Vector3d>(&gum_force, 1)
                                                       : std::span<const Eigen::Vector3d>());
    r.snapshot = interaction::make_snapshot(static_cast<std::uint64_t>(record.tick), record.time_s, layer, soft_force,
                                            Pose::identity());
    record.haptic = std::move(r.device.rows);
    r.device.rows.clear();
  }

  std::string cost_summary() const override {
    if (cost_.frames == 0) return {};
    const double n = static_cast<double>(cost_.frames);
    std::string line = fmt::format(
        "PBD step {:.2f} ms/frame (CPU of the calling thread {:.2f}), rigid layer + haptics {:.2f} (CPU {:.2f}), "
        "probes + snapshot {:.2f}",
        1e3 * cost_.step_s / n, 1e3 * cost_.step_cpu_s / n, 1e3 * cost_.rigid_s / n, 1e3 * cost_.rigid_cpu_s / n,
        1e3 * cost_.probes_s / n);
    if (rigid_) {
      const auto& i = rigid_->interaction;
      line += fmt::format("; soft-mesh refits {} of {}", i.soft_mesh_refits(), i.soft_mesh_updates());
    }
    return line;
  }

  std::string outcome() const override {
    switch (airway::ett_outcome(scene_, state_)) {
      case airway::TubeOutcome::airway:
        return std::string(schema::name(schema::Outcome::trachea));
      case airway::TubeOutcome::esophagus:
        return std::string(schema::name(schema::Outcome::esophagus));
      default:
        return std::string(schema::name(schema::Outcome::none));
    }
  }

 private:
  airway::AirwayScene scene_;
  sim::State state_;
  std::uint64_t fingerprint_ = 0;
  std::optional<interaction::HandControls> controls_;  // always set (optional: constructed in the body)
  bool ett_placed_ = false;
  std::vector<std::vector<double>> previous_probes_;  // the last frame's (empty before the first frame)
  std::unique_ptr<RigidPath> rigid_;                  // scenes with a virtual-coupling laryngoscope
  int scope_ = -1, ett_ = -1, hand_ = -1;
  struct Cost {
    double step_s = 0.0, rigid_s = 0.0, probes_s = 0.0;  // wall time (never feeds back into the simulation)
    double step_cpu_s = 0.0, rigid_cpu_s = 0.0;          // CPU time of the calling thread
    std::int64_t frames = 0;
  } cost_;
};
}  // namespace

std::unique_ptr<Simulation> make_airway_simulation(std::string_view scene_text) {
  return std::make_unique<AirwaySimulation>(scene_text);
}
}  // namespace eti::recorder
