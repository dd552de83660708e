// Fluid emitters (rate, pool exhaustion, cone) and removal spheres (suction), and their determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "eti/common/error.hpp"
#include "eti/geometry/shapes.hpp"
#include "sim_test_util.hpp"

namespace eti::sim {
namespace {
namespace geo = eti::geometry;

constexpr double spacing = 0.004;

FluidSettings saliva() {
  FluidSettings fluid;
  fluid.kernel_radius_m = 2.0 * spacing;
  fluid.xsph_viscosity = 0.02;
  return fluid;
}
double particle_mass() { return 1000.0 * spacing * spacing * spacing; }

ModelBuilder::FluidEmitterSpec spout(double rate, int pool) {
  ModelBuilder::FluidEmitterSpec spec;
  spec.local_point_m = Eigen::Vector3d(0.0, 0.1, 0.0);
  spec.local_direction = Eigen::Vector3d(1.0, 0.0, 0.0);
  spec.cone_half_angle_rad = 0.3;
  spec.rate_per_s = rate;
  spec.min_speed_m_per_s = 0.2;
  spec.max_speed_m_per_s = 0.4;
  spec.pool_size = pool;
  spec.particle_mass_kg = particle_mass();
  return spec;
}

std::int64_t active_count(const State& state) {
  std::int64_t count = 0;
  for (const std::uint8_t a : state.particle_active) count += a;
  return count;
}

TEST(SimEmitters, EmittedCountIsFloorOfRateTimesTime) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 60.0;
  builder.settings().substeps = 3;
  builder.settings().particle_radius_m = 0.5 * spacing;
  builder.set_fluid(saliva());
  const double rate = 37.3;
  const std::int32_t e = builder.add_fluid_emitter(spout(rate, 500));
  const Model model = builder.build();
  ASSERT_EQ(model.particle_count(), 500u);
  State state = initial_state(model);
  EXPECT_EQ(active_count(state), 0);
  for (int f = 0; f < 240; ++f) {
    ASSERT_EQ(step(model, state), SolverStatus::ok) << state.failure;
    const auto expected = static_cast<std::uint64_t>(std::floor(rate * (model.settings.frame_dt_s * (f + 1.0))));
    const EmitterCounters& c = state.emitter_counters[static_cast<std::size_t>(e)];
    ASSERT_EQ(c.requested, expected) << "frame " << f;
    ASSERT_EQ(c.emitted, expected);
    ASSERT_EQ(c.dropped, 0u);
    ASSERT_EQ(c.active, static_cast<std::int32_t>(expected));
    ASSERT_EQ(active_count(state), static_cast<std::int64_t>(expected));
  }
  EXPECT_EQ(state.emitter_counters[0].emitted, 149u);  // floor(37.3 * 4 s)
  // Slots fill from the lowest index; every emitted particle left within the cone and fell under gravity.
  for (std::size_t i = 0; i < model.particle_count(); ++i) {
    EXPECT_EQ(state.particle_active[i], i < 149 ? 1 : 0);
    if (i >= 149) {
      EXPECT_EQ(state.positions_m[i], model.rest_positions_m[i]);
      EXPECT_EQ(state.velocities_m_per_s[i], Eigen::Vector3d::Zero());
    }
  }
  // The last particle emitted flew for at most one frame: speed 0.2-0.4 m/s within 0.3 rad of +x, plus gravity.
  const Eigen::Vector3d v_last = state.velocities_m_per_s[148];
  EXPECT_GT(v_last.x(), 0.2 * std::cos(0.3) - 1e-3);
}

TEST(SimEmitters, PoolExhaustionIsCountedAndRemovalRefillsThePool) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 0.01;
  builder.settings().gravity_m_per_s2.setZero();
  builder.set_fluid(saliva());
  builder.add_fluid_emitter(spout(100.0, 10));
  const Model model = builder.build();
  State state = initial_state(model);
  ASSERT_EQ(testing::run(model, state, 100), SolverStatus::ok) << state.failure;  // 1 s asks for 100
  const EmitterCounters& c = state.emitter_counters[0];
  EXPECT_EQ(c.requested, 100u);
  EXPECT_EQ(c.emitted, 10u);
  EXPECT_EQ(c.dropped, 90u);
  EXPECT_EQ(c.active, 10);
  // A removal sphere around everything returns all ten; the next frame's one request takes the lowest slot.
  StepInputs inputs;
  inputs.fluid_removals.push_back({Eigen::Vector3d(0.0, 0.1, 0.0), 10.0});
  ASSERT_EQ(step(model, state, inputs), SolverStatus::ok);
  EXPECT_EQ(c.removed, 10u);
  EXPECT_EQ(state.removed_fluid_particles, 10u);
  EXPECT_EQ(c.emitted, 11u);
  EXPECT_EQ(c.active, 1);
  EXPECT_EQ(state.particle_active[0], 1);
  EXPECT_EQ(active_count(state), 1);
}

TEST(SimEmitters, RemovalTakesExactlyTheParticlesWithinTheRadius) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 60.0;
  builder.settings().substeps = 2;
  builder.settings().gravity_m_per_s2.setZero();
  builder.settings().particle_radius_m = 0.5 * spacing;
  builder.set_fluid(saliva());
  builder.add_fluid_emitter(spout(300.0, 400));
  const Model model = builder.build();
  State state = initial_state(model);
  ASSERT_EQ(testing::run(model, state, 30), SolverStatus::ok) << state.failure;  // 150 particles spread along +x
  const Eigen::Vector3d centre(0.05, 0.1, 0.0);
  const double radius = 0.02;
  const State before = state;
  std::vector<std::size_t> inside;
  std::size_t outside = 0;
  for (std::size_t i = 0; i < model.particle_count(); ++i) {
    if (!before.particle_active[i]) continue;
    if ((before.positions_m[i] - centre).norm() <= radius)
      inside.push_back(i);
    else
      ++outside;
  }
  ASSERT_GT(inside.size(), 5u);
  ASSERT_GT(outside, 5u);
  StepInputs inputs;
  inputs.fluid_removals.push_back({centre, radius});
  ASSERT_EQ(step(model, state, inputs), SolverStatus::ok);
  for (const std::size_t i : inside) {
    // Removed at the frame's start; the slot may be reused by this frame's emission (lowest free index first).
    const bool reused = state.particle_active[i] && (state.positions_m[i] - model.rest_positions_m[i]).norm() < 0.02;
    EXPECT_TRUE(!state.particle_active[i] || reused) << i;
  }
  EXPECT_EQ(state.emitter_counters[0].removed, inside.size());
  const std::uint64_t emitted_now = state.emitter_counters[0].emitted - before.emitter_counters[0].emitted;
  EXPECT_EQ(static_cast<std::size_t>(active_count(state)), outside + emitted_now);
  EXPECT_THROW(step(model, state, StepInputs{{}, {{centre, -1.0}}}), Error);
}

Model emitter_scene() {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 60.0;
  builder.settings().substeps = 2;
  builder.settings().iterations = 2;
  builder.settings().particle_radius_m = 0.5 * spacing;
  builder.set_fluid(saliva());
  const std::int32_t frame = builder.add_frame(Pose::identity());
  auto spec = spout(400.0, 300);
  spec.frame = frame;
  builder.add_fluid_emitter(spec);
  ShapeMaterial floor;
  floor.margin_m = 0.5 * spacing;
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), floor);
  // A solid cube of particles the fluid lands on (particle collisions between groups).
  testing::add_block(builder, {0.02, 0.0, -0.01}, 5, 3, 5, spacing, 1e-4, Phase{1, 0, all_channels});
  return builder.build();
}

TEST(SimEmitters, BitIdenticalAtOneAndTwoThreadsWithEmissionAndRemoval) {
  const Model model = emitter_scene();
  ASSERT_TRUE(model.particle_collisions);
  std::vector<State> finals;
  for (const int threads : {1, 2}) {
    State state = initial_state(model);
    ExecutionOptions options;
    options.threads = threads;
    options.min_parallel_items = 8;
    options.team_policy = eti::WorkerTeamPolicy::always_share();  // shared even on a busy machine
    for (int f = 0; f < 150; ++f) {
      StepInputs inputs;
      Pose pose;
      pose.position = Eigen::Vector3d(0.0, 0.0, 0.02 * std::sin(0.1 * f));
      inputs.frame_poses = {pose};
      if (f % 10 == 0) inputs.fluid_removals.push_back({Eigen::Vector3d(0.04, 0.0, 0.0), 0.015});
      ASSERT_EQ(step(model, state, inputs, options), SolverStatus::ok) << state.failure;
    }
    finals.push_back(std::move(state));
  }
  EXPECT_GT(finals[0].emitter_counters[0].removed, 0u);
  EXPECT_GT(finals[0].emitter_counters[0].dropped, 0u);  // 400/s for 2.5 s from a pool of 300
  EXPECT_EQ(state_hash(finals[0]), state_hash(finals[1]));
  EXPECT_EQ(std::memcmp(finals[0].positions_m.data(), finals[1].positions_m.data(),
                        finals[0].positions_m.size() * sizeof(Eigen::Vector3d)),
            0);
  EXPECT_EQ(finals[0].particle_active, finals[1].particle_active);
  // Inactive particles take part in nothing: no contacts, parked at rest.
  for (const Contact& contact : finals[0].contacts) EXPECT_TRUE(finals[0].active(contact.particle));
  for (std::size_t i = 0; i < model.particle_count(); ++i) {
    if (!finals[0].particle_active[i]) {
      EXPECT_EQ(finals[0].positions_m[i], model.rest_positions_m[i]);
    }
  }
}

TEST(SimEmitters, BadEmittersAreOneLineErrors) {
  ModelBuilder builder;
  builder.set_fluid(saliva());
  auto spec = spout(10.0, 4);
  spec.phase.flags = 0;
  EXPECT_THROW(builder.add_fluid_emitter(spec), Error);
  spec = spout(-1.0, 4);
  EXPECT_THROW(builder.add_fluid_emitter(spec), Error);
  spec = spout(10.0, 0);
  EXPECT_THROW(builder.add_fluid_emitter(spec), Error);
  spec = spout(10.0, 4);
  spec.frame = 3;
  EXPECT_THROW(builder.add_fluid_emitter(spec), Error);
  const std::int32_t e = builder.add_fluid_emitter(spout(10.0, 4));
  const std::int32_t first = builder.emitter(e).first_particle;
  const std::int32_t other = builder.add_particle({1, 0, 0}, 1.0);
  builder.add_distance(first, other, Stiffness::rigid());
  try {
    (void)builder.build();
    FAIL() << "a constraint on a pool particle was accepted";
  } catch (const Error& error) {
    EXPECT_STREQ(error.what(),
                 "distance constraint 0 uses particle 0 of fluid emitter 0's pool (pool particles come and go)");
  }
}
}  // namespace
}  // namespace eti::sim
