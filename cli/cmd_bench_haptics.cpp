// eti bench haptics: the live 1 kHz haptic loop's period (p50 / p99 / max) while the physics thread runs the full
// ETI scene (PBD step + rigid layer + probes) and publishes a snapshot per frame; and the per-frame cost of the
// rigid-layer update and of the probes.
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <iostream>
#include <thread>

#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/interaction/haptic_loop.hpp"
#include "eti/interaction/scene_interaction.hpp"
#include "eti/schema/scene.hpp"
#include "eti/sim/step.hpp"
#include "registry.hpp"

namespace {
struct BenchHapticsOptions {
  std::string scene = "term-default";
  double seconds = 5.0;
  int physics_threads = 1;
  bool rest_tissue = false;
};

double ms(std::chrono::steady_clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

void run_bench_haptics(const BenchHapticsOptions& options) {
  namespace ei = eti::interaction;
  using clock = std::chrono::steady_clock;
  if (!(options.seconds > 0.0)) throw eti::Error("bench haptics: --seconds must be positive");
  const auto build_start = clock::now();
  const eti::airway::AirwayScene scene = eti::airway::build_airway_scene(
      eti::schema::parse_scene(eti::schema::load_scene_text(options.scene), options.scene));
  eti::sim::State state = eti::sim::initial_state(scene.model);
  ei::SceneInteractionSettings interaction_settings;
  interaction_settings.follow_soft_tissue = !options.rest_tissue;
  ei::SceneInteraction interaction(scene, state, interaction_settings);
  std::cout << fmt::format("scene {}: {} particles, {} rigid-layer meshes, built in {:.0f} ms\n", options.scene,
                           state.positions_m.size(), interaction.rigid_layer().static_mesh_count(),
                           ms(clock::now() - build_start));

  const ei::Pose device_to_world = ei::Pose::identity();
  const ei::Pose scope_start = interaction.rigid_layer().kinematic_pose();
  const double frame_s = scene.model.settings.frame_dt_s;
  // Scripted scope: a slow 5 mm circle around its start pose (the device follows the same path).
  auto scope_at = [&](double t) {
    ei::Pose pose = scope_start;
    pose.position += 0.005 * Eigen::Vector3d(std::cos(2.0 * t) - 1.0, 0.0, std::sin(2.0 * t));
    return pose;
  };
  ei::LatestValue<ei::PhysicsSnapshot> snapshots;
  ei::LoggingDevice device([&](double t) {
    ei::DeviceState hip;
    hip.position_m = device_to_world.inverse_apply(scope_at(t).position);
    return hip;
  });
  ei::LiveHapticLoop haptics(device, snapshots, {});

  std::vector<double> physics_ms, rigid_ms, probe_ms;
  const eti::airway::Controls controls = scene.initial_controls;
  haptics.start();
  const auto run_start = clock::now();
  std::uint64_t frame = 0;
  eti::sim::ExecutionOptions execution;
  execution.threads = options.physics_threads;
  while (ms(clock::now() - run_start) < 1000.0 * options.seconds) {
    ++frame;
    const double t = static_cast<double>(frame) * frame_s;
    const auto t0 = clock::now();
    interaction.update(state, scope_at(t), frame_s);
    const auto t1 = clock::now();
    eti::airway::InstrumentPoses tools;
    tools.laryngoscope = interaction.blade_pose_for_pbd();
    eti::sim::step(scene.model, state, eti::airway::make_step_inputs(scene, state, controls, tools), execution);
    const auto t2 = clock::now();
    const ei::ProbeFrame probes = interaction.measure(state);
    const auto t3 = clock::now();
    (void)probes;
    snapshots.publish(ei::make_snapshot(frame, t, interaction.rigid_layer(), Eigen::Vector3d::Zero(), device_to_world));
    rigid_ms.push_back(ms(t1 - t0));
    physics_ms.push_back(ms(t2 - t1));
    probe_ms.push_back(ms(t3 - t2));
    if (!state.ok()) throw eti::Error("bench haptics: the scene's solver failed: " + state.failure);
  }
  const double wall_s = ms(clock::now() - run_start) / 1000.0;
  haptics.stop();
  const ei::LoopTimingStats timing = haptics.timing();
  auto line = [](const char* what, const std::vector<double>& values) {
    return fmt::format("  {:<22} p50 {:8.3f}  p99 {:8.3f}  max {:8.3f} ms\n", what, ei::percentile(values, 50),
                       ei::percentile(values, 99), ei::percentile(values, 100));
  };
  std::cout << fmt::format("physics thread: {} frames in {:.2f} s ({:.1f} frames/s, {} PBD thread(s))\n", frame, wall_s,
                           static_cast<double>(frame) / wall_s, options.physics_threads);
  std::cout << line("PBD step", physics_ms) << line("rigid layer update", rigid_ms) << line("probes", probe_ms);
  std::cout << fmt::format(
      "haptic loop: {} ticks ({:.1f} Hz), period p50 {:.3f} ms, p99 {:.3f} ms, max {:.3f} ms, mean {:.4f} ms\n",
      timing.ticks, static_cast<double>(timing.ticks) / wall_s, 1e3 * timing.period_p50_s, 1e3 * timing.period_p99_s,
      1e3 * timing.period_max_s, 1e3 * timing.period_mean_s);
  std::cout << fmt::format("target: p99 within 0.2 ms of 1 ms: {}\n",
                           std::abs(timing.period_p99_s - 1e-3) <= 0.2e-3 ? "met" : "NOT met");
}

const eti::cli::Registration registration("bench haptics", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<BenchHapticsOptions>();
  CLI::App* command = bench.add_subcommand(
      "haptics", "Live 1 kHz haptic loop period while the physics thread runs the ETI scene; probe cost per frame");
  command->add_option("--scene", options->scene, "built-in scene name or scene file (default term-default)");
  command->add_option("--seconds", options->seconds, "how long to run")
      ->capture_default_str()
      ->check(eti::cli::finite_in(0.1, 3600, "s"));
  command->add_option("--threads", options->physics_threads, "threads of the PBD step")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  command->add_flag("--rest-tissue", options->rest_tissue,
                    "rigid layer keeps the soft parts at rest (skips skinning + BVH refit per frame)");
  command->callback([options] { run_bench_haptics(*options); });
});
}  // namespace
