// The laryngoscope blade's capsules push the tongue, which recovers after release.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "../../sim/airway/src/anatomy_layout.hpp"
#include "airway_test_util.hpp"

namespace eti::airway {
namespace {
using Eigen::Vector3d;
using testing::coarse_term_scene;

TEST(AirwayInstruments, BladePushesTheTongueOneCentimetreAndItRecovers) {
  const AirwayScene& scene = coarse_term_scene();
  const detail::AnatomyLayout& layout = *scene.anatomy.layout;
  const LaryngoscopeGeometry& blade = *scene.laryngoscope;
  const Vector3d u = layout.oral_direction, c = layout.oral_caudal;
  // Blade along the oral axis, underside (-z) facing the tongue; the distal capsule 1 mm above the dorsum.
  Eigen::Matrix3d axes;
  axes << u, (-c).cross(u), -c;
  Pose start;
  start.orientation = Eigen::Quaterniond(axes);
  const PlacedCapsule& distal = blade.capsules[2];
  const Vector3d dorsum = layout.tongue.center_m - layout.tongue.semi_axes_m.z() * c;
  start.position = dorsum - (distal.capsule.radius_m + 0.001) * c - start.orientation * distal.local_pose.position;
  const Pose parked = scene.model.initial_frame_poses[static_cast<std::size_t>(scene.frames.laryngoscope)];

  sim::State state = sim::initial_state(scene.model);
  const auto hold = [&](const Pose& pose) {
    return [pose](int) {
      InstrumentPoses tools;
      tools.laryngoscope = pose;
      return std::pair{Controls{}, tools};
    };
  };
  ASSERT_TRUE(testing::run(scene, state, 60, hold(parked))) << state.failure;
  const std::vector<Vector3d> before = state.positions_m;
  ASSERT_TRUE(testing::run(scene, state, 1, hold(start))) << state.failure;
  const double push_m = 0.01;
  ASSERT_TRUE(testing::run(scene, state, 60, [&](int f) {
    Pose pose = start;
    pose.position += std::min(1.0, (f + 1) / 40.0) * push_m * c;
    return hold(pose)(f);
  })) << state.failure;
  const double pushed = testing::max_displacement(state, before, scene.bodies.tongue.first, scene.bodies.tongue.count);
  std::printf("tongue displaced %.2f mm by a 10 mm push\n", 1e3 * pushed);
  EXPECT_GT(pushed, 0.005) << "a 1 cm push moves the tongue by more than 5 mm";
  ASSERT_TRUE(testing::run(scene, state, 40, [&](int f) {
    Pose pose = start;
    pose.position += std::max(0.0, 1.0 - (f + 1) / 30.0) * push_m * c;
    return hold(pose)(f);
  })) << state.failure;
  ASSERT_TRUE(testing::run(scene, state, 180, hold(parked))) << state.failure;
  const double left = testing::max_displacement(state, before, scene.bodies.tongue.first, scene.bodies.tongue.count);
  std::printf("tongue 3 s after release: %.4f mm from where it was\n", 1e3 * left);
  EXPECT_LT(left, 0.001);
}

}  // namespace
}  // namespace eti::airway
