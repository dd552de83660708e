#include "eti/recorder/capsule_pusher.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

#include "eti/common/error.hpp"
#include "eti/recorder/device_stream_csv.hpp"
#include "eti/recorder/state_serialization.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/sim/builder.hpp"

namespace eti::recorder {
namespace {
constexpr double kRadius_m = 0.004;
constexpr double kSpacing_m = 2.0 * kRadius_m;
constexpr double kDt_s = 1.0 / 60.0;

enum Probe { tip_position, contact_force, in_contact };

class CapsulePusher final : public Simulation {
 public:
  CapsulePusher(int nx, int ny, int nz, int substeps, int iterations) {
    sim::ModelBuilder builder;
    sim::SolverSettings& settings = builder.settings();
    settings.frame_dt_s = kDt_s;
    settings.substeps = substeps;
    settings.iterations = iterations;
    settings.gravity_m_per_s2 = {0.0, 0.0, -9.81};
    settings.damping_per_s = 0.5;
    settings.particle_radius_m = kRadius_m;
    settings.particle_collision_margin_m = 0.5 * kRadius_m;
    settings.particle_friction = 0.2;
    const sim::Phase phase{0, sim::phase_flags::self_collide, sim::all_channels};
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i)
          builder.add_particle({i * kSpacing_m, (j - 0.5 * (ny - 1)) * kSpacing_m, kRadius_m + k * kSpacing_m}, 1e-3,
                               phase);
    sim::ShapeMaterial floor;
    floor.margin_m = 0.5 * kRadius_m;
    floor.static_friction = 0.4;
    floor.dynamic_friction = 0.3;
    eti::geometry::Plane plane;
    plane.normal = Eigen::Vector3d::UnitZ();
    builder.add_shape(plane, sim::Pose::identity(), floor);
    pusher_frame_ = builder.add_frame(capsule_pusher_script(0.0));
    sim::ShapeMaterial blade;
    blade.margin_m = 0.5 * kRadius_m;
    capsule_shape_ =
        builder.add_shape(eti::geometry::Capsule{0.006, 0.02}, sim::Pose::identity(), blade, pusher_frame_);
    model_ = builder.build();
    state_ = sim::initial_state(model_);
    fingerprint_ = fingerprint_model(model_);
  }

  std::string scene_name() const override { return "capsule-pusher"; }
  std::uint64_t model_fingerprint() const override { return fingerprint_; }
  const sim::Model& model() const override { return model_; }
  const sim::State& state() const override { return state_; }
  // The trial part: whether the blade touched the block in the last frame (u8: 0 no, 1 yes, 2 before any frame).
  std::vector<std::uint8_t> snapshot() const override {
    const std::uint8_t contact = was_in_contact_ ? static_cast<std::uint8_t>(*was_in_contact_) : 2;
    return pack_trial_state(model_, state_, std::span(&contact, 1));
  }
  void restore(std::span<const std::uint8_t> bytes) override {
    TrialStateParts parts = unpack_trial_state(model_, bytes);
    if (parts.trial_part.size() != 1 || parts.trial_part[0] > 2)
      throw Error(
          fmt::format("{} snapshot: the capsule-pusher scene's trial part is one byte 0, 1 or 2", kTrialStateFormat));
    was_in_contact_ = parts.trial_part[0] == 2 ? std::nullopt : std::optional<bool>(parts.trial_part[0] == 1);
    state_ = std::move(parts.engine);
  }
  std::vector<InstrumentSpec> instruments() const override { return {{"laryngoscope", false}}; }
  bool has_controls() const override { return false; }
  std::vector<ProbeSpec> probe_specs() const override {
    return {{"blade_tip_position_m", 3}, {"gum_force_N", 1}, {"blade_in_mouth", 1}};
  }

  void bind_sensors(const std::vector<SensorInfo>& sensors) override {
    sensor_ = -1;
    for (size_t i = 0; i < sensors.size(); ++i)
      if (sensors[i].id == kCapsulePusherSensor) sensor_ = static_cast<int>(i);
    if (sensor_ < 0)
      throw Error(fmt::format("the capsule-pusher scene needs a sensor named '{}'", kCapsulePusherSensor));
  }

  FrameRecord advance(std::span<const SensorSample* const> latest, const sim::ExecutionOptions& options) override {
    sim::StepInputs inputs;
    if (sensor_ >= 0 && static_cast<size_t>(sensor_) < latest.size() && latest[sensor_] != nullptr) {
      const SensorSample& s = *latest[sensor_];
      sim::Pose pose;
      pose.position = {s.position_m[0], s.position_m[1], s.position_m[2]};
      pose.orientation = Eigen::Quaterniond(s.orientation_wxyz[0], s.orientation_wxyz[1], s.orientation_wxyz[2],
                                            s.orientation_wxyz[3]);
      inputs.frame_poses = state_.frame_poses;
      inputs.frame_poses[pusher_frame_] = pose;
    }
    FrameRecord record;
    record.tick = static_cast<std::int64_t>(state_.frame);
    sim::step(model_, state_, inputs, options);
    if (!state_.ok()) throw Error(fmt::format("simulation failed at frame {}: {}", record.tick, state_.failure));
    record.time_s = static_cast<double>(record.tick + 1) * kDt_s;
    record.state_hash = sim::state_hash(state_);
    const sim::Pose& pose = state_.frame_poses[pusher_frame_];
    record.instruments.push_back({pose, std::nullopt});
    double force_N = 0.0;
    for (const sim::Contact& contact : state_.contacts)
      if (contact.shape == capsule_shape_) force_N += contact.normal_force_N;
    record.probes = {{pose.position.x(), pose.position.y(), pose.position.z()}, {force_N}, {force_N > 0 ? 1.0 : 0.0}};
    // The blade's contact with the block stands in for its insertion into a mouth.
    using schema::EventKind;
    const bool was_in = was_in_contact_.value_or(false), is_in = record.probes[in_contact][0] == 1.0;
    if (!was_in_contact_) record.events.push_back({code(EventKind::trial_start), 0.0});
    if (!was_in && is_in) record.events.push_back({code(EventKind::blade_insertion), 0.0});
    if (was_in && !is_in) record.events.push_back({code(EventKind::blade_withdrawal), 0.0});
    was_in_contact_ = is_in;
    return record;
  }

 private:
  sim::Model model_;
  sim::State state_;
  std::int32_t pusher_frame_ = -1;
  std::int32_t capsule_shape_ = -1;
  std::uint64_t fingerprint_ = 0;
  int sensor_ = -1;
  std::optional<bool> was_in_contact_;  // the last frame's contact (none before the first frame)
};
}  // namespace

std::string capsule_pusher_scene_text(int nx, int ny, int nz) {
  return fmt::format(
      R"({{"format": "eti-test-scene", "name": "capsule-pusher", "version": "1.0", "block": [{}, {}, {}], )"
      R"("substeps": 4, "iterations": 2}})",
      nx, ny, nz);
}

bool is_capsule_pusher_scene(std::string_view scene_text) {
  const auto json = nlohmann::json::parse(scene_text, nullptr, false);
  return json.is_object() && json.value("format", "") == "eti-test-scene";
}

std::unique_ptr<Simulation> make_capsule_pusher(std::string_view scene_text) {
  const auto json = nlohmann::json::parse(scene_text, nullptr, false);
  if (!json.is_object() || json.value("format", "") != "eti-test-scene" || json.value("name", "") != "capsule-pusher")
    throw Error("not a capsule-pusher scene (format eti-test-scene, name capsule-pusher)");
  if (json.value("version", "") != "1.0")
    throw Error(fmt::format("capsule-pusher scene version {} is not 1.0, the one this tool builds",
                            json.value("version", "?")));
  try {
    const auto block = json.at("block").get<std::vector<int>>();
    if (block.size() != 3 || block[0] < 1 || block[1] < 1 || block[2] < 1 || block[0] * block[1] * block[2] > 100000)
      throw Error("capsule-pusher scene: block must be three counts >= 1 (at most 100000 particles)");
    return std::make_unique<CapsulePusher>(block[0], block[1], block[2], json.value("substeps", 4),
                                           json.value("iterations", 2));
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("capsule-pusher scene: {}", e.what()));
  }
}

std::unique_ptr<InputSource> capsule_pusher_source(double duration_s, double rate_hz) {
  DeviceStream stream;
  stream.sensors.push_back({std::string(kCapsulePusherSensor), "em_tracker", rate_hz, {}});
  for (int i = 0; i / rate_hz <= duration_s; ++i) {
    const double t = i / rate_hz;
    const sim::Pose pose = capsule_pusher_script(t);
    SensorSample sample;
    sample.device_time_s = 100.0 + t;
    sample.receive_time_s = t;
    sample.position_m = {pose.position.x(), pose.position.y(), pose.position.z()};
    sample.orientation_wxyz = {pose.orientation.w(), pose.orientation.x(), pose.orientation.y(), pose.orientation.z()};
    stream.samples.push_back(std::move(sample));
  }
  return make_stream_source(std::move(stream), "synthetic:push");
}

sim::Pose capsule_pusher_script(double t_s) {
  // Starts 3 cm before the block, sweeps 9 cm along +x at 2 cm/s with a 1 Hz sideways wobble, then rises out.
  sim::Pose pose;
  const double x = -0.03 + 0.02 * t_s;
  const double z = 0.01 + (t_s > 4.0 ? 0.02 * (t_s - 4.0) : 0.0);
  pose.position = {x, 0.004 * std::sin(2.0 * M_PI * t_s), z};
  pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2 + 0.2 * std::sin(t_s), Eigen::Vector3d::UnitZ()));
  return pose;
}
}  // namespace eti::recorder
