// Integration, distance constraints, XPBD compliance and pinning against analytic answers.
#include <gtest/gtest.h>

#include <cmath>

#include "eti/common/error.hpp"
#include "sim_test_util.hpp"

namespace eti::sim {
namespace {
using testing::run;

TEST(SimDynamics, FreeFallMatchesSemiImplicitEulerAndTheParabola) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 0.01;
  builder.settings().substeps = 4;
  const Eigen::Vector3d x0(0.1, 2.0, -0.3);
  const Eigen::Vector3d v0(1.5, 3.0, 0.25);
  builder.add_particle(x0, 0.2, {}, v0);
  const Model model = builder.build();
  State state = initial_state(model);
  ASSERT_EQ(run(model, state, 100, {}), SolverStatus::ok);
  const Eigen::Vector3d g = model.settings.gravity_m_per_s2;
  const double h = model.substep_dt_s();
  const double n = 400.0;
  const double t = n * h;
  EXPECT_DOUBLE_EQ(state.time_s, 1.0);
  // Semi-implicit Euler: x_n = x0 + v0 t + g h^2 n (n + 1) / 2 exactly; v_n = v0 + g t.
  const Eigen::Vector3d discrete = x0 + v0 * t + g * (h * h * n * (n + 1.0) / 2.0);
  // (tolerances: 400 substeps of rounding at ~1e-16 relative)
  EXPECT_LT((state.positions_m[0] - discrete).norm(), 1e-10);
  EXPECT_LT((state.velocities_m_per_s[0] - (v0 + g * t)).norm(), 1e-10);
  // ... which is the parabola x0 + v0 t + g t^2 / 2 offset by g h t / 2 (the method's first-order error).
  const Eigen::Vector3d parabola = x0 + v0 * t + 0.5 * g * t * t;
  EXPECT_NEAR((state.positions_m[0] - parabola).norm(), 0.5 * g.norm() * h * t, 1e-10);
}

TEST(SimDynamics, RigidDistanceConstraintConvergesToRestLength) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 60.0;
  builder.settings().substeps = 10;
  builder.settings().iterations = 2;
  const auto anchor = builder.add_particle({0, 0, 0}, 0.0);
  const auto bob = builder.add_particle({0.5, 0, 0}, 0.1);
  builder.add_distance(anchor, bob, Stiffness::rigid(), Stiffness::rigid(), 0.3);  // starts 0.2 m too long
  const Model model = builder.build();
  State state = initial_state(model);
  ASSERT_EQ(run(model, state, 120), SolverStatus::ok);  // a 2 s pendulum swing
  EXPECT_LT(std::abs(state.residuals.distance_m[0]), 1e-12);
  EXPECT_NEAR((state.positions_m[1] - state.positions_m[0]).norm(), 0.3, 1e-12);
}

TEST(SimDynamics, PbdStiffnessScalesEachProjection) {
  // One projection with k = 0.25 closes a quarter of the gap (the seed's semantics), so after one substep of one
  // iteration without gravity the error is 0.75 of the initial 0.1 m.
  ModelBuilder builder;
  builder.settings().gravity_m_per_s2.setZero();
  const auto a = builder.add_particle({0, 0, 0}, 1.0);
  const auto b = builder.add_particle({1.1, 0, 0}, 1.0);
  builder.add_distance(a, b, Stiffness::pbd(0.25), Stiffness::pbd(0.25), 1.0);
  const Model model = builder.build();
  State state = initial_state(model);
  ASSERT_EQ(step(model, state), SolverStatus::ok);
  EXPECT_NEAR(state.residuals.distance_m[0], 0.075, 1e-12);
}

/// A mass hanging from a pinned particle by an XPBD spring of compliance alpha settles at extension alpha m g, and
/// lambda / h^2 is the spring force m g, whatever the iteration count; the test runs the stiff case of 1000 substeps
/// (h = 10 us, h^2 = 1e-10 s^2), where float positions (7 digits) could not even represent the per-substep motion.
class XpbdHangingMass : public ::testing::TestWithParam<int> {};

TEST_P(XpbdHangingMass, SettlesAtAlphaMgWithLambdaAsForce) {
  const double alpha = 1e-3;  // m/N
  const double mass = 0.2;
  ModelBuilder builder;
  builder.settings().frame_dt_s = 0.01;
  builder.settings().substeps = 1000;
  builder.settings().iterations = GetParam();
  builder.settings().damping_per_s = 140.0;  // about critical for this spring (omega = 70 rad/s)
  const auto anchor = builder.add_particle({0, 1.0, 0}, 0.0);
  const auto bob = builder.add_particle({0, 0.9, 0}, mass);
  const auto spring = builder.add_distance(anchor, bob, Stiffness::xpbd(alpha));
  const Model model = builder.build();
  State state = initial_state(model);
  ASSERT_EQ(run(model, state, 60), SolverStatus::ok);
  const double weight = mass * 9.81;
  EXPECT_NEAR(state.residuals.distance_m[spring], alpha * weight, 1e-9);  // 1.962 mm
  const double h = model.substep_dt_s();
  EXPECT_NEAR(-state.distance_lambdas[spring] / (h * h), weight, 1e-6 * weight);
}
INSTANTIATE_TEST_SUITE_P(Iterations, XpbdHangingMass, ::testing::Values(1, 4));

TEST(SimDynamics, SeparateStretchAndCompressStiffness) {
  // A rod that resists stretching rigidly but not compression (k = 0) stays compressed when pushed together.
  ModelBuilder builder;
  builder.settings().gravity_m_per_s2.setZero();
  const auto a = builder.add_particle({0, 0, 0}, 1.0);
  const auto b = builder.add_particle({0.5, 0, 0}, 1.0);
  const auto c = builder.add_particle({0, 1, 0}, 1.0);
  const auto d = builder.add_particle({1.5, 1, 0}, 1.0);
  builder.add_distance(a, b, Stiffness::rigid(), Stiffness::pbd(0.0), 1.0);  // compressed by 0.5: left alone
  builder.add_distance(c, d, Stiffness::rigid(), Stiffness::pbd(0.0), 1.0);  // stretched by 0.5: corrected
  const Model model = builder.build();
  State state = initial_state(model);
  ASSERT_EQ(step(model, state), SolverStatus::ok);
  EXPECT_DOUBLE_EQ(state.residuals.distance_m[0], -0.5);
  EXPECT_LT(std::abs(state.residuals.distance_m[1]), 1e-12);
}

TEST(SimDynamics, PinnedParticleNeverMoves) {
  ModelBuilder builder;
  builder.settings().substeps = 4;
  ClothSpec spec;
  spec.nx = 8;
  spec.ny = 8;
  spec.spacing_m = 0.05;
  const ClothIndices cloth = add_cloth(builder, spec);
  const std::int32_t corner = cloth.first_particle;
  builder.pin(corner);
  const Model model = builder.build();
  State state = initial_state(model);
  const Eigen::Vector3d rest = state.positions_m[static_cast<std::size_t>(corner)];
  for (int frame = 0; frame < 300; ++frame) {
    ASSERT_EQ(step(model, state), SolverStatus::ok);
    ASSERT_EQ(state.positions_m[static_cast<std::size_t>(corner)], rest);  // bit-identical, every frame
    ASSERT_EQ(state.velocities_m_per_s[static_cast<std::size_t>(corner)], Eigen::Vector3d::Zero());
  }
  // ... while the cloth swung down around it: the far corner fell by about the cloth's diagonal.
  const double drop = rest.y() - state.positions_m.back().y();
  EXPECT_GT(drop, 0.3);
}

TEST(SimDynamics, InternalConstraintsConserveMomentum) {
  // Cloth (distance + bending) and an overlapping-cluster block, no gravity, random velocities: internal constraints
  // must not change linear momentum; angular momentum drifts only by the method's O(h) discretisation error.
  ModelBuilder builder;
  builder.settings().gravity_m_per_s2.setZero();
  builder.settings().substeps = 2;
  builder.settings().iterations = 3;
  ClothSpec spec;
  spec.nx = 6;
  spec.ny = 5;
  spec.spacing_m = 0.1;
  spec.bending = Stiffness::xpbd(1e-3);
  add_cloth(builder, spec);
  const auto block = testing::add_block(builder, {0, 0.5, 0}, 4, 4, 4, 0.1, 0.3);
  for (int c = 0; c < 2; ++c) {
    std::vector<std::int32_t> members(block.begin() + c * 16, block.begin() + c * 16 + 48);
    builder.add_cluster(members, 0.5);
  }
  Model model = builder.build();
  State state = initial_state(model);
  std::uint64_t seed = 12345;
  auto uniform = [&] {
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(seed >> 11) / 9007199254740992.0 - 0.5;
  };
  for (auto& v : state.velocities_m_per_s) v = Eigen::Vector3d(uniform(), uniform(), uniform());
  auto momenta = [&](Eigen::Vector3d& linear, Eigen::Vector3d& angular) {
    linear.setZero();
    angular.setZero();
    for (std::size_t i = 0; i < model.particle_count(); ++i) {
      linear += model.masses_kg[i] * state.velocities_m_per_s[i];
      angular += model.masses_kg[i] * state.positions_m[i].cross(state.velocities_m_per_s[i]);
    }
  };
  Eigen::Vector3d linear0, angular0, linear, angular;
  momenta(linear0, angular0);
  ASSERT_EQ(run(model, state, 100), SolverStatus::ok);
  momenta(linear, angular);
  // Rounding only: velocities are (p - x) / h, so each substep adds ~1e-16 m / h of noise per particle.
  EXPECT_LT((linear - linear0).norm(), 1e-9);
  EXPECT_LT((angular - angular0).norm(), 2e-2 * angular0.norm());
}

TEST(SimDynamics, BadSceneIsAOneLineError) {
  ModelBuilder builder;
  const auto a = builder.add_particle({0, 0, 0}, 1.0);
  EXPECT_THROW(builder.add_distance(a, 7, Stiffness::rigid()), Error);
  EXPECT_THROW(builder.add_distance(a, a, Stiffness::rigid()), Error);
  EXPECT_THROW(builder.add_particle({0, std::nan(""), 0}, 1.0), Error);
  EXPECT_THROW(builder.add_particle({0, 0, 0}, -1.0), Error);
  const auto b = builder.add_particle({1, 0, 0}, 1.0);
  EXPECT_THROW(builder.add_distance(a, b, Stiffness::pbd(1.5)), Error);
  EXPECT_THROW(builder.add_distance(a, b, Stiffness::xpbd(-1.0)), Error);
  builder.settings().substeps = 0;
  try {
    (void)builder.build();
    FAIL() << "substeps 0 accepted";
  } catch (const Error& error) {
    EXPECT_STREQ(error.what(), "solver settings: substeps 0 must be >= 1");
  }
}
}  // namespace
}  // namespace eti::sim
