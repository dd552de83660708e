#include "eti/bench/timing_scenes.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "eti/common/error.hpp"
#include "eti/geometry/clusters.hpp"
#include "eti/sim/builder.hpp"
#include "eti/sim/step.hpp"

namespace eti::bench {
using namespace eti::sim;
namespace geo = eti::geometry;

/// 64 x 64 cloth held at two corners: rigid distance constraints (XPBD compliance 0, i.e. PBD k = 1) and dihedral
/// bending, 5 substeps x 1 iteration, dt 5 ms. Error: largest relative stretch of any distance constraint. Hung by
/// the corners of its last row it is the same cloth mirrored, numbered from its free edge: a solver whose sweep
/// follows the declaration order meets the pins last there.
TimingScene cloth_timing_scene(bool hung_by_last_row, double particle_factor) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 0.005;
  builder.settings().substeps = 5;
  builder.settings().iterations = 1;
  ClothSpec spec;
  const int side = static_cast<int>(std::lround(64.0 * std::sqrt(particle_factor)));
  spec.nx = side;
  spec.ny = side;
  spec.spacing_m = 0.01;
  spec.particle_mass_kg = 1e-4;
  spec.stretch = Stiffness::rigid();
  spec.bending = Stiffness::xpbd(1.0);
  const ClothIndices cloth = add_cloth(builder, spec);
  const std::int32_t first_pinned = cloth.first_particle + (hung_by_last_row ? spec.nx * (spec.ny - 1) : 0);
  builder.pin(first_pinned);
  builder.pin(first_pinned + spec.nx - 1);
  TimingScene scene{hung_by_last_row ? "cloth, last row" : fmt::format("cloth {}x{}", side, side),
                    builder.build(),
                    "max stretch %",
                    {}};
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
TimingScene soft_block_timing_scene() {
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
  TimingScene scene{"soft block 6000", builder.build(), "max goal dist mm", {}};
  scene.error = [](const Model&, const State& state) {
    double worst = 0.0;
    for (const double d : state.residuals.cluster_max_goal_distance_m) worst = std::max(worst, d);
    return 1000.0 * worst;
  };
  return scene;
}

/// 15 x 20 x 15 = 4,500 water particles released at one end of a 0.8 x 0.6 x 0.3 m box. Error: the largest
/// compression max(rho / rho_0 - 1, 0) in percent.
TimingScene dam_break_timing_scene(double particle_factor) {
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
  const double scale = std::cbrt(particle_factor);  // per dimension, for the column and the box
  const int nx = static_cast<int>(std::lround(15 * scale)), ny = static_cast<int>(std::lround(20 * scale));
  for (int k = 0; k < nx; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        builder.add_particle((Eigen::Vector3d(i, j, k) + Eigen::Vector3d::Constant(0.5)) * spacing, mass, water);
  ShapeMaterial wall;
  wall.margin_m = 0.5 * spacing;
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitX(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitX(), -0.8 * scale}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitZ(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitZ(), -0.3 * scale}, Pose::identity(), wall);
  TimingScene scene{fmt::format("dam break {}", nx * ny * nx), builder.build(), "max compression %", {}};
  scene.error = [](const Model&, const State& state) { return 100.0 * state.residuals.fluid_max_compression; };
  return scene;
}

TimingRun time_scene(const TimingScene& scene, int threads, int frames) {
  State state = initial_state(scene.model);
  ExecutionOptions options;
  options.threads = threads;
  TimingRun result;
  double total_ms = 0.0;
  for (int f = 0; f < frames; ++f) {
    const auto started = std::chrono::steady_clock::now();
    const SolverStatus status = step(scene.model, state, {}, options);
    total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
    if (status != SolverStatus::ok)
      throw eti::Error(fmt::format("bench: {} failed at frame {}: {}", scene.name, f, state.failure));
    result.worst_error = std::max(result.worst_error, scene.error(scene.model, state));
  }
  result.ms_per_step = total_ms / frames;
  result.final_hash = state_hash(state);
  return result;
}
}  // namespace eti::bench
