// Shape matching: a rigid cluster keeps its shape while tumbling, a soft overlapping-cluster block recovers from a
// squeeze, and degenerate or inverted clusters stop the solver with an explicit status.
#include "eti/geometry/clusters.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "eti/common/error.hpp"
#include "sim_test_util.hpp"

namespace eti::sim {
namespace {
using testing::add_block;
using testing::rigid_fit_error;
using testing::run;

TEST(SimClusters, RigidClusterKeepsItsShapeWhileTumbling) {
  ModelBuilder builder;
  builder.settings().substeps = 2;
  builder.settings().iterations = 2;
  const Eigen::Vector3d spin(3.0, -5.0, 7.0);  // rad/s
  const auto block = add_block(builder, {-0.1, 1.0, -0.05}, 5, 4, 3, 0.05, 0.01);
  Model model;
  {
    builder.add_cluster(block, 1.0);
    model = builder.build();
  }
  State state = initial_state(model);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto i : block) centre += state.positions_m[static_cast<std::size_t>(i)] / block.size();
  for (const auto i : block)
    state.velocities_m_per_s[static_cast<std::size_t>(i)] =
        Eigen::Vector3d(0.5, 2.0, 0.0) + spin.cross(state.positions_m[static_cast<std::size_t>(i)] - centre);
  double worst = 0.0;
  double turned = 0.0;
  for (int frame = 0; frame < 120; ++frame) {
    ASSERT_EQ(step(model, state), SolverStatus::ok) << state.failure;
    worst = std::max(worst, rigid_fit_error(model.rest_positions_m, state.positions_m, block));
    turned = std::max(turned, Eigen::AngleAxisd(state.cluster_rotations[0]).angle());
  }
  EXPECT_LT(worst, 1e-12);  // m: exactly rigid, up to rounding
  EXPECT_GT(turned, 1.0);   // rad: it did tumble
  EXPECT_LT(state.residuals.cluster_max_goal_distance_m[0], 1e-12);
}

// A long thin bar, sheared, stretched and turned by 1 rad: its spread differs by 20x between axes, where the plain
// Mueller et al. 2016 iteration converges slowly (it stopped at its 20-iteration cap with the rotation far from the
// fit). One PBD step at stiffness 0.5 must move each particle half way to R r + c with R the exact polar rotation of
// A = sum_i m_i (x_i - c) r_i^T (computed here by SVD).
TEST(SimClusters, ThinClusterGoalsUseTheExactPolarRotation) {
  ModelBuilder builder;
  builder.settings().gravity_m_per_s2.setZero();
  builder.settings().exact_cluster_rotation = true;  // (the plain iteration is 0.2 mm off here)
  const auto bar = add_block(builder, {0.0, 0.0, 0.0}, 40, 2, 2, 0.005, 0.001);
  builder.add_cluster(bar, 0.5);
  const Model model = builder.build();
  State state = initial_state(model);
  Eigen::Matrix3d deformation;
  deformation << 1.1, 0.2, 0.0, -0.1, 0.9, 0.3, 0.05, 0.0, 1.2;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Eigen::Vector3d rest_centre = Eigen::Vector3d::Zero();
  for (const auto i : bar) rest_centre += model.rest_positions_m[static_cast<std::size_t>(i)] / 160.0;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  for (const auto i : bar) {
    const auto k = static_cast<std::size_t>(i);
    state.positions_m[k] = turn * deformation * (model.rest_positions_m[k] - rest_centre);
    centre += state.positions_m[k] / 160.0;
  }
  for (const auto i : bar) {
    const auto k = static_cast<std::size_t>(i);
    a += (state.positions_m[k] - centre) * (model.rest_positions_m[k] - rest_centre).transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d polar = svd.matrixU() * svd.matrixV().transpose();
  ASSERT_GT(polar.determinant(), 0.0);
  const std::vector<Eigen::Vector3d> start = state.positions_m;
  ASSERT_EQ(step(model, state), SolverStatus::ok) << state.failure;
  double worst = 0.0;
  for (const auto i : bar) {
    const auto k = static_cast<std::size_t>(i);
    const Eigen::Vector3d goal = polar * (model.rest_positions_m[k] - rest_centre) + centre;
    worst = std::max(worst, (state.positions_m[k] - (start[k] + 0.5 * (goal - start[k]))).norm());
  }
  EXPECT_LT(worst, 1e-12);  // m
}

TEST(SimClusters, SoftBlockReturnsToRestAfterASqueeze) {
  ModelBuilder builder;
  builder.settings().gravity_m_per_s2.setZero();
  builder.settings().substeps = 2;
  builder.settings().iterations = 3;
  builder.settings().damping_per_s = 2.0;
  const double spacing = 0.02;
  const auto block = add_block(builder, {0, 0, 0}, 8, 8, 8, spacing, 0.001);
  std::vector<Eigen::Vector3d> rest;
  for (const auto i : block) rest.push_back(builder.position(i));
  eti::geometry::ClusterOptions options;
  options.seed_spacing_m = 2.5 * spacing;
  options.member_radius_m = 3.2 * spacing;
  const auto clusters = eti::geometry::generate_clusters(rest, options);
  ASSERT_GT(clusters.size(), 8u);
  for (const auto& cluster : clusters) builder.add_cluster(cluster.members, 0.4);
  const Model model = builder.build();
  State state = initial_state(model);
  // Squeeze: the top half pressed down by up to 30 %, then released.
  for (auto& x : state.positions_m) x.y() = x.y() * (1.0 - 0.3 * x.y() / (7 * spacing));
  const double squeezed = rigid_fit_error(model.rest_positions_m, state.positions_m, block);
  ASSERT_GT(squeezed, 0.01);
  ASSERT_EQ(run(model, state, 180), SolverStatus::ok) << state.failure;
  const double recovered = rigid_fit_error(model.rest_positions_m, state.positions_m, block);
  EXPECT_LT(recovered, 1e-4);  // m, against 0.042 m squeezed; the block is 0.14 m across
  double kinetic = 0.0;
  for (std::size_t i = 0; i < model.particle_count(); ++i)
    kinetic += 0.5 * model.masses_kg[i] * state.velocities_m_per_s[i].squaredNorm();
  EXPECT_LT(kinetic, 1e-9);  // J: at rest
}

TEST(SimClusters, CollinearClusterIsRejectedWhenBuilt) {
  ModelBuilder builder;
  std::vector<std::int32_t> line;
  for (int i = 0; i < 4; ++i) line.push_back(builder.add_particle({0.1 * i, 0, 0}, 1.0));
  builder.add_cluster(line, 1.0);
  try {
    (void)builder.build();
    FAIL() << "collinear cluster accepted";
  } catch (const Error& error) {
    EXPECT_STREQ(error.what(), "cluster 0: its rest particles are collinear (shape matching is undefined)");
  }
}

TEST(SimClusters, CollapsedClusterFailsExplicitly) {
  ModelBuilder builder;
  builder.settings().gravity_m_per_s2.setZero();
  const auto block = add_block(builder, {0, 0, 0}, 2, 2, 2, 0.1, 1.0);
  builder.add_cluster(block, 0.5);
  const Model model = builder.build();
  State state = initial_state(model);
  for (auto& x : state.positions_m) x = Eigen::Vector3d(x.x(), 0.0, 0.0);  // squashed onto a line
  const std::vector<Eigen::Vector3d> before = state.positions_m;
  EXPECT_EQ(step(model, state), SolverStatus::degenerate_cluster);
  EXPECT_EQ(state.failure, "cluster 0 degenerated: its particles collapsed onto a line or a point (frame 0 substep 0)");
  EXPECT_EQ(state.positions_m, before);                             // nothing of the failed substep was committed
  EXPECT_EQ(step(model, state), SolverStatus::degenerate_cluster);  // a failed state stays failed
  EXPECT_EQ(state.frame, 0u);
}

TEST(SimClusters, ClusterCollapsedToAPointFailsExplicitlyUnderEitherPolicy) {
  // All 27 particles of a 3 x 3 x 3 block on one point, falling: no rotation is defined. Rounding of the centre
  // leaves A = sum w (p - c) r^T a few ulps from zero, not exactly zero, so the test is against the cluster's size.
  for (const auto policy : {InvertedClusterPolicy::fail, InvertedClusterPolicy::recover}) {
    ModelBuilder builder;
    builder.settings().inverted_clusters = policy;
    const auto block = add_block(builder, {0, 0, 0}, 3, 3, 3, 0.02, 0.01);
    builder.add_cluster(block, 1.0);
    const Model model = builder.build();
    State state = initial_state(model);
    for (auto& x : state.positions_m) x = Eigen::Vector3d(0.02, 0.02, 0.02);
    EXPECT_EQ(step(model, state), SolverStatus::degenerate_cluster);
    EXPECT_EQ(state.failure,
              "cluster 0 degenerated: its particles collapsed onto a line or a point (frame 0 substep 0)");
  }
}

TEST(SimClusters, InvertedClusterFailsOrRecoversAsDeclared) {
  for (const auto policy : {InvertedClusterPolicy::fail, InvertedClusterPolicy::recover}) {
    ModelBuilder builder;
    builder.settings().gravity_m_per_s2.setZero();
    builder.settings().iterations = 4;
    builder.settings().inverted_clusters = policy;
    const auto block = add_block(builder, {0, 0, 0}, 3, 3, 3, 0.1, 1.0);
    builder.add_cluster(block, 1.0);
    const Model model = builder.build();
    State state = initial_state(model);
    for (auto& x : state.positions_m) x.x() = -x.x();  // mirrored: inside out
    if (policy == InvertedClusterPolicy::fail) {
      EXPECT_EQ(step(model, state), SolverStatus::inverted_cluster);
      EXPECT_NE(state.failure.find("cluster 0 inverted"), std::string::npos);
    } else {
      ASSERT_EQ(run(model, state, 30), SolverStatus::ok);
      EXPECT_LT(rigid_fit_error(model.rest_positions_m, state.positions_m, block), 1e-9);  // turned right side out
    }
  }
}

TEST(SimClusters, ExplodingStateFailsExplicitly) {
  ModelBuilder builder;
  builder.settings().max_speed_m_per_s = 100.0;
  builder.add_particle({0, 0, 0}, 1.0, {}, {0, 150.0, 0});
  const Model model = builder.build();
  State state = initial_state(model);
  EXPECT_EQ(step(model, state), SolverStatus::exploding);
  EXPECT_NE(state.failure.find("particle 0 reached 150 m/s (limit 100 m/s)"), std::string::npos) << state.failure;
  EXPECT_EQ(state.positions_m[0], Eigen::Vector3d::Zero());
}
}  // namespace
}  // namespace eti::sim

namespace eti::sim {
namespace {
/// A 3 x 3 x 3 block hanging from its pinned top layer in one shape-matching cluster: how far its bottom centre
/// sags once settled, for a cluster stiffness and an iteration count.
double settled_sag(Stiffness stiffness, int iterations) {
  ModelBuilder builder;
  builder.settings().frame_dt_s = 1.0 / 60.0;
  builder.settings().substeps = 4;
  builder.settings().iterations = iterations;
  builder.settings().damping_per_s = 20.0;
  const auto block = testing::add_block(builder, {0, 0, 0}, 3, 3, 3, 0.02, 1e-3);
  for (const auto i : block)
    if (builder.position(i).y() > 0.03) builder.pin(i);
  builder.add_cluster(block, stiffness);
  const Model model = builder.build();
  State state = initial_state(model);
  EXPECT_EQ(testing::run(model, state, 240), SolverStatus::ok) << state.failure;
  const std::size_t bottom_centre = 4;  // (1, 0, 1)
  return model.rest_positions_m[bottom_centre].y() - state.positions_m[bottom_centre].y();
}

TEST(SimClusters, XpbdClusterStiffnessDoesNotDependOnIterations) {
  const double xpbd_1 = settled_sag(Stiffness::xpbd(0.5), 1);
  const double xpbd_8 = settled_sag(Stiffness::xpbd(0.5), 8);
  EXPECT_GT(xpbd_1, 1e-3);  // it does sag (millimetres)
  EXPECT_NEAR(xpbd_1 / xpbd_8, 1.0, 0.05);
  // The PBD alpha of the same cluster stiffens with the iteration count.
  const double pbd_1 = settled_sag(Stiffness::pbd(0.05), 1);
  const double pbd_8 = settled_sag(Stiffness::pbd(0.05), 8);
  EXPECT_GT(pbd_1 / pbd_8, 2.0);
  // Compliance 0 is rigid: the same as alpha = 1.
  EXPECT_NEAR(settled_sag(Stiffness::xpbd(0.0), 2), settled_sag(Stiffness::pbd(1.0), 2), 1e-12);
}
}  // namespace
}  // namespace eti::sim
namespace eti::sim {
namespace {
// A block held by a frame at one end face (kinematic members spanning a plane) and carried through a turn: the
// kinematic members weigh infinitely in the fit, so the rigid cluster's goals sit exactly on the held particles and
// the whole block follows the frame, gravity notwithstanding (weighted by mass, the fit's centre sagged with the
// free particles and the held particles' goals were off their pins).
// Worst |goal - position| of the block's rigid cluster over 60 frames with its x = 0 face held by a turning frame,
// and the worst distance of a particle from where the frame carries its rest position.
std::pair<double, double> carry_block_by_its_face(bool kinematic_weighed_by_mass) {
  ModelBuilder builder;
  const auto block = testing::add_block(builder, {0.0, 0.0, 0.0}, 6, 3, 3, 0.01, 0.01);
  const std::int32_t frame = builder.add_frame(Pose::identity());
  std::vector<std::int32_t> held;
  for (const auto i : block)
    if (builder.position(i).x() < 1e-9) {
      builder.bind_to_frame(i, frame);
      held.push_back(i);
    }
  builder.add_cluster(block, 1.0);
  if (kinematic_weighed_by_mass) builder.weigh_kinematic_members_by_mass(0);
  const Model model = builder.build();
  State state = initial_state(model);
  double worst_goal = 0.0, worst_follow = 0.0;
  for (int f = 1; f <= 60; ++f) {
    StepInputs inputs;
    Pose pose;
    pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.02 * f, Eigen::Vector3d(0.3, 1.0, 0.2).normalized()));
    pose.position = Eigen::Vector3d(0.001 * f, -0.0005 * f, 0.002 * f);
    inputs.frame_poses = {pose};
    if (step(model, state, inputs) != SolverStatus::ok) return {1.0, 1.0};
    worst_goal = std::max(worst_goal, state.residuals.cluster_max_goal_distance_m[0]);
    for (const auto i : block)
      worst_follow = std::max(worst_follow, (state.positions_m[static_cast<std::size_t>(i)] -
                                             pose.apply(model.rest_positions_m[static_cast<std::size_t>(i)]))
                                                .norm());
  }
  return {worst_goal, worst_follow};
}

TEST(SimClusters, KinematicMembersFixTheClusterFitWhereTheyAreHeld) {
  const auto [worst_goal, worst_follow] = carry_block_by_its_face(false);
  // m: every goal (the held ones included) is where its particle is, and the block is carried rigidly by its held
  // face (held by one frame, the fit is the frame's pose: rounding, 2e-17 m; the general fit's rotation iteration
  // allowed 0.9 nm at the plain iteration's cap).
  EXPECT_LT(worst_goal, 1e-8);
  EXPECT_LT(worst_follow, 1e-8);
  // Weighed by mass (the opt-out), the fit's centre follows the free particles as they fall: goals leave the pins.
  const auto [mass_goal, mass_follow] = carry_block_by_its_face(true);
  std::printf("held block: goals %.3g m off (kinematic weighed by mass: %.3g m), particles %.3g m (%.3g m)\n",
              worst_goal, mass_goal, worst_follow, mass_follow);
  EXPECT_GT(mass_goal, 1e-5);
  EXPECT_GT(mass_follow, 1e-5);
}

// A soft block hanging from its x = 0 face while the face turns and moves; the face bound to one frame, or split over
// two frames that move together. Returns the positions after 60 frames and the cluster's holding frame.
std::pair<std::vector<Eigen::Vector3d>, std::int32_t> swing_soft_block_by_its_face(int face_frames) {
  ModelBuilder builder;
  const auto block = testing::add_block(builder, {0.0, 0.0, 0.0}, 6, 3, 3, 0.01, 0.01);
  // Frames start turned and shifted, so the held fit's rotation in frame coordinates is not the identity.
  Pose start;
  start.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1.0, -0.5, 0.3).normalized()));
  start.position = Eigen::Vector3d(0.02, 0.01, -0.03);
  std::vector<std::int32_t> frames;
  for (int f = 0; f < face_frames; ++f) frames.push_back(builder.add_frame(start));
  std::size_t held = 0;
  for (const auto i : block)
    if (builder.position(i).x() < 1e-9) builder.bind_to_frame(i, frames[held++ % frames.size()]);
  builder.add_cluster(block, 0.3);
  const Model model = builder.build();
  State state = initial_state(model);
  for (int f = 1; f <= 60; ++f) {
    StepInputs inputs;
    Pose pose;
    pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.03 * f, Eigen::Vector3d(0.3, 1.0, 0.2).normalized()));
    pose.position = Eigen::Vector3d(0.001 * f, -0.0005 * f, 0.002 * f);
    inputs.frame_poses.assign(frames.size(), pose * start);
    EXPECT_EQ(step(model, state, inputs), SolverStatus::ok) << state.failure;
  }
  return {state.positions_m, model.clusters.holding_frames[0]};
}

// A cluster held by one frame takes its fit from the frame's pose (composed with a fit made at build) instead of
// fitting the held particles each iteration: the same motion as the general fit, which a face split over two frames
// still takes, to rounding.
TEST(SimClusters, AClusterHeldByOneFrameMovesAsTheGeneralFitMovesIt) {
  const auto [one_frame, holding_one] = swing_soft_block_by_its_face(1);
  const auto [two_frames, holding_two] = swing_soft_block_by_its_face(2);
  EXPECT_EQ(holding_one, 0);
  EXPECT_EQ(holding_two, -1);
  ASSERT_EQ(one_frame.size(), two_frames.size());
  double worst_m = 0.0, sag_m = 0.0;
  for (std::size_t i = 0; i < one_frame.size(); ++i) {
    worst_m = std::max(worst_m, (one_frame[i] - two_frames[i]).norm());
    sag_m = std::max(sag_m, std::abs(one_frame[i].z() - two_frames[0].z()));
  }
  std::printf("soft block held by one frame vs two: %.3g m apart (block spans %.3g m in z)\n", worst_m, sag_m);
  EXPECT_LT(worst_m, 1e-12);
  EXPECT_GT(sag_m, 0.03);  // it turned (the block spans 0.02 m in z at rest): not a comparison of resting blocks
}

// One held particle (a point: it fixes the centre, not the rotation): the fit pivots about it, so its goal is its
// own position, and a soft cluster swings about it like a pendulum instead of pulling it off its pin.
TEST(SimClusters, OneKinematicMemberIsThePivotOfTheFit) {
  ModelBuilder builder;
  const auto block = testing::add_block(builder, {0.0, 0.0, 0.0}, 3, 3, 3, 0.01, 0.01);
  builder.pin(block.front());
  builder.add_cluster(block, 1.0);
  const Model model = builder.build();
  ASSERT_EQ(model.clusters.kinematic_fixes_rotation[0], 0);
  State state = initial_state(model);
  ASSERT_EQ(testing::run(model, state, 30), SolverStatus::ok) << state.failure;
  EXPECT_LT(state.residuals.cluster_max_goal_distance_m[0], 1e-9);
  EXPECT_EQ(state.positions_m[static_cast<std::size_t>(block.front())], model.rest_positions_m[0]);
  // Swung down about the pin: the far corner fell (a rigid cluster under gravity, hinged at one corner).
  EXPECT_LT(state.positions_m[static_cast<std::size_t>(block.back())].z(),
            model.rest_positions_m[static_cast<std::size_t>(block.back())].z() - 0.002);
  EXPECT_LT(testing::rigid_fit_error(model.rest_positions_m, state.positions_m, block), 1e-9);
}
}  // namespace
}  // namespace eti::sim
