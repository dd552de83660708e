// eti bench scene: particle and constraint counts per body and ms per frame per phase of the ETI scenes (term and
// preterm with saliva on) at 1 and 2 threads.
#include <fmt/format.h>

#include <chrono>
#include <iostream>

#include "eti/airway/scene.hpp"
#include "eti/schema/scene.hpp"
#include "registry.hpp"
#include "scene_timing.hpp"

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
    const eti::cli::SceneTiming t = eti::cli::time_scene_frames(scene, options.frames, threads);
    std::cout << fmt::format("{:<20} {:>7} {:>10.2f} {:>10.2f} {:>12.2f} {:>11.2f} {:>10} {:>8} {:>16x} {:>11}\n", name,
                             threads, t.total_ms, t.collide_ms, t.constraints_ms, t.velocities_ms, t.active_saliva,
                             t.status, t.state_hash, t.capped_rows);
  }
}

const eti::cli::Registration registration("bench scene", [](CLI::App& root) {
  CLI::App& group = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<BenchOptions>();
  CLI::App* command = group.add_subcommand("scene", "Time the ETI scenes (term, preterm; saliva on) per phase");
  command->add_option("--frames", options->frames, "frames per run")->capture_default_str()->check(CLI::PositiveNumber);
  command->add_option("--threads", options->threads, "thread counts to run")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  command->callback([options] {
    for (const char* name : {"term-default", "preterm-difficult"})
      bench(name, eti::schema::parse_scene(eti::schema::builtin_scene_text(name), name), *options);
  });
});
}  // namespace
