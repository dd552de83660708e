// The ETT pushed along scripted paths in the sniffing position ends where the scene's own outcome boxes say.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "airway_test_util.hpp"

namespace eti::airway {
namespace {
using Eigen::Vector3d;

constexpr double kMaxSteer_m = 0.02;

struct PushResult {
  TubeOutcome outcome = TubeOutcome::outside;
  double tip_to_target_m = 0.0;
  double worst_sag_m = 0.0;          // largest distance of a ring centre from the connector's line while pushing
  double worst_strain = 0.0;         // largest |L / L0 - 1| of the tube's centre line while pushing
  double worst_steer_m = 0.0;        // largest sideways offset the hand gave the connector
  double tip_below_glottis_m = 0.0;  // caudal distance of the tip past the glottis centre (table frame)
  bool solver_ok = false;
};

// Head extended (sniffing position, unless `head_deg` says otherwise) and the jaw open; the tip is driven at 5 cm/s
// along the straight line from 5 mm outside the lips to the target box's centre (or first to the esophageal
// entrance, the start of the esophagus box, with `via_entrance`; the hand pivots the tube about the lips), then held
// for a quarter of a second. The tube is a 12 cm cantilever held at its connector: its tip sags 5-9 mm under its own
// weight, so the hand steers as an operator does by sight, moving the connector sideways (integral control on the
// tip's distance from the line, at most 20 mm).
PushResult push_ett_toward(const AirwayScene& scene, bool airway, double head_deg = 30.0, bool via_entrance = false) {
  const Controls controls{head_deg * std::numbers::pi / 180.0, scene.limits.jaw_opening.max_rad, 0.0};
  sim::State state = sim::initial_state(scene.model);
  PushResult result;
  const auto still = [&](int) { return std::pair{controls, InstrumentPoses{}}; };
  if (!testing::run(scene, state, 30, still)) return result;
  const Landmarks marks = current_landmarks(scene, state);
  const Vector3d target = airway ? marks.airway_box.pose.position : marks.esophagus_box.pose.position;
  const Vector3d direction = (target - marks.mouth_entry_m).normalized();
  const Vector3d start_tip = marks.mouth_entry_m - 0.005 * direction;
  std::vector<Vector3d> path{start_tip};
  if (via_entrance) path.push_back(marks.esophagus_box.entry_m());
  path.push_back(target);
  double travel_m = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) travel_m += (path[i] - path[i - 1]).norm();
  const auto planned_tip = [&](double advanced_m) {
    double left = std::clamp(advanced_m, 0.0, travel_m);
    for (std::size_t i = 1; i < path.size(); ++i) {
      const double leg = (path[i] - path[i - 1]).norm();
      if (left <= leg || i + 1 == path.size()) return Vector3d(path[i - 1] + (path[i] - path[i - 1]) * (left / leg));
      left -= leg;
    }
    return path.back();
  };
  // The hand pivots the tube about the lips: the connector is on the line from the start through the planned tip.
  const auto axis_at = [&](double advanced_m) {
    const Vector3d along = planned_tip(advanced_m) - (start_tip - 0.01 * direction);
    return Vector3d(along.normalized());
  };
  const int rings = scene.bodies.ett.count / 3;
  const double tube_m = (rings - 1) * scene.ett->particle_spacing_m;
  const double per_frame_m = 0.05 * scene.model.settings.frame_dt_s;
  const int push_frames = static_cast<int>(std::ceil(travel_m / per_frame_m));
  Vector3d steer = Vector3d::Zero();
  const auto connector_at = [&](double advanced_m) {
    Pose pose;
    const Vector3d axis = axis_at(advanced_m);
    pose.orientation = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitX(), axis);
    pose.position = planned_tip(advanced_m) - tube_m * axis + steer;
    return pose;
  };
  const auto ring_centre = [&](const std::vector<Vector3d>& positions, std::int32_t r) {
    Vector3d centre = Vector3d::Zero();
    for (int k = 0; k < 3; ++k) centre += positions[static_cast<std::size_t>(scene.bodies.ett.first + 3 * r + k)];
    return Vector3d(centre / 3.0);
  };
  const auto centre_line_m = [&](const std::vector<Vector3d>& positions) {
    double length = 0.0;
    for (std::int32_t r = 0; r + 1 < rings; ++r)
      length += (ring_centre(positions, r + 1) - ring_centre(positions, r)).norm();
    return length;
  };
  const double rest_length_m = centre_line_m(scene.model.rest_positions_m);
  int frame = 0;
  const auto drive = [&](int f) {
    frame = std::min(f + 1, push_frames);
    InstrumentPoses tools;
    tools.ett_connector = connector_at(frame * per_frame_m);
    return std::pair{controls, tools};
  };
  place_ett(scene, state, connector_at(0.0));  // in the hand, outside the lips
  const auto after_each = [&](const sim::State& s) {
    const Pose connector = s.frame_poses[static_cast<std::size_t>(scene.frames.ett_connector)];
    for (std::int32_t r = 0; r < rings; ++r) {
      const Vector3d local = connector.inverse_apply(ring_centre(s.positions_m, r));
      result.worst_sag_m = std::max(result.worst_sag_m, std::hypot(local.y(), local.z()));
    }
    result.worst_strain = std::max(result.worst_strain, std::abs(centre_line_m(s.positions_m) / rest_length_m - 1.0));
    // The hand: the tip's sideways distance from where it should be on the line, integrated.
    const Vector3d wanted = planned_tip(frame * per_frame_m);
    const Vector3d axis = axis_at(frame * per_frame_m);
    Vector3d miss = wanted - ett_tip(scene, s);
    miss -= miss.dot(axis) * axis;
    Vector3d change = 0.1 * miss;  // at most 0.2 mm a frame (12 mm/s): a hand, not a jolt
    if (change.norm() > 2e-4) change *= 2e-4 / change.norm();
    steer += change;
    if (steer.norm() > kMaxSteer_m) steer *= kMaxSteer_m / steer.norm();
    result.worst_steer_m = std::max(result.worst_steer_m, steer.norm());
  };
  if (!testing::run(scene, state, push_frames + 15, drive, after_each)) return result;
  result.solver_ok = true;
  result.outcome = ett_outcome(scene, state);
  result.tip_to_target_m = (ett_tip(scene, state) - target).norm();
  const Pose& table = state.frame_poses[static_cast<std::size_t>(scene.frames.table)];
  result.tip_below_glottis_m = marks.glottis_center_m.x() - table.inverse_apply(ett_tip(scene, state)).x();
  return result;
}

void print(const char* name, const PushResult& r) {
  std::printf(
      "%s push: outcome %s, tip %.2f mm from the box centre, %.2f mm below the glottis; worst sag %.2f mm, "
      "strain %.2e, steer %.2f mm\n",
      name, outcome_name(r.outcome), 1e3 * r.tip_to_target_m, 1e3 * r.tip_below_glottis_m, 1e3 * r.worst_sag_m,
      r.worst_strain, 1e3 * r.worst_steer_m);
}

TEST(AirwayEtt, PushedAlongTheAirwayAxisTheTubeEndsInTheTrachea) {
  const PushResult result = push_ett_toward(testing::coarse_term_scene(), true);
  ASSERT_TRUE(result.solver_ok);
  print("airway", result);
  EXPECT_EQ(result.outcome, TubeOutcome::airway);
  EXPECT_LT(result.tip_to_target_m, 0.004);
  EXPECT_GT(result.tip_below_glottis_m, 0.005);
  EXPECT_LT(result.worst_strain, 0.05);
}

TEST(AirwayEtt, PushedAlongTheEsophagealPathTheTubeEndsInTheEsophagus) {
  const PushResult result = push_ett_toward(testing::coarse_term_scene(), false);
  ASSERT_TRUE(result.solver_ok);
  print("esophageal", result);
  EXPECT_EQ(result.outcome, TubeOutcome::esophagus);
  EXPECT_LT(result.tip_to_target_m, 0.004);
  EXPECT_LT(result.worst_strain, 0.05);
}

// Around a patient's airway lumen (here the preset's own, exported and read back) the tube finds the same ways.
TEST(AirwayEtt, InAPatientLumensTissueTheTubeEndsInTheTracheaOrTheEsophagus) {
  const PushResult airway = push_ett_toward(testing::coarse_term_lumen_scene(), true);
  const PushResult esophageal = push_ett_toward(testing::coarse_term_lumen_scene(), false);
  ASSERT_TRUE(airway.solver_ok);
  ASSERT_TRUE(esophageal.solver_ok);
  print("patient lumen, airway", airway);
  print("patient lumen, esophageal", esophageal);
  EXPECT_EQ(airway.outcome, TubeOutcome::airway);
  EXPECT_LT(airway.tip_to_target_m, 0.004);
  EXPECT_GT(airway.tip_below_glottis_m, 0.005);
  EXPECT_EQ(esophageal.outcome, TubeOutcome::esophagus);
  EXPECT_LT(esophageal.tip_to_target_m, 0.004);
  EXPECT_LT(std::max(airway.worst_strain, esophageal.worst_strain), 0.05);
}

// At a novice's head angle (6 degrees) a tube pushed straight toward the esophagus stops on the posterior
// pharyngeal wall; through the esophageal entrance (the synthetic operator's path for an esophageal miss below the
// sniffing position) it arrives. Measured at 6 / 12 / 18 degrees: straight 18.5 / 11.8 / 7.7 mm short, through the
// entrance 4.0 / 3.3 / 3.0 mm from the box centre; at 30 degrees straight arrives (above).
TEST(AirwayEtt, PushedThroughTheEsophagealEntranceAtANovicesHeadAngleTheTubeEndsInTheEsophagus) {
  const PushResult straight = push_ett_toward(testing::coarse_term_scene(), false, 6.0, false);
  const PushResult through_entrance = push_ett_toward(testing::coarse_term_scene(), false, 6.0, true);
  ASSERT_TRUE(straight.solver_ok);
  ASSERT_TRUE(through_entrance.solver_ok);
  print("esophageal straight, head 6 deg,", straight);
  print("esophageal through the entrance, head 6 deg,", through_entrance);
  EXPECT_NE(straight.outcome, TubeOutcome::esophagus);
  EXPECT_GT(straight.tip_to_target_m, 0.01);
  EXPECT_EQ(through_entrance.outcome, TubeOutcome::esophagus);
  EXPECT_LT(through_entrance.tip_to_target_m, 0.005);
  EXPECT_LT(through_entrance.worst_strain, 0.05);
}
}  // namespace
}  // namespace eti::airway
namespace eti::airway {
namespace {
// Held horizontally by its connector, clear of the patient, the tube sags under its weight as a cantilever of the
// real E I: w L^4 / (8 E I) at the tip (w weight per length, L the free length past the connector rings).
TEST(AirwayEtt, HeldByItsConnectorTheTubeSagsLikeTheRealTube) {
  const AirwayScene& scene = testing::coarse_term_scene();
  const EttGeometry& ett = *scene.ett;
  sim::State state = sim::initial_state(scene.model);
  Pose held;
  held.position = Vector3d(0.0, 0.0, 0.3);
  place_ett(scene, state, held);
  InstrumentPoses tools;
  tools.ett_connector = held;
  std::vector<double> tip_z;
  ASSERT_TRUE(testing::run(
      scene, state, 60,
      [&](int) {
        return std::pair{Controls{}, tools};
      },
      [&](const sim::State& s) { tip_z.push_back(ett_tip(scene, s).z()); }));
  const double free_length = ett.length_m - ett.particle_spacing_m * (ett.connector_particles / 3 - 1);
  const double weight_per_length = ett.mass_per_length_kg_per_m * 9.81;
  const double expected =
      weight_per_length * std::pow(free_length, 4) / (8.0 * ett.youngs_modulus_Pa * ett.second_moment_m4);
  const double sag = held.position.z() - tip_z.back();
  std::printf("cantilever tip sag %.2f mm after 1 s (analytic %.2f mm), at 0.5 s %.2f mm\n", 1e3 * sag, 1e3 * expected,
              1e3 * (held.position.z() - tip_z[29]));
  EXPECT_GT(sag, 0.5 * expected);
  EXPECT_LT(sag, 2.0 * expected);
}
}  // namespace
}  // namespace eti::airway
