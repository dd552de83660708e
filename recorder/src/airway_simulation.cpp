#include "eti/recorder/airway_simulation.hpp"

#include <fmt/format.h>

#include <optional>

#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/interaction/controls.hpp"
#include "eti/interaction/probes.hpp"
#include "eti/schema/scene.hpp"

namespace eti::recorder {
namespace {
using eti::geometry::Pose;

// Probe order (probe_specs()).
enum Probe {
  blade_in_mouth,
  insertion_depth,
  pitch,
  yaw,
  roll,
  blade_tip,
  glottic_opening,
  on_epiglottis,
  ett_tip,
  ett_velocity,
  ett_in_mouth,
  ett_in_airway,
  ett_in_esophagus,
  probe_count
};

// Trial-log event kinds.
enum Event : std::int32_t {
  trial_start = 0,
  blade_insertion = 2,
  blade_withdrawal = 3,
  ett_insertion = 4,
  ett_withdrawal = 5,
  epiglottis_start = 11,
  epiglottis_end = 12,
  ett_placed = 13
};

Pose pose_of(const SensorSample& s) {
  Pose pose;
  pose.position = {s.position_m[0], s.position_m[1], s.position_m[2]};
  pose.orientation =
      Eigen::Quaterniond(s.orientation_wxyz[0], s.orientation_wxyz[1], s.orientation_wxyz[2], s.orientation_wxyz[3]);
  return pose;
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
  }

  std::string scene_name() const override { return scene_.description.name; }
  std::uint64_t model_fingerprint() const override { return fingerprint_; }
  const sim::Model& model() const override { return scene_.model; }
  const sim::State& state() const override { return state_; }
  void set_state(sim::State state) override {
    state_ = std::move(state);
    controls_.reset();  // rebuilt from the previous frame's controls at the next advance
  }
  std::vector<InstrumentSpec> instruments() const override { return {{"laryngoscope", false}, {"ett", false}}; }
  bool has_controls() const override { return true; }
  std::vector<ProbeSpec> probe_specs() const override {
    return {{"blade_in_mouth", 1},       {"insertion_depth_m", 1},
            {"blade_pitch_rad", 1},      {"blade_yaw_rad", 1},
            {"blade_roll_rad", 1},       {"blade_tip_position_m", 3},
            {"glottic_opening_frac", 1}, {"blade_on_epiglottis", 1},
            {"ett_tip_position_m", 3},   {"ett_tip_velocity_m_per_s", 3},
            {"ett_in_mouth", 1},         {"ett_in_airway", 1},
            {"ett_in_esophagus", 1}};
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

  FrameRecord advance(std::span<const SensorSample* const> latest, const FrameRecord* previous,
                      const sim::ExecutionOptions& options) override {
    const double dt = scene_.model.settings.frame_dt_s;
    FrameRecord record;
    record.tick = static_cast<std::int64_t>(state_.frame);
    if (!controls_) {
      airway::Controls initial = scene_.initial_controls;
      if (previous != nullptr && previous->controls_rad)
        initial = {(*previous->controls_rad)[0], (*previous->controls_rad)[1], (*previous->controls_rad)[2]};
      controls_.emplace(scene_.limits, initial);
    }
    std::vector<interaction::ControlEvent> control_events;
    if (hand_ >= 0 && latest[hand_] != nullptr) control_events = controls_->update(latest[hand_]->activation, dt);
    airway::InstrumentPoses tools;
    if (latest[scope_] != nullptr) tools.laryngoscope = pose_of(*latest[scope_]);
    if (latest[ett_] != nullptr) tools.ett_connector = pose_of(*latest[ett_]);
    tools.suction_on = controls_->suction_on();
    const sim::StepInputs inputs = airway::make_step_inputs(scene_, state_, controls_->controls(), tools);
    sim::step(scene_.model, state_, inputs, options);
    if (!state_.ok()) throw Error(fmt::format("simulation failed at frame {}: {}", record.tick, state_.failure));

    record.time_s = static_cast<double>(record.tick + 1) * dt;
    record.state_hash = sim::state_hash(state_);
    const airway::Controls& c = controls_->controls();
    record.controls_rad = std::array<double, 3>{c.head_elevation_rad, c.jaw_opening_rad, c.table_angle_rad};
    const Pose scope = state_.frame_poses[scene_.frames.laryngoscope];
    const Pose connector = state_.frame_poses[scene_.frames.ett_connector];
    record.instruments = {{scope, std::nullopt}, {connector, std::nullopt}};

    const airway::Landmarks landmarks = airway::current_landmarks(scene_, state_);
    const Eigen::Vector3d into = landmarks.oral_axis.direction;
    const Eigen::Vector3d tip = scope.apply(scene_.laryngoscope->tip_m);
    const double depth = interaction::insertion_depth_m(tip, landmarks.mouth_entry_m, into);
    const auto angles = interaction::blade_angles_in_head(
        interaction::operator_view_of_head(state_.frame_poses[scene_.frames.head]), scope);
    const bool in_mouth = depth > 0.0;
    double opening = 0.0;
    if (in_mouth) {
      const Pose camera = scope * scene_.laryngoscope->tip_camera;
      const auto& g = landmarks.glottis_points_m;
      try {
        opening = interaction::glottic_opening_fraction({g[0], g[1], 0.5 * (g[1] + g[2])}, camera.position,
                                                        camera.rotate(Eigen::Vector3d::UnitX()));
      } catch (const Error&) {
        opening = 0.0;  // degenerate pivots: no opening measurable
      }
    }
    const bool epiglottis = interaction::shapes_touch_particles(
        state_.contacts, scene_.shapes.blade_capsules, scene_.bodies.epiglottis.first, scene_.bodies.epiglottis.count);
    const Eigen::Vector3d ett = airway::ett_tip(scene_, state_);
    Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
    if (previous != nullptr) {
      const auto& p = previous->probes[ett_tip];
      velocity = (ett - Eigen::Vector3d(p[0], p[1], p[2])) / dt;
    }
    const airway::TubeOutcome where = airway::ett_outcome(scene_, state_);
    const bool ett_mouth = interaction::insertion_depth_m(ett, landmarks.mouth_entry_m, into) > 0.0;
    record.probes.resize(probe_count);
    record.probes[blade_in_mouth] = {in_mouth ? 1.0 : 0.0};
    record.probes[insertion_depth] = {depth};
    record.probes[pitch] = {angles.pitch_rad};
    record.probes[yaw] = {angles.yaw_rad};
    record.probes[roll] = {angles.roll_rad};
    record.probes[blade_tip] = {tip.x(), tip.y(), tip.z()};
    record.probes[glottic_opening] = {opening};
    record.probes[on_epiglottis] = {epiglottis ? 1.0 : 0.0};
    record.probes[ett_tip] = {ett.x(), ett.y(), ett.z()};
    record.probes[ett_velocity] = {velocity.x(), velocity.y(), velocity.z()};
    record.probes[ett_in_mouth] = {ett_mouth ? 1.0 : 0.0};
    record.probes[ett_in_airway] = {where == airway::TubeOutcome::airway ? 1.0 : 0.0};
    record.probes[ett_in_esophagus] = {where == airway::TubeOutcome::esophagus ? 1.0 : 0.0};

    if (previous == nullptr) record.events.push_back({trial_start, 0.0});
    for (const auto& event : control_events)
      record.events.push_back({static_cast<std::int32_t>(event.kind), event.value});
    auto edge = [&](Probe probe, std::int32_t on, std::int32_t off) {
      const double was = previous == nullptr ? 0.0 : previous->probes[probe][0];
      const double now = record.probes[probe][0];
      if (was == 0.0 && now != 0.0) record.events.push_back({on, 0.0});
      if (was != 0.0 && now == 0.0 && off >= 0) record.events.push_back({off, 0.0});
    };
    edge(blade_in_mouth, blade_insertion, blade_withdrawal);
    edge(ett_in_mouth, ett_insertion, ett_withdrawal);
    edge(on_epiglottis, epiglottis_start, epiglottis_end);
    edge(ett_in_airway, ett_placed, -1);
    return record;
  }

  std::string outcome() const override {
    switch (airway::ett_outcome(scene_, state_)) {
      case airway::TubeOutcome::airway:
        return "trachea";
      case airway::TubeOutcome::esophagus:
        return "esophagus";
      default:
        return "none";
    }
  }

 private:
  airway::AirwayScene scene_;
  sim::State state_;
  std::uint64_t fingerprint_ = 0;
  std::optional<interaction::HandControls> controls_;
  int scope_ = -1, ett_ = -1, hand_ = -1;
};
}  // namespace

std::unique_ptr<Simulation> make_airway_simulation(std::string_view scene_text) {
  return std::make_unique<AirwaySimulation>(scene_text);
}
}  // namespace eti::recorder
