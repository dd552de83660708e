// The solver's own atan2 (used for dihedral angles) against libm, and the block Gauss-Seidel plan on a cloth large
// enough to be cut into blocks: same bits at 1 and 2 threads, and the multipliers stored for every constraint; the
// bending kernels (rows one by one, 2 or 4 side by side) give the same bits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "../../sim/src/solver_parts.hpp"
#include "eti/common/error.hpp"
#include "sim_test_util.hpp"

namespace eti::sim {
namespace {
TEST(SimGaussSeidel, FastAtan2IsWithinTwoUlpOfLibm) {
  std::mt19937_64 generator(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  double worst_relative = 0.0;
  for (int k = 0; k < 200000; ++k) {
    const double y = normal(generator) * std::pow(10.0, 3.0 * normal(generator));
    const double x = normal(generator) * std::pow(10.0, 3.0 * normal(generator));
    const double expected = std::atan2(y, x);
    worst_relative = std::max(worst_relative, std::abs(detail::fast_atan2(y, x) - expected) / std::abs(expected));
  }
  EXPECT_LT(worst_relative, 4.5e-16);
  EXPECT_EQ(detail::fast_atan2(0.0, 0.0), 0.0);
  EXPECT_EQ(detail::fast_atan2(0.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(detail::fast_atan2(1.0, 0.0), 0.5 * std::numbers::pi);
  EXPECT_DOUBLE_EQ(detail::fast_atan2(0.0, -1.0), std::numbers::pi);
  EXPECT_DOUBLE_EQ(detail::fast_atan2(-1.0, -1.0), -0.75 * std::numbers::pi);
}

TEST(SimGaussSeidel, BlockedClothIsBitIdenticalAtOneAndTwoThreads) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 0.005;
  builder.settings().substeps = 2;
  builder.settings().iterations = 2;
  ClothSpec spec;
  spec.nx = 48;
  spec.ny = 48;  // 2,304 particles: two blocks and a boundary
  spec.spacing_m = 0.01;
  spec.particle_mass_kg = 1e-4;
  spec.bending = Stiffness::xpbd(1.0);
  const ClothIndices cloth = add_cloth(builder, spec);
  builder.pin(cloth.first_particle);
  builder.pin(cloth.first_particle + spec.nx - 1);
  const Model model = builder.build();
  std::vector<State> finals;
  for (const int threads : {1, 2}) {
    State state = initial_state(model);
    ExecutionOptions options;
    options.threads = threads;
    options.min_parallel_items = 8;
    options.team_policy = eti::WorkerTeamPolicy::always_share();  // shared even on a busy machine
    ASSERT_EQ(testing::run(model, state, 40, options), SolverStatus::ok) << state.failure;
    finals.push_back(std::move(state));
  }
  EXPECT_EQ(state_hash(finals[0]), state_hash(finals[1]));
  EXPECT_EQ(std::memcmp(finals[0].positions_m.data(), finals[1].positions_m.data(),
                        finals[0].positions_m.size() * sizeof(Eigen::Vector3d)),
            0);
  // The multipliers were stored for the constraints (lambda / h^2 is the tension): the edges left stretched after
  // the last substep are the ones that pulled (negative lambda), all but a few near the sign change.
  std::size_t stretched = 0;
  std::size_t pulling = 0;
  for (std::size_t c = 0; c < model.distances.size(); ++c) {
    if (finals[0].residuals.distance_m[c] > 1e-4) {
      ++stretched;
      if (finals[0].distance_lambdas[c] < 0.0) ++pulling;
    }
  }
  EXPECT_GT(stretched, 100u);
  EXPECT_GT(static_cast<double>(pulling), 0.9 * static_cast<double>(stretched));
  std::size_t zero = 0;  // a rigid constraint's multiplier is never exactly 0 after a projection
  for (const double lambda : finals[0].distance_lambdas) zero += lambda == 0.0 ? 1 : 0;
  for (const double lambda : finals[0].bending_lambdas) zero += lambda == 0.0 ? 1 : 0;
  EXPECT_EQ(zero, 0u);
}

Model bent_cloth(int side) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 0.005;
  builder.settings().substeps = 2;
  builder.settings().iterations = 2;
  ClothSpec spec;
  spec.nx = side;
  spec.ny = side;
  spec.spacing_m = 0.01;
  spec.particle_mass_kg = 1e-4;
  spec.bending = Stiffness::xpbd(1e-2);
  const ClothIndices cloth = add_cloth(builder, spec);
  builder.pin(cloth.first_particle);
  builder.pin(cloth.first_particle + spec.nx - 1);
  return builder.build();
}

TEST(SimGaussSeidel, BendingKernelsGiveTheSameBits) {
  const Model model = bent_cloth(48);
  // Most bending rows run in groups (rows of one colour share no movable particle).
  detail::Workspace ws;
  detail::plan_gauss_seidel(model, ws);
  std::size_t grouped = 0;
  for (std::size_t k = 0; k < ws.gauss_seidel.bendings.size();) {
    const std::uint8_t group = ws.gauss_seidel.bending_lanes[k];
    ASSERT_TRUE(group == 1 || group == 2 || group == 4) << k;
    if (group > 1) grouped += group;
    k += group;
  }
  EXPECT_GT(static_cast<double>(grouped), 0.95 * static_cast<double>(ws.gauss_seidel.bendings.size()));

  const BendingKernel widest = detail::resolve_bending_kernel(BendingKernel::widest);
  std::vector<BendingKernel> kernels{BendingKernel::scalar, BendingKernel::lanes2};
  if (__builtin_cpu_supports("avx2")) {
    kernels.push_back(BendingKernel::lanes4);
    EXPECT_EQ(widest, BendingKernel::lanes4);
  } else {
    EXPECT_EQ(widest, BendingKernel::lanes2);
    EXPECT_THROW(detail::resolve_bending_kernel(BendingKernel::lanes4), eti::Error);
  }
  std::vector<State> finals;
  for (const BendingKernel kernel : kernels) {
    State state = initial_state(model);
    ExecutionOptions options;
    options.bending_kernel = kernel;
    ASSERT_EQ(testing::run(model, state, 60, options), SolverStatus::ok) << state.failure;
    finals.push_back(std::move(state));
  }
  for (std::size_t k = 1; k < finals.size(); ++k) {
    EXPECT_EQ(std::memcmp(finals[0].positions_m.data(), finals[k].positions_m.data(),
                          finals[0].positions_m.size() * sizeof(Eigen::Vector3d)),
              0)
        << "kernel " << k;
    EXPECT_EQ(finals[0].bending_lambdas, finals[k].bending_lambdas) << "kernel " << k;
  }
  // The residuals (4 or 2 lanes) are dihedral_angle's, one by one, to the bit, with either kernel.
  for (const BendingKernel kernel : kernels) {
    std::vector<double> residuals;
    detail::compute_bending_residuals(model, finals[0].positions_m, residuals, detail::Parallelism{}, kernel);
    ASSERT_EQ(residuals.size(), model.bendings.size());
    std::size_t differing = 0;
    for (std::size_t k = 0; k < residuals.size(); ++k) {
      const BendingConstraint& b = model.bendings[k];
      const auto& x = finals[0].positions_m;
      const double expected = detail::wrap_angle(
          detail::dihedral_angle(x[static_cast<std::size_t>(b.wing_a)], x[static_cast<std::size_t>(b.wing_b)],
                                 x[static_cast<std::size_t>(b.edge_a)], x[static_cast<std::size_t>(b.edge_b)]) -
          b.rest_angle_rad);
      if (std::memcmp(&expected, &residuals[k], sizeof expected) != 0) ++differing;
    }
    EXPECT_EQ(differing, 0u);
  }
  // The cloth did bend: the rows were not all at rest.
  double largest_bend = 0.0;
  for (const double angle : finals[0].residuals.bending_rad) largest_bend = std::max(largest_bend, std::abs(angle));
  EXPECT_GT(largest_bend, 0.01);
}
}  // namespace
}  // namespace eti::sim
