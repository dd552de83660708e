// eti bench scene: particle and constraint counts per body and ms per frame per phase of the ETI scenes (term and
// preterm with saliva on) at 1 and 2 threads.
#include <fmt/format.h>

#include <chrono>
#include <iostream>

#include "eti/airway/scene.hpp"
#include "eti/schema/scene.hpp"
#include "registry.hpp"

namespace {
struct BenchOptions {
  int frames = 60;
  std::vector<int> threads{1, 2};
};

void bench(const std::string& name, eti::schema::SceneDescription description, const BenchOptions& options) {
  description.difficulty.saliva = true;
  if (!description.suction) description.suction = eti::schema::SuctionCatheter{"bench"};
  const eti::airway::AirwayScene scene = eti::airway::build_airway_scene(description);
  const auto& b = scene.bodies;
  std::cout << fmt::format(
      "{}: {} particles (tissue {} of which {} pinned, tongue {}, epiglottis {}, bones {}, ETT {}, "
      "saliva pool {}); {} clusters, {} distances, {} springs, {} shapes; {} substeps x {} "
      "iterations\n",
      name, scene.model.particle_count(), b.tissue.count, b.pinned_tissue.size(), b.tongue.count, b.epiglottis.count,
      b.skull.count + b.mandible.count + b.neck.count, b.ett.count, b.saliva.count, scene.model.clusters.size(),
      scene.model.distances.size(), scene.model.particle_attachments.size(), scene.model.shapes.size(),
      scene.model.settings.substeps, scene.model.settings.iterations);
  std::cout << fmt::format("{:<20} {:>7} {:>10} {:>10} {:>12} {:>11} {:>10} {:>8} {:>16} {:>11}\n", "scene", "threads",
                           "ms/frame", "collide", "constraints", "velocities", "saliva", "status", "state hash",
                           "capped rows");
  for (const int threads : options.threads) {
    eti::sim::State state = eti::sim::initial_state(scene.model);
    eti::sim::ExecutionOptions execution;
    execution.threads = threads;
    execution.compute_residuals = false;
    double total = 0, collide = 0, constraints = 0, velocities = 0;
    std::uint64_t capped = 0;  // neighbour rows that hit the engine's cap, all frames
    for (int f = 0; f < options.frames; ++f) {
      // Jaw opened over the first second, as a trial starts.
      eti::airway::Controls controls;
      controls.jaw_opening_rad = std::min(1.0, f / 60.0) * scene.limits.jaw_opening.max_rad;
      const auto inputs = eti::airway::make_step_inputs(scene, state, controls, {});
      eti::sim::step(scene.model, state, inputs, execution);
      if (!state.ok()) break;
      total += state.timing.total_ms;
      collide += state.timing.collision_detection_ms;
      constraints += state.timing.constraints_ms;
      velocities += state.timing.velocity_update_ms;
      capped += state.neighbour_capped_rows;
    }
    std::int64_t saliva = 0;
    for (const auto& counters : state.emitter_counters) saliva += counters.active;
    const double n = options.frames;
    // The hash shows that thread counts (and engine speed-ups meant to be exact) give the same state.
    std::cout << fmt::format("{:<20} {:>7} {:>10.2f} {:>10.2f} {:>12.2f} {:>11.2f} {:>10} {:>8} {:>16x} {:>11}\n", name,
                             threads, total / n, collide / n, constraints / n, velocities / n, saliva,
                             eti::sim::status_name(state.status), eti::sim::state_hash(state), capped);
  }
}

const eti::cli::Registration registration("bench scene", [](CLI::App& root) {
  CLI::App& group = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<BenchOptions>();
  CLI::App* command = group.add_subcommand("scene", "Time the ETI scenes (term, preterm; saliva on) per phase");
  command->add_option("--frames", options->frames, "frames per run")->check(CLI::PositiveNumber);
  command->add_option("--threads", options->threads, "thread counts to run");
  command->callback([options] {
    for (const char* name : {"term-default", "preterm-difficult"})
      bench(name, eti::schema::parse_scene(eti::schema::builtin_scene_text(name), name), *options);
  });
});
}  // namespace
