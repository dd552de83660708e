#include "eti/trial/capsule_pusher.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "eti/common/error.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/sim/builder.hpp"
#include "workspace.hpp"

namespace eti::trial {
namespace {
constexpr double kRadius_m = 0.004;
constexpr double kSpacing_m = 2.0 * kRadius_m;
constexpr double kDt_s = 1.0 / 60.0;

enum Probe { tip_position, contact_force, in_contact };

CapsulePusherScene build_capsule_pusher(int nx, int ny, int nz, int substeps, int iterations) {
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
  CapsulePusherScene scene;
  scene.pusher_frame = builder.add_frame(capsule_pusher_script(0.0));
  sim::ShapeMaterial blade;
  blade.margin_m = 0.5 * kRadius_m;
  scene.capsule_shape =
      builder.add_shape(eti::geometry::Capsule{0.006, 0.02}, sim::Pose::identity(), blade, scene.pusher_frame);
  scene.model = builder.build();
  return scene;
}
}  // namespace

FrameRecord advance_capsule_pusher(const TrialModel& model, TrialState& state, const FrameInputs& inputs,
                                   const sim::ExecutionOptions& options, TrialWorkspace::Caches& caches) {
  const CapsulePusherScene& scene = *model.capsule_pusher();
  sim::StepInputs step_inputs;
  if (inputs.laryngoscope) {
    step_inputs.frame_poses = state.engine.frame_poses;
    step_inputs.frame_poses[scene.pusher_frame] = *inputs.laryngoscope;
  }
  FrameRecord record;
  record.tick = static_cast<std::int64_t>(state.engine.frame);
  sim::step(scene.model, state.engine, step_inputs, options);
  ++caches.cost.frames;
  if (!state.engine.ok())
    throw Error(fmt::format("simulation failed at frame {}: {}", record.tick, state.engine.failure));
  record.time_s = static_cast<double>(record.tick + 1) * kDt_s;
  record.state_hash = sim::state_hash(state.engine);
  const sim::Pose& pose = state.engine.frame_poses[scene.pusher_frame];
  record.instruments.push_back({pose, std::nullopt});
  double force_N = 0.0;
  for (const sim::Contact& contact : state.engine.contacts)
    if (contact.shape == scene.capsule_shape) force_N += contact.normal_force_N;
  record.probes = {{pose.position.x(), pose.position.y(), pose.position.z()}, {force_N}, {force_N > 0 ? 1.0 : 0.0}};
  // The blade's contact with the block stands in for its insertion into a mouth.
  using schema::EventKind;
  const bool was_in = state.pusher_in_contact.value_or(false), is_in = record.probes[in_contact][0] == 1.0;
  if (!state.pusher_in_contact) record.events.push_back({code(EventKind::trial_start), 0.0});
  if (!was_in && is_in) record.events.push_back({code(EventKind::blade_insertion), 0.0});
  if (was_in && !is_in) record.events.push_back({code(EventKind::blade_withdrawal), 0.0});
  state.pusher_in_contact = is_in;
  return record;
}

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

std::shared_ptr<const TrialModel> make_capsule_pusher_model(std::string_view scene_text) {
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
    return std::make_shared<const TrialModel>(
        build_capsule_pusher(block[0], block[1], block[2], json.value("substeps", 4), json.value("iterations", 2)));
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("capsule-pusher scene: {}", e.what()));
  }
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
}  // namespace eti::trial
