// The frame of an ETI scene (advance.hpp gives its order).
#include <fmt/format.h>

#include <array>
#include <chrono>
#include <ctime>
#include <optional>
#include <span>

#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/interaction/probes.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/log_probes.hpp"
#include "eti/schema/scene.hpp"
#include "workspace.hpp"

namespace eti::trial {
namespace {
using eti::geometry::Pose;

using schema::Probe;
// A frame's probes are indexed in the schema's probe order (eti/schema/log_probes.hpp, generated from the schema).
constexpr std::size_t at(Probe probe) { return schema::index(probe); }

// Soft-tissue stiffness mu of eq. 3.2 per particle tissue type (N/m), in particle_tissues' order: body tissue,
// tongue, epiglottis; the scene's (schema::tissue_stiffness). The gums' stiffness reaches the soft force through the
// gum-force probe (SceneInteraction::gum_force_on_blade_N).
std::vector<double> tissue_stiffness_N_per_m(const schema::SceneDescription& description) {
  const schema::TissueStiffness mu = schema::tissue_stiffness(description);
  return {mu.body_N_per_m, mu.tongue_N_per_m, mu.epiglottis_N_per_m};
}

std::vector<std::int32_t> particle_tissues(const airway::AirwayScene& scene, const sim::State& state) {
  std::vector<std::int32_t> tissue(state.positions_m.size(), -1);
  const airway::ParticleRange* ranges[] = {&scene.bodies.tissue, &scene.bodies.tongue, &scene.bodies.epiglottis};
  for (std::int32_t t = 0; t < 3; ++t)
    for (std::int32_t i = 0; i < ranges[t]->count; ++i) tissue[static_cast<size_t>(ranges[t]->first + i)] = t;
  return tissue;
}

std::vector<std::int32_t> sorted(std::vector<std::int32_t> v) {
  std::sort(v.begin(), v.end());
  return v;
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

// The frame's probes in probe_specs() order; the one function that fills them. The ETT velocity is the tip's motion
// since the previous frame's probe.
std::vector<std::vector<double>> probe_values(const interaction::ProbeFrame& p,
                                              const std::vector<std::vector<double>>& previous, double dt_s,
                                              bool rigid) {
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  if (!previous.empty()) {
    const auto& q = previous[at(Probe::ett_tip_position_m)];
    velocity = (p.ett_tip_position_m - Eigen::Vector3d(q[0], q[1], q[2])) / dt_s;
  }
  auto vec = [](const Eigen::Vector3d& v) { return std::vector<double>{v.x(), v.y(), v.z()}; };
  std::vector<std::vector<double>> probes(rigid ? schema::kProbeCount : schema::direct_probe_count());
  probes[at(Probe::blade_in_mouth)] = {static_cast<double>(p.blade_in_mouth)};
  probes[at(Probe::insertion_depth_m)] = {p.insertion_depth_m};
  probes[at(Probe::blade_pitch_rad)] = {p.blade_pitch_rad};
  probes[at(Probe::blade_yaw_rad)] = {p.blade_yaw_rad};
  probes[at(Probe::blade_roll_rad)] = {p.blade_roll_rad};
  probes[at(Probe::blade_tip_position_m)] = vec(p.blade_tip_position_m);
  probes[at(Probe::glottic_opening_frac)] = {p.glottic_opening_frac};
  probes[at(Probe::blade_on_epiglottis)] = {static_cast<double>(p.blade_on_epiglottis)};
  probes[at(Probe::ett_tip_position_m)] = vec(p.ett_tip_position_m);
  probes[at(Probe::ett_tip_velocity_m_per_s)] = vec(velocity);
  probes[at(Probe::ett_in_mouth)] = {static_cast<double>(p.ett_in_mouth)};
  probes[at(Probe::ett_in_airway)] = {static_cast<double>(p.ett_in_airway)};
  probes[at(Probe::ett_in_esophagus)] = {static_cast<double>(p.ett_in_esophagus)};
  if (!rigid) return probes;
  probes[at(Probe::gum_penetration_m)] = {p.gum_penetration_m};
  probes[at(Probe::gum_force_N)] = {p.gum_force_N};
  probes[at(Probe::sightline_hit_m)] = vec(p.sightline_hit_m);
  probes[at(Probe::sightline_label)] = {static_cast<double>(p.sightline_label)};
  return probes;
}

void add_events(FrameRecord& record, const std::vector<std::vector<double>>& previous,
                const std::vector<interaction::ControlEvent>& control_events) {
  using schema::EventKind;
  if (previous.empty()) record.events.push_back({code(EventKind::trial_start), 0.0});
  for (const auto& event : control_events) record.events.push_back({code(event.kind), event.value});
  auto edge = [&](Probe probe, EventKind on, std::optional<EventKind> off) {
    const double was = previous.empty() ? 0.0 : previous[at(probe)][0];
    const double now = record.probes[at(probe)][0];
    if (was == 0.0 && now != 0.0) record.events.push_back({code(on), 0.0});
    if (was != 0.0 && now == 0.0 && off) record.events.push_back({code(*off), 0.0});
  };
  edge(Probe::blade_in_mouth, EventKind::blade_insertion, EventKind::blade_withdrawal);
  edge(Probe::ett_in_mouth, EventKind::ett_insertion, EventKind::ett_withdrawal);
  edge(Probe::blade_on_epiglottis, EventKind::epiglottis_contact_start, EventKind::epiglottis_contact_end);
  edge(Probe::ett_in_airway, EventKind::ett_placed, std::nullopt);
}

// What the hand controller changed this frame.
struct ControlStage {
  std::vector<interaction::ControlEvent> events;
  bool adjustment_ended = false;
};
ControlStage follow_hand_controls(TrialState& state, const FrameInputs& inputs, double dt_s,
                                  interaction::HandControls& controls) {
  ControlStage stage;
  controls.restore(state.controls);
  if (inputs.hand_activation) stage.events = controls.update(*inputs.hand_activation, dt_s);
  stage.adjustment_ended = controls.adjustment_ended();
  state.controls = controls.state();
  return stage;
}

// Stages (1) and (2): the haptic ticks of this frame on the previous frame's snapshot, then the rigid layer follows
// the meshes and steps the proxy toward the sensor. Returns the blade pose the PBD step uses.
Pose rigid_before_step(const TrialModel& model, RigidTrialState& state, const sim::State& engine,
                       const std::optional<Pose>& scope_sensor, double frame_end_s, RigidCaches& caches) {
  const double dt = model.frame_dt_s();
  interaction::RigidLayer& layer = caches.interaction.rigid_layer();
  if (scope_sensor && !state.proxy_placed) {
    // The first sensor pose places the instruments: no spring-loaded jump from the scene's initial pose.
    layer.reset_proxy(*scope_sensor);
    state.previous_hip_m = scope_sensor->position;
    state.proxy_placed = true;
  }
  const Pose scope_target = scope_sensor ? *scope_sensor : layer.kinematic_pose();
  caches.device.rows.clear();
  if (model.has_haptics()) {
    caches.device.set_segment(frame_end_s - dt, state.previous_hip_m, frame_end_s, scope_target.position);
    caches.haptics.run_until(frame_end_s, state.haptic_snapshot);
  }
  state.next_haptic_tick = caches.haptics.ticks();
  state.previous_hip_m = scope_target.position;
  caches.interaction.update(engine, scope_target, dt);
  return caches.interaction.blade_pose_for_pbd();
}

// Stage (4) after the probes: the snapshot the next frame's haptic ticks read, and this frame's haptic rows.
void rigid_after_step(FrameRecord& record, RigidTrialState& state, const sim::State& engine, bool adjustment_ended,
                      RigidCaches& caches) {
  if (adjustment_ended) {
    caches.soft.reset_rest_positions(engine.positions_m);
    state.soft_rest_positions_m = engine.positions_m;
  }
  // The gums are one more tissue in contact, with the force the gum-force probe measured.
  const Eigen::Vector3d gum_force = caches.interaction.gum_force_on_blade_N();
  const Eigen::Vector3d soft_force =
      caches.soft.force_N(engine.contacts, engine.positions_m,
                          caches.interaction.gums_in_contact() ? std::span<const Eigen::Vector3d>(&gum_force, 1)
                                                               : std::span<const Eigen::Vector3d>());
  state.haptic_snapshot = interaction::make_snapshot(static_cast<std::uint64_t>(record.tick), record.time_s,
                                                     caches.interaction.rigid_layer(), soft_force, Pose::identity());
  state.interaction = caches.interaction.state();
  record.haptic = std::move(caches.device.rows);
  caches.device.rows.clear();
}

// The PBD step with the frame's instrument poses.
void step_engine(const airway::AirwayScene& scene, TrialState& state, const airway::InstrumentPoses& tools,
                 const sim::ExecutionOptions& options, std::int64_t tick, FrameCost& cost) {
  const auto step_start = Clock::now();
  const double step_cpu_start = thread_cpu_s();
  const sim::StepInputs inputs = airway::make_step_inputs(scene, state.engine, state.controls.controls, tools);
  sim::step(scene.model, state.engine, inputs, options);
  cost.step_s += seconds_since(step_start);
  cost.step_cpu_s += thread_cpu_s() - step_cpu_start;
  ++cost.frames;
  if (!state.engine.ok()) throw Error(fmt::format("simulation failed at frame {}: {}", tick, state.engine.failure));
}

// The logged outputs after the step: time, hash, controls, instrument poses, probes and events.
void measure_frame(FrameRecord& record, const airway::AirwayScene& scene, const TrialState& state,
                   const std::vector<interaction::ControlEvent>& control_events, RigidCaches* rigid) {
  const sim::State& engine = state.engine;
  record.time_s = static_cast<double>(record.tick + 1) * scene.model.settings.frame_dt_s;
  record.state_hash = sim::state_hash(engine);
  const airway::Controls& c = state.controls.controls;
  record.controls_rad = std::array<double, 3>{c.head_elevation_rad, c.jaw_opening_rad, c.table_angle_rad};
  const Pose& connector = engine.frame_poses[scene.frames.ett_connector];
  interaction::ProbeFrame probes;
  if (rigid) {
    const interaction::RigidLayer& layer = rigid->interaction.rigid_layer();
    record.instruments = {{layer.kinematic_pose(), layer.proxy_pose()}, {connector, std::nullopt}};
    probes = rigid->interaction.measure(engine);
  } else {
    const Pose& scope = engine.frame_poses[scene.frames.laryngoscope];
    record.instruments = {{scope, std::nullopt}, {connector, std::nullopt}};
    probes = interaction::measure_state_probes(scene, engine, scope);
  }
  record.probes = probe_values(probes, state.previous_probes, scene.model.settings.frame_dt_s, rigid != nullptr);
  add_events(record, state.previous_probes, control_events);
}
}  // namespace

void FrameHapticDevice::set_segment(double from_time_s, const Eigen::Vector3d& from_m, double to_time_s,
                                    const Eigen::Vector3d& to_m) {
  from_time_s_ = from_time_s;
  to_time_s_ = to_time_s;
  from_m_ = from_m;
  to_m_ = to_m;
}
interaction::DeviceState FrameHapticDevice::read_state(double time_s) {
  interaction::DeviceState state;
  const double span_s = to_time_s_ - from_time_s_;
  const double alpha = span_s > 0.0 ? std::clamp((time_s - from_time_s_) / span_s, 0.0, 1.0) : 1.0;
  state.position_m = from_m_ + alpha * (to_m_ - from_m_);
  state.velocity_m_per_s = span_s > 0.0 ? Eigen::Vector3d((to_m_ - from_m_) / span_s) : Eigen::Vector3d::Zero();
  return state;
}
void FrameHapticDevice::send_force(const interaction::HapticTick& tick) {
  rows.push_back({tick.time_s, array_of(tick.force_N), array_of(tick.force_rigid_N), array_of(tick.force_soft_N)});
}

RigidCaches::RigidCaches(const airway::AirwayScene& scene, const sim::State& initial)
    : interaction(scene, initial),
      soft(particle_tissues(scene, initial), tissue_stiffness_N_per_m(scene.description),
           sorted(scene.shapes.blade_capsules)),
      haptics(device, {}, 1.0 / (scene.description.haptics ? scene.description.haptics->rate_hz : 1000.0)) {
  soft.reset_rest_positions(initial.positions_m);
}

RigidTrialState RigidCaches::state() const {
  RigidTrialState state;
  state.next_haptic_tick = haptics.ticks();
  state.soft_rest_positions_m = soft.rest_positions();
  state.interaction = interaction.state();
  return state;
}

void RigidCaches::follow(const RigidTrialState& state) {
  soft.reset_rest_positions(state.soft_rest_positions_m);
  interaction.restore(state.interaction);
  haptics.restore_next_tick(state.next_haptic_tick);
  device.rows.clear();
}

std::vector<ProbeSpec> airway_probe_specs(bool virtual_coupling) {
  std::vector<ProbeSpec> specs;
  for (const schema::ProbeInfo& probe : schema::kProbes)
    if (virtual_coupling || !probe.virtual_coupling_only)
      specs.push_back({std::string(probe.name), static_cast<int>(probe.width)});
  return specs;
}

TrialState airway_initial_state(const airway::AirwayScene& scene, bool virtual_coupling) {
  TrialState state;
  state.engine = sim::initial_state(scene.model);
  state.controls = interaction::HandControls(scene.limits, scene.initial_controls).state();
  if (virtual_coupling) state.rigid = RigidCaches(scene, state.engine).state();
  state.origin = kInitialOrigin;
  return state;
}

void build_airway_caches(const TrialModel& model, TrialWorkspace::Caches& caches) {
  const airway::AirwayScene& scene = *model.airway();
  caches.controls.emplace(scene.limits, scene.initial_controls);
  if (model.virtual_coupling()) caches.rigid = std::make_unique<RigidCaches>(scene, model.initial_state().engine);
}

FrameRecord advance_airway(const TrialModel& model, TrialState& state, const FrameInputs& inputs,
                           const sim::ExecutionOptions& options, TrialWorkspace::Caches& caches, bool stale) {
  const airway::AirwayScene& scene = *model.airway();
  if (state.rigid.has_value() != model.virtual_coupling())
    throw Error(
        fmt::format("scene '{}': the trial state's laryngoscope coupling is not the scene's", scene.description.name));
  if (stale && caches.rigid) caches.rigid->follow(*state.rigid);
  const double dt = model.frame_dt_s();
  FrameRecord record;
  record.tick = static_cast<std::int64_t>(state.engine.frame);
  const ControlStage controls = follow_hand_controls(state, inputs, dt, *caches.controls);
  airway::InstrumentPoses tools;
  tools.laryngoscope = inputs.laryngoscope;
  tools.ett_connector = inputs.ett_connector;
  tools.suction_on = state.controls.suction_on;
  if (tools.ett_connector && !state.ett_placed) {
    // The first ETT pose puts the tube in the hand at rest: no jump for its springs to absorb (a speed spike).
    airway::place_ett(scene, state.engine, *tools.ett_connector);
    state.ett_placed = true;
  }
  if (caches.rigid) {
    const auto rigid_start = Clock::now();
    const double rigid_cpu_start = thread_cpu_s();
    const double frame_end_s = static_cast<double>(record.tick + 1) * dt;
    tools.laryngoscope =
        rigid_before_step(model, *state.rigid, state.engine, inputs.laryngoscope, frame_end_s, *caches.rigid);
    caches.cost.rigid_s += seconds_since(rigid_start);
    caches.cost.rigid_cpu_s += thread_cpu_s() - rigid_cpu_start;
  }
  step_engine(scene, state, tools, options, record.tick, caches.cost);
  const auto probe_start = Clock::now();
  measure_frame(record, scene, state, controls.events, caches.rigid.get());
  if (caches.rigid) {
    rigid_after_step(record, *state.rigid, state.engine, controls.adjustment_ended, *caches.rigid);
    caches.cost.probes_s += seconds_since(probe_start);
  }
  state.previous_probes = record.probes;
  return record;
}
}  // namespace eti::trial
