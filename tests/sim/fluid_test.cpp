// Position-based fluids: a column of water in a box settles to its rest density.
#include <gtest/gtest.h>

#include <cmath>

#include "eti/geometry/query.hpp"
#include "sim_test_util.hpp"

namespace eti::sim {
namespace {
namespace geo = eti::geometry;

struct Column {
  Model model;
  std::vector<std::int32_t> particles;
};

/// An 8 x 10 x 8 column of water particles at spacing s in a box of planes (floor and four walls).
Column water_column(double spacing, int substeps, int iterations) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 60.0;
  builder.settings().substeps = substeps;
  builder.settings().iterations = iterations;
  builder.settings().particle_radius_m = 0.5 * spacing;
  FluidSettings fluid;
  fluid.rest_density_kg_per_m3 = 1000.0;
  fluid.kernel_radius_m = 2.0 * spacing;
  fluid.xsph_viscosity = 0.05;
  builder.set_fluid(fluid);
  Phase water;
  water.flags = phase_flags::fluid;
  const double mass = fluid.rest_density_kg_per_m3 * spacing * spacing * spacing;
  Column column;
  column.particles =
      testing::add_block(builder, Eigen::Vector3d::Constant(0.5 * spacing), 8, 10, 8, spacing, mass, water);
  const double width = 8 * spacing;
  ShapeMaterial wall;
  wall.margin_m = 0.5 * spacing;  // particles moving toward a wall during the iterations are caught
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitX(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitX(), -width}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitZ(), 0.0}, Pose::identity(), wall);
  builder.add_shape(geo::Plane{-Eigen::Vector3d::UnitZ(), -width}, Pose::identity(), wall);
  column.model = builder.build();
  return column;
}

TEST(SimFluid, ColumnAtRestReachesRestDensity) {
  const double spacing = 0.01;
  const Column column = water_column(spacing, 8, 4);
  const Model& model = column.model;
  EXPECT_FALSE(model.particle_collisions);  // one fluid: the density constraint does it all, no contact search
  State state = initial_state(model);
  ASSERT_EQ(testing::run(model, state, 100), SolverStatus::ok) << state.failure;  // 1.7 s
  // Mean density over particles whose kernel support lies inside the fluid (not cut by a wall or the free surface).
  const double h = model.fluid->kernel_radius_m;
  double top = 0.0;
  for (const auto& x : state.positions_m) top = std::max(top, x.y());
  const double width = 8 * spacing;
  // Densities at the final positions (all pairs within h; the column is small).
  double sum = 0.0;
  int count = 0;
  const double poly6 = 315.0 / (64.0 * M_PI * std::pow(h, 9));
  for (std::size_t i = 0; i < model.particle_count(); ++i) {
    const Eigen::Vector3d& x = state.positions_m[i];
    if (x.x() < h || x.x() > width - h || x.z() < h || x.z() > width - h || x.y() < h || x.y() > top - h) continue;
    double density = 0.0;
    for (std::size_t j = 0; j < model.particle_count(); ++j) {
      const double r2 = (state.positions_m[j] - x).squaredNorm();
      if (r2 < h * h) density += model.masses_kg[j] * poly6 * std::pow(h * h - r2, 3);
    }
    sum += density;
    ++count;
  }
  ASSERT_GT(count, 20);
  const double mean = sum / count;
  EXPECT_NEAR(mean / model.fluid->rest_density_kg_per_m3, 1.0, 0.01) << count << " interior particles";
  // ... and the column is at rest, inside its box.
  double speed_sq = 0.0;
  for (const auto& v : state.velocities_m_per_s) speed_sq += v.squaredNorm();
  const double speed = std::sqrt(speed_sq / static_cast<double>(model.particle_count()));
  EXPECT_LT(speed, 0.02);  // m/s, root mean square (the surface still ripples a little; free fall: 16 m/s)
  for (const auto& x : state.positions_m) {
    EXPECT_GE(x.y(), 0.5 * spacing - 1e-9);
    EXPECT_LE(x.x(), width - 0.5 * spacing + 1e-9);
  }
  // The solver's own figure agrees: no particle is compressed by more than a few percent.
  EXPECT_LT(state.residuals.fluid_max_compression, 0.05);
  std::printf("interior particles %d mean density ratio %.5f max compression %.4f rms speed %.4f m/s\n", count,
              mean / model.fluid->rest_density_kg_per_m3, state.residuals.fluid_max_compression, speed);
}
}  // namespace
}  // namespace eti::sim
