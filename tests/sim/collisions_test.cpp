// Particle-particle collisions and their filters: groups, the self-collision flag and channels (particles and
// shapes), plus determinism of the whole engine across thread counts.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>

#include "eti/geometry/clusters.hpp"
#include "sim_test_util.hpp"

namespace eti::sim {
namespace {
namespace geo = eti::geometry;
constexpr double radius = 0.01;

/// Two particles fired at each other along x; returns their closest approach over 1 s.
double closest_approach(const Phase& a, const Phase& b) {
  ModelBuilder builder;
  builder.settings().gravity_m_per_s2.setZero();
  builder.settings().substeps = 4;
  builder.settings().particle_radius_m = radius;
  builder.settings().particle_collision_margin_m = radius;
  builder.add_particle({-0.1, 0, 0}, 0.01, a, {0.5, 0, 0});
  builder.add_particle({0.1, 0, 0}, 0.01, b, {-0.5, 0, 0});
  const Model model = builder.build();
  State state = initial_state(model);
  double closest = 1.0;
  for (int f = 0; f < 60; ++f) {
    EXPECT_EQ(step(model, state), SolverStatus::ok);
    closest = std::min(closest, (state.positions_m[0] - state.positions_m[1]).norm());
  }
  return closest;
}

TEST(SimCollisions, GroupsSelfCollisionAndChannelsFilterParticlePairs) {
  Phase first{1, 0, 0b01};
  Phase second{2, 0, 0b01};
  EXPECT_NEAR(closest_approach(first, second), 2 * radius, 1e-9);  // different groups, shared channel: bounce
  Phase other_channel{2, 0, 0b10};
  EXPECT_LT(closest_approach(first, other_channel), 1e-3);  // no shared channel: they pass through each other
  Phase same_group{1, 0, 0b01};
  EXPECT_LT(closest_approach(first, same_group), 1e-3);  // one object without self-collision: pass
  Phase self{1, phase_flags::self_collide, 0b01};
  EXPECT_NEAR(closest_approach(self, self), 2 * radius, 1e-9);  // self-collision on: bounce
}

// A pair of groups is searched from the smaller one and mirrored into the larger one's rows: a small block pressed
// into a large one pushes both (contacts conserve momentum, so each side got its half of every pair), and a pinned
// particle of the small group (no contact row of its own) still pushes the large group's particles.
TEST(SimCollisions, PairsFoundFromTheSmallerGroupPushBothGroups) {
  ModelBuilder builder;
  builder.settings().gravity_m_per_s2.setZero();
  builder.settings().particle_radius_m = radius;
  // (Channels differ so that the groups are two collision classes; groups that behave alike share one class, which
  // searches itself.)
  const auto large = testing::add_block(builder, {0.0, 0.0, 0.0}, 6, 6, 6, 2 * radius, 0.01, Phase{1, 0, 0b11});
  // 8 particles overlapping the large block's top layer by half a radius, and a pinned one inside its far corner.
  const auto small = testing::add_block(builder, {0.004, 0.004, 5 * 2 * radius + 1.5 * radius}, 2, 2, 2, 2 * radius,
                                        0.01, Phase{2, 0, 0b1});
  const std::int32_t pinned = builder.add_particle({0.1 + 0.5 * radius, 0.1, 0.1}, 0.01, Phase{2, 0, 0b1});
  builder.pin(pinned);
  const Model model = builder.build();
  ASSERT_EQ(model.collision_classes.count, 2);
  State state = initial_state(model);
  ASSERT_EQ(step(model, state), SolverStatus::ok) << state.failure;
  Eigen::Vector3d momentum = Eigen::Vector3d::Zero();
  double large_moved_m = 0.0, small_moved_m = 0.0;
  for (const auto i : large) {
    const auto k = static_cast<std::size_t>(i);
    if ((model.rest_positions_m[k] - model.rest_positions_m[static_cast<std::size_t>(pinned)]).norm() < 4 * radius)
      continue;  // the pinned particle's neighbours (it adds momentum)
    momentum += model.masses_kg[k] * state.velocities_m_per_s[k];
    if (model.rest_positions_m[k].z() > 0.09)
      large_moved_m = std::max(large_moved_m, (state.positions_m[k] - model.rest_positions_m[k]).norm());
  }
  for (const auto i : small) {
    const auto k = static_cast<std::size_t>(i);
    momentum += model.masses_kg[k] * state.velocities_m_per_s[k];
    small_moved_m = std::max(small_moved_m, (state.positions_m[k] - model.rest_positions_m[k]).norm());
  }
  const auto corner = static_cast<std::size_t>(large.back());  // at (0.1, 0.1, 0.1), 0.5 radius from the pin
  const double corner_moved_m = (state.positions_m[corner] - model.rest_positions_m[corner]).norm();
  std::printf("small block moved %.3g m, the large block's top %.3g m, momentum %.3g kg m/s; pinned pushed %.3g m\n",
              small_moved_m, large_moved_m, momentum.norm(), corner_moved_m);
  EXPECT_GT(small_moved_m, 1e-3);
  EXPECT_GT(large_moved_m, 1e-3);
  EXPECT_LT(momentum.norm(), 1e-12);
  EXPECT_GT(corner_moved_m, 5e-3);
}

// The group-level table the neighbour search uses: a soft body that does not self-collide never searches its own
// group, a self-colliding one does, fluid never meets fluid through contacts, disjoint channels never meet, and a
// group whose particles are all pinned still meets dynamic groups (which find it) but not other pinned groups.
TEST(SimCollisions, CollisionClassesListOnlyGroupPairsThatCanTouch) {
  ModelBuilder builder;
  builder.settings().particle_radius_m = radius;
  FluidSettings fluid;
  fluid.kernel_radius_m = 0.04;
  builder.set_fluid(fluid);
  const auto add = [&](const Phase& phase, bool pinned) {
    for (int k = 0; k < 2; ++k) {
      const auto id = builder.add_particle({0.1 * builder.particle_count(), 0, 0}, 0.01, phase);
      if (pinned) builder.pin(id);
    }
  };
  add(Phase{10, 0, 0b01}, false);                          // class 0: tissue-like, no self-collision
  add(Phase{20, phase_flags::self_collide, 0b01}, false);  // class 1: self-colliding
  add(Phase{30, phase_flags::fluid, 0b01}, false);         // class 2: fluid
  add(Phase{35, phase_flags::fluid, 0b01}, false);         // class 2 too: a second fluid behaves alike
  add(Phase{40, 0, 0b10}, false);                          // class 3: other channel only
  add(Phase{50, 0, 0b11}, true);                           // class 4: pinned, both channels
  add(Phase{60, 0, 0b10}, true);                           // class 5: pinned, channel 2
  add(Phase{80, 0, 0b100}, false);                         // class 6: two groups alike, so they touch each other
  add(Phase{90, 0, 0b100}, false);
  add(Phase{70, 0, 0}, false);  // channels 0: no class
  const Model model = builder.build();
  const Model::CollisionClasses& classes = model.collision_classes;
  ASSERT_EQ(classes.count, 7);
  EXPECT_EQ(classes.group_of_class, (std::vector<std::int32_t>{10, 20, 30, 40, 50, 60, 80}));
  const auto partners = [&](int c) {
    return std::vector<std::int32_t>(classes.partners.begin() + classes.partner_offsets[c],
                                     classes.partners.begin() + classes.partner_offsets[c + 1]);
  };
  EXPECT_EQ(partners(0), (std::vector<std::int32_t>{1, 2, 4}));
  EXPECT_EQ(partners(1), (std::vector<std::int32_t>{0, 1, 2, 4}));
  EXPECT_EQ(partners(2), (std::vector<std::int32_t>{0, 1, 4}));
  EXPECT_EQ(partners(3), (std::vector<std::int32_t>{4, 5}));
  EXPECT_EQ(partners(4), (std::vector<std::int32_t>{0, 1, 2, 3}));
  EXPECT_EQ(partners(5), (std::vector<std::int32_t>{3}));
  EXPECT_EQ(partners(6), (std::vector<std::int32_t>{6}));
  EXPECT_EQ(classes.class_of_particle.back(), -1);
  EXPECT_EQ(classes.class_of_particle.front(), 0);
}

// A pile-up far beyond any packing: 3,000 particles within 0.6 mm, each its own object (all pairs collide). Rows stop
// at the neighbour cap (linear time, not quadratic), every row is reported as capped, and the state stays finite.
TEST(SimCollisions, NeighbourCapBoundsAPileUpAndReportsIt) {
  ModelBuilder builder;
  builder.settings().particle_radius_m = 0.005;
  builder.settings().max_particle_neighbours = 16;
  builder.settings().substeps = 2;
  constexpr int count = 3000;
  for (int i = 0; i < count; ++i)
    builder.add_particle(Eigen::Vector3d(1e-4 * (i % 7), 1e-4 * (i % 5), 1e-4 * (i % 3)), 1e-3, Phase{i, 0});
  const Model model = builder.build();
  EXPECT_EQ(model.collision_classes.count, 1);  // a thousand alike groups share one class
  State state = initial_state(model);
  ASSERT_EQ(step(model, state), SolverStatus::ok) << state.failure;
  EXPECT_EQ(state.neighbour_capped_rows, 2u * count);  // every row, both substeps
  for (const auto& x : state.positions_m) ASSERT_TRUE(x.allFinite());
  // An ordinary contact (two particles) is far below the cap.
  EXPECT_NEAR(closest_approach(Phase{1, 0}, Phase{2, 0}), 2 * radius, 1e-9);
}

TEST(SimCollisions, ShapeChannelsFilterParticles) {
  ModelBuilder builder;
  builder.settings().substeps = 4;
  builder.settings().particle_radius_m = radius;
  const auto caught = builder.add_particle({0, 0.1, 0}, 0.01, Phase{0, 0, 0b01});
  const auto passes = builder.add_particle({0.1, 0.1, 0}, 0.01, Phase{1, 0, 0b10});
  ShapeMaterial floor;
  floor.margin_m = 0.005;
  floor.channels = 0b01;
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), floor);
  const Model model = builder.build();
  EXPECT_FALSE(model.particle_collisions);  // no channel in common between the two groups: no hash at all
  State state = initial_state(model);
  ASSERT_EQ(testing::run(model, state, 60), SolverStatus::ok);
  EXPECT_NEAR(state.positions_m[static_cast<std::size_t>(caught)].y(), radius, 1e-9);
  EXPECT_LT(state.positions_m[static_cast<std::size_t>(passes)].y(), -4.0);  // fell 1 s: 4.9 m
}

TEST(SimCollisions, StackedParticlesRestOnEachOther) {
  ModelBuilder builder;
  builder.settings().substeps = 4;
  builder.settings().iterations = 4;
  builder.settings().particle_radius_m = radius;
  builder.settings().particle_collision_margin_m = radius;
  ShapeMaterial floor;
  floor.margin_m = radius;
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), floor);
  for (int k = 0; k < 4; ++k) builder.add_particle({0, radius + 2.5 * radius * k, 0}, 0.01, Phase{k, 0});
  const Model model = builder.build();
  EXPECT_TRUE(model.particle_collisions);
  State state = initial_state(model);
  ASSERT_EQ(testing::run(model, state, 120), SolverStatus::ok);
  for (int k = 0; k < 4; ++k)  // a tower of touching spheres, within 1 mm (Jacobi contacts are a little soft)
    EXPECT_NEAR(state.positions_m[static_cast<std::size_t>(k)].y(), radius + 2 * radius * k, 1e-3) << k;
}

/// Everything at once: cloth with bending over a soft cluster block, fluid, shapes, collisions, a moving frame.
Model mixed_scene() {
  ModelBuilder builder;
  builder.settings().substeps = 1;  // few parallel regions per frame: the test stays quick on a loaded machine
  builder.settings().iterations = 2;
  builder.settings().particle_radius_m = 0.005;
  builder.settings().particle_collision_margin_m = 0.005;
  builder.settings().particle_friction = 0.3;
  builder.settings().damping_per_s = 0.5;
  builder.settings().inverted_clusters = InvertedClusterPolicy::recover;  // the cloth lands hard on the block
  ClothSpec cloth;
  cloth.nx = 16;
  cloth.ny = 16;
  cloth.spacing_m = 0.01;
  cloth.origin_m = {-0.08, 0.25, -0.08};
  cloth.phase = Phase{0, phase_flags::self_collide};
  cloth.bending = Stiffness::xpbd(1e-2);
  const ClothIndices sheet = add_cloth(builder, cloth);
  builder.pin(sheet.first_particle);
  const auto block = testing::add_block(builder, {-0.04, 0.02, -0.04}, 8, 4, 8, 0.01, 0.002, Phase{1, 0});
  std::vector<Eigen::Vector3d> rest;
  for (const auto i : block) rest.push_back(builder.position(i));
  geo::ClusterOptions options;
  options.seed_spacing_m = 0.025;
  options.member_radius_m = 0.032;
  for (const auto& c : geo::generate_clusters(rest, options)) {
    std::vector<std::int32_t> members;
    for (const auto m : c.members) members.push_back(block[static_cast<std::size_t>(m)]);
    builder.add_cluster(members, 0.5);
  }
  FluidSettings fluid;
  fluid.kernel_radius_m = 0.02;
  fluid.vorticity_epsilon = 0.01;
  builder.set_fluid(fluid);
  testing::add_block(builder, {0.06, 0.05, 0.06}, 5, 5, 5, 0.01, 1e-3, Phase{2, phase_flags::fluid});
  const auto frame = builder.add_frame(Pose::identity());
  ShapeMaterial material;
  material.margin_m = 0.005;
  material.static_friction = 0.4;
  material.dynamic_friction = 0.3;
  builder.add_shape(geo::Plane{Eigen::Vector3d::UnitY(), 0.0}, Pose::identity(), material);
  builder.add_shape(geo::Capsule{0.02, 0.1}, Pose{{0, 0.15, 0}, Eigen::Quaterniond::Identity()}, material, frame);
  return builder.build();
}

TEST(SimDeterminism, BitIdenticalAfter500StepsAtOneAndTwoThreads) {
  const Model model = mixed_scene();
  ASSERT_GT(model.particle_count(), 600u);
  std::vector<State> finals;
  for (const int threads : {1, 2}) {
    State state = initial_state(model);
    ExecutionOptions options;
    options.threads = threads;
    options.min_parallel_items = 8;                               // every loop splits, however short
    options.team_policy = eti::WorkerTeamPolicy::always_share();  // shared even on a busy machine
    for (int f = 0; f < 500; ++f) {
      StepInputs inputs;
      Pose pose;
      pose.position = Eigen::Vector3d(0.1 * std::sin(0.05 * f), 0.0, 0.0);
      inputs.frame_poses = {pose};
      ASSERT_EQ(step(model, state, inputs, options), SolverStatus::ok) << state.failure;
    }
    finals.push_back(std::move(state));
  }
  EXPECT_EQ(state_hash(finals[0]), state_hash(finals[1]));
  ASSERT_EQ(finals[0].positions_m.size(), finals[1].positions_m.size());
  EXPECT_EQ(std::memcmp(finals[0].positions_m.data(), finals[1].positions_m.data(),
                        finals[0].positions_m.size() * sizeof(Eigen::Vector3d)),
            0);
  EXPECT_EQ(std::memcmp(finals[0].velocities_m_per_s.data(), finals[1].velocities_m_per_s.data(),
                        finals[0].velocities_m_per_s.size() * sizeof(Eigen::Vector3d)),
            0);
  EXPECT_EQ(finals[0].contacts.size(), finals[1].contacts.size());
  EXPECT_EQ(finals[0].neighbour_capped_rows, 0u);  // the cap never touches an ordinary scene
  // The hash does see a change of one bit.
  State changed = finals[0];
  changed.positions_m[17].x() = std::nextafter(changed.positions_m[17].x(), 1.0);
  EXPECT_NE(state_hash(changed), state_hash(finals[0]));
}
}  // namespace
}  // namespace eti::sim
