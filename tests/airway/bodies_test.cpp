// Bodies in the solver: skeleton limits, the tongue's attachment, soft tissue response to a capsule.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "airway_test_util.hpp"

namespace eti::airway {
namespace {
using testing::coarse_term_scene;
constexpr double kDeg = std::numbers::pi / 180.0;

double angle_between(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.orientation.conjugate() * b.orientation).angle();
}

TEST(AirwayBodies, HeadJawAndTableControlsRespectTheJointLimits) {
  const AirwayScene& scene = coarse_term_scene();
  const auto table = static_cast<std::size_t>(scene.frames.table);
  const auto head = static_cast<std::size_t>(scene.frames.head);
  const auto jaw = static_cast<std::size_t>(scene.frames.mandible);
  // Far beyond every range: neck 30 degrees, mandible 35 (seed 5.4.1), table the scene's 15.
  const std::vector<Pose> poses = skeleton_frame_poses(scene, {1.5, 1.5, 1.5});
  EXPECT_NEAR(angle_between(poses[table], poses[head]), 30.0 * kDeg, 1e-9);
  EXPECT_NEAR(angle_between(poses[head], poses[jaw]), 35.0 * kDeg, 1e-9);
  EXPECT_NEAR(angle_between(Pose::identity(), poses[table]), 15.0 * kDeg, 1e-9);
  const std::vector<Pose> below = skeleton_frame_poses(scene, {-1.0, -1.0, -1.0});
  EXPECT_NEAR(angle_between(below[table], below[head]), 0.0, 1e-9);
  EXPECT_NEAR(angle_between(below[head], below[jaw]), 0.0, 1e-9);
  EXPECT_NEAR(angle_between(Pose::identity(), below[table]), 15.0 * kDeg, 1e-9);
  // The neck pivot stays put under head elevation; the jaw hinge stays on the head.
  EXPECT_NEAR((poses[head].apply(Eigen::Vector3d::Zero()) - poses[table].apply(Eigen::Vector3d::Zero())).norm(), 0.0,
              1e-12);
  const Eigen::Vector3d hinge = scene.anatomy.landmarks.jaw_hinge_m;
  EXPECT_NEAR((poses[jaw].apply(hinge) - poses[head].apply(hinge)).norm(), 0.0, 1e-12);
  // Extension lifts the chin: the mouth moves cranially (+x).
  EXPECT_GT(poses[head].apply(scene.anatomy.landmarks.mouth_entry_m).x(),
            poses[table].apply(scene.anatomy.landmarks.mouth_entry_m).x());

  // Stepped: pinned tissue on the mandible lands exactly where the clamped jaw puts it.
  sim::State state = sim::initial_state(scene.model);
  ASSERT_TRUE(testing::run(scene, state, 10, [](int) {
    return std::pair{Controls{0.0, 1.5, 0.0}, InstrumentPoses{}};
  }));
  int checked = 0;
  for (const std::int32_t i : scene.bodies.pinned_tissue) {
    const auto k = static_cast<std::size_t>(i);
    const Eigen::Vector3d expected = state.frame_poses[jaw].apply(scene.model.rest_positions_m[k]);
    if ((state.positions_m[k] - scene.model.rest_positions_m[k]).norm() < 1e-6) continue;  // on the head or table
    EXPECT_NEAR((state.positions_m[k] - expected).norm(), 0.0, 1e-9);
    ++checked;
  }
  EXPECT_GT(checked, 20);
  EXPECT_NEAR(angle_between(state.frame_poses[head], state.frame_poses[jaw]), 35.0 * kDeg, 1e-9);
}

TEST(AirwayBodies, TongueStaysAttachedUnderGravityForTenSeconds) {
  const AirwayScene& scene = coarse_term_scene();
  sim::State state = sim::initial_state(scene.model);
  const std::vector<Eigen::Vector3d> rest = state.positions_m;
  double worst = 0.0;
  ASSERT_TRUE(testing::run(
      scene, state, 600,
      [](int) {
        return std::pair{Controls{}, InstrumentPoses{}};
      },
      [&](const sim::State& s) {
        worst =
            std::max(worst, testing::max_displacement(s, rest, scene.bodies.tongue.first, scene.bodies.tongue.count));
      }))
      << state.failure;
  std::printf("tongue max drift over 10 s: %.3f mm\n", 1e3 * worst);
  EXPECT_LT(worst, 0.001);
}
}  // namespace
}  // namespace eti::airway
