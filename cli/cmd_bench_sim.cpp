// eti bench sim: ms/step of the particle engine at 1 and 2 threads for the three scenes of issue 3 (a 64 x 64 cloth,
// a 6,000-particle soft block, a 4,500-particle dam break), each with its error figure, and a check that the final
// states are bit-identical across thread counts.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <vector>

#include "eti/common/error.hpp"
#include "eti/geometry/clusters.hpp"
#include "eti/sim/builder.hpp"
#include "eti/sim/step.hpp"
#include "registry.hpp"

namespace {
using namespace eti::sim;
namespace geo = eti::geometry;

struct BenchScene {
  std::string name;
  Model model;
  std::string error_name;
  std::function<double(const Model&, const State&)> error;  // the scene's error figure after a step
};

/// 64 x 64 cloth held at two corners: rigid distance constraints (XPBD compliance 0, i.e. PBD k = 1) and dihedral
/// bending, 5 substeps x 1 iteration, dt 5 ms. Error: largest relative stretch of any distance constraint.
BenchScene cloth_scene() {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 0.005;
  builder.settings().substeps = 5;
  builder.settings().iterations = 1;
  ClothSpec spec;
  spec.nx = 64;
  spec.ny = 64;
  spec.spacing_m = 0.01;
  spec.particle_mass_kg = 1e-4;
  spec.stretch = Stiffness::rigid();
  spec.bending = Stiffness::xpbd(1.0);
  const ClothIndices cloth = add_cloth(builder, spec);
  builder.pin(cloth.first_particle);
  builder.pin(cloth.first_particle + spec.nx - 1);
  BenchScene scene{"cloth 64x64", builder.build(), "max stretch %", {}};
  scene.error = [](const Model& model, const State& state) {
    double worst = 0.0;
    for (std::size_t c = 0; c < model.distances.size(); ++c)
      worst = std::max(worst, state.residuals.distance_m[c] / model.distances[c].rest_length_m);
    return 100.0 * worst;
  };
  return scene;
}

/// 20 x 15 x 20 = 6,000 particles in overlapping shape-matching clusters dropped on a floor. Error: the largest
/// distance of a particle from its cluster goal (shape-matching residual), in mm.
BenchScene soft_block_scene() {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 60.0;
  builder.settings().substeps = 2;
  builder.settings().iterations = 2;
  builder.settings().particle_radius_m = 0.005;
  builder.settings().inverted_clusters = InvertedClusterPolicy::recover;  // it lands hard
  const double spacing = 0.01;
  std::vector<Eigen::Vector3d> rest;
  for (int k = 0; k < 20; ++k)
    for (int j = 0; j < 15; ++j)
      for (int i = 0; i < 20; ++i) {
        rest.push_back(Eigen::Vector3d(i, j, k) * spacing + Eigen::Vector3d(0.0, 0.05, 0.0));
        builder.add_particle(rest.back(), 1e-3);
      }
  geo::ClusterOptions options;
  options.seed_spacing_m = 2.5 * spacing;
  options.member_radius_m = 3.2 * spacing;
  for (const auto& cluster : geo::generate_clusters(rest, options)) builder.add_cluster(cluster.members, 0.5);
  ShapeMaterial floor;
  floor.margin_m = 0.005;
  floor.static_friction = 0.5;
  floor.dynamic_friction = 0.4;
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), floor);
  BenchScene scene{"soft block 6000", builder.build(), "max goal dist mm", {}};
  scene.error = [](const Model&, const State& state) {
    double worst = 0.0;
    for (const double d : state.residuals.cluster_max_goal_distance_m) worst = std::max(worst, d);
    return 1000.0 * worst;
  };
  return scene;
}

/// 15 x 20 x 15 = 4,500 water particles released at one end of a 0.8 x 0.6 x 0.3 m box. Error: the largest
/// compression max(rho / rho_0 - 1, 0) in percent.
BenchScene dam_break_scene() {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 60.0;
  builder.settings().substeps = 3;
  builder.settings().iterations = 3;
  const double spacing = 0.02;
  builder.settings().particle_radius_m = 0.5 * spacing;
  FluidSettings fluid;
  fluid.kernel_radius_m = 2.0 * spacing;
  fluid.xsph_viscosity = 0.02;
  builder.set_fluid(fluid);
  const Phase water{0, phase_flags::fluid};
  const double mass = fluid.rest_density_kg_per_m3 * spacing * spacing * spacing;
  for (int k = 0; k < 15; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 15; ++i)
        builder.add_particle((Eigen::Vector3d(i, j, k) + Eigen::Vector3d::Constant(0.5)) * spacing, mass, water);
  ShapeMaterial wall;
  wall.margin_m = 0.5 * spacing;
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitX(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitX(), -0.8}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitZ(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitZ(), -0.3}, Pose::identity(), wall);
  BenchScene scene{"dam break 4500", builder.build(), "max compression %", {}};
  scene.error = [](const Model&, const State& state) { return 100.0 * state.residuals.fluid_max_compression; };
  return scene;
}

struct BenchOptions {
  int frames = 200;
  std::vector<int> threads{1, 2};
};

struct Measurement {
  double ms_per_step = 0.0;
  double worst_error = 0.0;
  std::uint64_t hash = 0;
};

Measurement measure(const BenchScene& scene, int threads, int frames) {
  State state = initial_state(scene.model);
  ExecutionOptions options;
  options.threads = threads;
  Measurement result;
  double total_ms = 0.0;
  for (int f = 0; f < frames; ++f) {
    const auto started = std::chrono::steady_clock::now();
    const SolverStatus status = step(scene.model, state, {}, options);
    total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
    if (status != SolverStatus::ok)
      throw eti::Error(fmt::format("bench sim: {} failed at frame {}: {}", scene.name, f, state.failure));
    result.worst_error = std::max(result.worst_error, scene.error(scene.model, state));
  }
  result.ms_per_step = total_ms / frames;
  result.hash = state_hash(state);
  return result;
}

void run_bench(const BenchOptions& options) {
  if (options.frames < 1) throw eti::Error("bench sim: --frames must be >= 1");
  std::cout << fmt::format("{:<18} {:>9} {:>7} {:>10} {:>12}  {}\n", "scene", "particles", "threads", "ms/step",
                           "error", "(error figure: worst over the run)");
  for (const auto& make : {cloth_scene, soft_block_scene, dam_break_scene}) {
    const BenchScene scene = make();
    std::vector<std::uint64_t> hashes;
    for (const int threads : options.threads) {
      const Measurement m = measure(scene, threads, options.frames);
      hashes.push_back(m.hash);
      std::cout << fmt::format("{:<18} {:>9} {:>7} {:>10.3f} {:>12.4f}  {}\n", scene.name, scene.model.particle_count(),
                               threads, m.ms_per_step, m.worst_error, scene.error_name);
    }
    bool identical = true;
    for (const std::uint64_t h : hashes) identical = identical && h == hashes.front();
    std::cout << fmt::format("{:<18} final state hash {:016x} {}\n", scene.name, hashes.front(),
                             identical ? "(bit-identical at every thread count)" : "(DIFFERS between thread counts)");
    if (!identical) throw eti::cli::ExitStatus{1};
  }
}

const eti::cli::Registration registration("bench sim", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<BenchOptions>();
  CLI::App* command =
      bench.add_subcommand("sim", "Particle engine ms/step (cloth, soft block, dam break) at 1 and 2 threads");
  command->add_option("--frames", options->frames, "frames per measurement (default 200)");
  command->add_option("--threads", options->threads, "thread counts to measure (default 1 2)");
  command->callback([options] { run_bench(*options); });
});
}  // namespace
