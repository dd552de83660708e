// SolverSettings::fluid_iterations: the fluid's density constraint iterates apart from the solids' constraints.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "eti/common/error.hpp"
#include "sim_test_util.hpp"

namespace eti::sim {
namespace {
namespace geo = eti::geometry;

struct Scene {
  Model model;
  std::vector<std::int32_t> water, chain;
};

// A 6 x 8 x 6 water column in a box of planes (the planes touch only the water), beside a free-falling chain of
// classic-PBD links (k 0.3, started at 1.5 x their rest length: its shape depends on the iteration count) that
// touches nothing.
Scene water_and_chain(int iterations, int fluid_iterations) {
  const double spacing = 0.01;
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 60.0;
  builder.settings().substeps = 4;
  builder.settings().iterations = iterations;
  builder.settings().fluid_iterations = fluid_iterations;
  builder.settings().particle_radius_m = 0.5 * spacing;
  FluidSettings fluid;
  fluid.rest_density_kg_per_m3 = 1000.0;
  fluid.kernel_radius_m = 2.0 * spacing;
  fluid.xsph_viscosity = 0.05;
  builder.set_fluid(fluid);
  Phase water;
  water.flags = phase_flags::fluid;
  water.channels = 1;
  const double mass = fluid.rest_density_kg_per_m3 * spacing * spacing * spacing;
  Scene scene;
  scene.water = testing::add_block(builder, Eigen::Vector3d::Constant(0.5 * spacing), 6, 8, 6, spacing, mass, water);
  const double width = 6 * spacing;
  ShapeMaterial wall;
  wall.margin_m = 0.5 * spacing;
  wall.channels = 1;
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitX(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitX(), -width}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitZ(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitZ(), -width}, Pose::identity(), wall);
  Phase solid;
  solid.group = 1;
  solid.channels = 0;
  const double link_m = 0.02;
  for (int i = 0; i < 10; ++i)
    scene.chain.push_back(builder.add_particle(Eigen::Vector3d(0.5 + 1.5 * link_m * i, 1.0, 0.0), 0.01, solid));
  for (std::size_t i = 0; i + 1 < scene.chain.size(); ++i) {
    builder.add_distance(scene.chain[i], scene.chain[i + 1], Stiffness::pbd(0.3), Stiffness::pbd(0.3), link_m);
  }
  scene.model = builder.build();
  return scene;
}

State run(const Scene& scene, int frames) {
  State state = initial_state(scene.model);
  EXPECT_EQ(testing::run(scene.model, state, frames), SolverStatus::ok) << state.failure;
  return state;
}

double worst_difference(const State& a, const State& b, const std::vector<std::int32_t>& particles) {
  double worst = 0.0;
  for (const std::int32_t p : particles)
    worst = std::max(worst, (a.positions_m[static_cast<std::size_t>(p)] - b.positions_m[static_cast<std::size_t>(p)])
                                .cwiseAbs()
                                .maxCoeff());
  return worst;
}

TEST(SimFluidIterations, TheFluidIteratesApartFromTheSolids) {
  const int frames = 30;
  const State one = run(water_and_chain(1, 0), frames);
  const State four = run(water_and_chain(4, 0), frames);
  const State split = run(water_and_chain(1, 4), frames);
  // The water of 1 x (fluid 4) is the water of 4 x 4 bit for bit, and its chain the chain of 1 x 1 ...
  const Scene layout = water_and_chain(1, 4);
  EXPECT_EQ(worst_difference(split, four, layout.water), 0.0);
  EXPECT_EQ(worst_difference(split, one, layout.chain), 0.0);
  // ... while the two settings differ on both bodies (the comparison can fail).
  const double chain_m = worst_difference(one, four, layout.chain);
  const double water_m = worst_difference(one, four, layout.water);
  std::printf("1 x 1 against 4 x 4: chain %.3g mm, water %.3g mm apart; worst compression 1 x 1 %.4f, split %.4f\n",
              1e3 * chain_m, 1e3 * water_m, one.residuals.fluid_max_compression, split.residuals.fluid_max_compression);
  EXPECT_GT(chain_m, 1e-4);
  EXPECT_GT(water_m, 1e-4);
}

TEST(SimFluidIterations, NegativeFluidIterationsAreRefused) {
  ModelBuilder builder;
  builder.settings().fluid_iterations = -1;
  builder.add_particle(Eigen::Vector3d::Zero(), 1.0);
  EXPECT_THROW(builder.build(), eti::Error);
}
}  // namespace
}  // namespace eti::sim
