// The synthetic operator on the term-default ETI scene's landmarks: presets and parameter files, seeded determinism,
// device rates and time stamps, steering by the landmarks (blade tip at the epiglottis, ETT tip in the airway box),
// novice vs expert differing in the expected direction (longer trial, more blade insertions), and the tube steered by
// the observed tip.
#include "eti/recorder/synthetic_operator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "eti/common/error.hpp"
#include "eti/interaction/probes.hpp"
#include "eti/schema/scene.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using recorder::SensorSample;
using recorder::SyntheticOperator;

const airway::AirwayScene& term_scene() {
  static const airway::AirwayScene scene =
      airway::build_airway_scene(schema::parse_scene(schema::load_scene_text("term-default"), "term-default"));
  return scene;
}

std::vector<SensorSample> all_samples(SyntheticOperator& op) {
  std::vector<SensorSample> out;
  double t = 0;
  while (op.poll(t, out)) t += 1.0 / 60.0;
  return out;
}

bool inside(const airway::OrientedBox& box, const Eigen::Vector3d& p) {
  const Eigen::Vector3d local = box.pose.inverse_apply(p);
  return (local.cwiseAbs() - box.half_extents_m).maxCoeff() <= 0.0;
}

// Debounced runs of the blade tip inside the mouth (depth > 0), as features counts attempts (gaps < 1 s join).
int insertions(const recorder::OperatorScene& scene, SyntheticOperator& op, double* total_s) {
  const Eigen::Vector3d into = scene.landmarks.oral_axis.direction;
  int runs = 0;
  bool in = false;
  double last_in = -10;
  for (double t = 0; t <= op.plan().end_s; t += 1.0 / 60.0) {
    const auto pose = op.scope_pose(t);
    const bool now =
        interaction::insertion_depth_m(pose.apply(scene.blade_tip_local_m), scene.landmarks.mouth_entry_m, into) > 0.0;
    if (now && !in && t - last_in > 1.0) ++runs;
    if (now) last_in = t;
    in = now;
  }
  *total_s = op.plan().end_s;
  return runs;
}

TEST(SyntheticOperator, PresetsAndParameterFiles) {
  for (const char* name : {"novice", "intermediate", "expert"})
    EXPECT_NO_THROW(recorder::check_skill(recorder::operator_preset(name)));
  EXPECT_THROW(recorder::operator_preset("wizard"), Error);
  test::TempDir dir;
  const auto path = dir / "op.json";
  std::ofstream(path) << R"({"preset": "expert", "attempts": 2, "speed": 0.9})";
  const auto skill = recorder::read_operator_parameters(path);
  EXPECT_EQ(skill.attempts, 2);
  EXPECT_EQ(skill.speed, 0.9);
  EXPECT_EQ(skill.rocking_count, recorder::operator_preset("expert").rocking_count);
  std::ofstream(path) << R"({"preset": "expert", "wobble": 2})";
  EXPECT_THROW(recorder::read_operator_parameters(path), Error);
  std::ofstream(path) << R"({"scope_rate_hz": 500})";
  try {
    recorder::read_operator_parameters(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "operator parameters: scope_rate_hz must be in [75, 120] (EM tracker rates)");
  }
}

TEST(SyntheticOperator, DeterministicStreamsAtDeviceRates) {
  const auto skill = recorder::operator_preset("intermediate");
  const auto scene = recorder::make_operator_scene(term_scene(), skill);
  SyntheticOperator a(scene, skill, 7), b(scene, skill, 7), c(scene, skill, 8);
  const auto sa = all_samples(a), sb = all_samples(b), sc = all_samples(c);
  ASSERT_EQ(sa.size(), sb.size());
  for (size_t i = 0; i < sa.size(); ++i) {
    ASSERT_EQ(sa[i].position_m, sb[i].position_m) << i;
    ASSERT_EQ(sa[i].device_time_s, sb[i].device_time_s) << i;
  }
  size_t scope = 600;
  while (sa[scope].sensor != 0) ++scope;
  ASSERT_EQ(sc[scope].sensor, 0u);
  EXPECT_NE(sa[scope].position_m, sc[scope].position_m) << "another seed, another performance (tremor)";
  ASSERT_EQ(a.sensors().size(), 3u);
  EXPECT_EQ(a.sensors()[0].id, "scope_tracker");
  EXPECT_EQ(a.sensors()[2].activation_names.size(), 4u);
  std::vector<int> counts(3, 0);
  std::vector<double> last_device(3, -1);
  double last_receive = -1;
  for (const auto& s : sa) {
    ++counts[s.sensor];
    EXPECT_GT(s.device_time_s, last_device[s.sensor]);
    EXPECT_GE(s.receive_time_s, last_receive);
    last_device[s.sensor] = s.device_time_s;
    last_receive = s.receive_time_s;
  }
  const double end = a.plan().end_s;
  EXPECT_EQ(counts[0], static_cast<int>(std::floor(end * 120.0)) + 1);
  EXPECT_EQ(counts[2], static_cast<int>(std::floor(end * 90.0)) + 1);
}

TEST(SyntheticOperator, SteersByTheLandmarks) {
  auto skill = recorder::operator_preset("expert");
  skill.esophageal_miss_chance = 0.0;
  const auto scene = recorder::make_operator_scene(term_scene(), skill);
  SyntheticOperator op(scene, skill, 3);
  const auto& at = op.plan().attempts.back();
  const Eigen::Vector3d lifted_tip = op.scope_pose(at.search_s).apply(scene.blade_tip_local_m);
  // On the line of sight from the lips to the glottis the tip sits anterior to the epiglottis tip (lifting it).
  EXPECT_LT((lifted_tip - scene.landmarks.epiglottis_tip_m).norm(), 0.02) << "the blade tip lifts the epiglottis";
  EXPECT_GT(lifted_tip.z() - scene.landmarks.epiglottis_tip_m.z(), 0.005) << "anterior (up) of the epiglottis tip";
  const Eigen::Vector3d outside_tip = op.scope_pose(0.0).apply(scene.blade_tip_local_m);
  EXPECT_EQ(
      interaction::insertion_depth_m(outside_tip, scene.landmarks.mouth_entry_m, scene.landmarks.oral_axis.direction),
      0.0);
  const Eigen::Vector3d ett_tip = op.ett_pose(op.plan().ett_placed_s).apply({scene.ett_length_m, 0, 0});
  EXPECT_TRUE(inside(scene.landmarks.airway_box, ett_tip)) << ett_tip.transpose();
  EXPECT_FALSE(op.plan().esophageal);

  skill.esophageal_miss_chance = 1.0;
  SyntheticOperator miss(scene, skill, 3);
  EXPECT_TRUE(miss.plan().esophageal);
  EXPECT_TRUE(
      inside(scene.landmarks.esophagus_box, miss.ett_pose(miss.plan().ett_placed_s).apply({scene.ett_length_m, 0, 0})));
}

TEST(SyntheticOperator, NoviceTakesLongerWithMoreAttemptsThanExpert) {
  const auto novice_skill = recorder::operator_preset("novice");
  const auto expert_skill = recorder::operator_preset("expert");
  const auto novice_scene = recorder::make_operator_scene(term_scene(), novice_skill);
  const auto expert_scene = recorder::make_operator_scene(term_scene(), expert_skill);
  for (std::uint64_t seed : {1, 2, 3}) {
    SyntheticOperator novice(novice_scene, novice_skill, seed), expert(expert_scene, expert_skill, seed);
    double novice_s = 0, expert_s = 0;
    EXPECT_EQ(insertions(novice_scene, novice, &novice_s), 3) << seed;
    EXPECT_EQ(insertions(expert_scene, expert, &expert_s), 1) << seed;
    EXPECT_GT(novice_s, 2.0 * expert_s) << seed;
  }
}
}  // namespace
}  // namespace eti

namespace eti {
// The ETT is held outside the mouth and then pushed from that same point: the planned tip never moves faster than the
// peak speed of its strokes (a jump at the start of the insertion would be a tip-speed spike).
TEST(SyntheticOperator, EttTipMovesAtMostAtTheInsertionSpeed) {
  for (const char* preset : {"novice", "expert"}) {
    const recorder::OperatorSkill skill = recorder::operator_preset(preset);
    const SyntheticOperator op(recorder::make_operator_scene(term_scene(), skill), skill, 1);
    const double length_m = term_scene().ett->length_m;
    auto tip = [&](double t) {
      const geometry::Pose pose = op.ett_pose(t);
      return Eigen::Vector3d(pose.apply(Eigen::Vector3d(length_m, 0, 0)));
    };
    const double dt = 1e-3;
    double fastest = 0.0;
    for (double t = 0.0; t < op.plan().end_s; t += dt) fastest = std::max(fastest, (tip(t + dt) - tip(t)).norm() / dt);
    EXPECT_LE(fastest, skill.ett_speed_m_per_s * (1.0 + 1e-6)) << preset;
    EXPECT_GT(fastest, 0.99 * skill.ett_speed_m_per_s) << preset;
  }
}

// Steering by sight: during the insertion the connector moves by a tenth of the tip's sideways miss from the planned
// line, at most 0.2 mm a frame and 20 mm in all; the miss along the line, a frame before the insertion and a log
// without the tip probe change nothing.
TEST(SyntheticOperator, SteersTheTubeByTheObservedTip) {
  const recorder::OperatorSkill skill = recorder::operator_preset("expert");
  SyntheticOperator op(recorder::make_operator_scene(term_scene(), skill), skill, 1);
  const double start_s = op.plan().ett_start_s, placed_s = op.plan().ett_placed_s;
  const double t = 0.5 * (start_s + placed_s);
  const double length_m = term_scene().ett->length_m;
  const auto planned_tip = [&](double at_s) {
    return Eigen::Vector3d(op.ett_pose(at_s).apply(Eigen::Vector3d(length_m, 0, 0)));
  };
  const Eigen::Vector3d direction = op.ett_pose(t).orientation * Eigen::Vector3d::UnitX();
  Eigen::Vector3d sideways = direction.cross(Eigen::Vector3d::UnitY()).normalized();
  const std::vector<std::string> names{"gum_force_N", "ett_tip_position_m"};
  const auto observe = [&](double at_s, const Eigen::Vector3d& tip) {
    op.observe_frame(at_s, names, {{0.0}, {tip.x(), tip.y(), tip.z()}});
  };
  const Eigen::Vector3d before = op.ett_pose(t).position;
  observe(start_s - 0.1, planned_tip(start_s - 0.1) - 0.5e-3 * sideways);  // not yet inserting
  op.observe_frame(t, {"gum_force_N"}, {{0.0}});                           // no tip probe
  observe(t, planned_tip(t) + 5e-3 * direction);                           // ahead on the line: no sideways miss
  EXPECT_NEAR((op.ett_pose(t).position - before).norm(), 0.0, 1e-12);
  observe(t, planned_tip(t) - 1e-3 * sideways);  // 1 mm below the line: a tenth of it
  EXPECT_NEAR((op.ett_pose(t).position - before - 1e-4 * sideways).norm(), 0.0, 1e-12);
  observe(t, planned_tip(t) - 9e-3 * sideways);  // 9 mm off: at most 0.2 mm in one frame
  EXPECT_NEAR((op.ett_pose(t).position - before - 3e-4 * sideways).norm(), 0.0, 1e-12);
  for (int frame = 0; frame < 400; ++frame) observe(t, planned_tip(t) - 0.05 * sideways);
  EXPECT_NEAR((op.ett_pose(t).position - before).norm(), 0.02, 1e-12);  // the hand's reach
}
// An esophageal miss below the sniffing position goes through the esophageal entrance (the start of the esophagus
// box): the planned tip passes it, on a path longer than the straight line; in the sniffing position, and for every
// airway plan, the path stays the straight line to the box centre.
TEST(SyntheticOperator, EsophagealMissBelowTheSniffingPositionGoesThroughTheEntrance) {
  const auto plan_for = [](double head_deg) {
    recorder::OperatorSkill skill = recorder::operator_preset("novice");
    skill.esophageal_miss_chance = 1.0;
    skill.head_angle_deg = head_deg;
    return std::pair{recorder::make_operator_scene(term_scene(), skill), skill};
  };
  const double length_m = term_scene().ett->length_m;
  for (double head_deg : {6.0, 30.0}) {
    const auto [scene, skill] = plan_for(head_deg);
    SyntheticOperator op(scene, skill, 1);
    ASSERT_TRUE(op.plan().esophageal);
    const auto& box = scene.landmarks.esophagus_box;
    const Eigen::Vector3d entrance = box.entry_m();
    const auto planned_tip = [&](double at_s) {
      return Eigen::Vector3d(op.ett_pose(at_s).apply(Eigen::Vector3d(length_m, 0, 0)));
    };
    // The closest the planned tip comes to the entrance, sampled at 1 ms.
    double closest_m = 1.0;
    for (double t = op.plan().ett_start_s; t <= op.plan().ett_placed_s; t += 1e-3)
      closest_m = std::min(closest_m, (planned_tip(t) - entrance).norm());
    EXPECT_NEAR((planned_tip(op.plan().ett_placed_s) - box.pose.position).norm(), 0.0, 1e-9) << head_deg;
    // The planned tip's path, summed over 1-ms steps (it moves monotonically along the path's legs).
    const Eigen::Vector3d start = planned_tip(op.plan().ett_start_s);
    double path_m = 0.0;
    for (double t = op.plan().ett_start_s; t < op.plan().ett_placed_s; t += 1e-3)
      path_m += (planned_tip(std::min(t + 1e-3, op.plan().ett_placed_s)) - planned_tip(t)).norm();
    const double straight_m = (box.pose.position - start).norm();
    if (head_deg < 24.0) {
      EXPECT_LT(closest_m, 1e-4) << head_deg;
      EXPECT_GT(path_m, straight_m + 1e-6);
    } else {
      EXPECT_NEAR(path_m, straight_m, 1e-9);
    }
  }
}
}  // namespace eti

namespace eti {
namespace {
// The look after the push: a tube seen outside the airway box is pulled back to where it started, at twice the
// peak speed of the strokes, and pushed again along the same line in the same strokes; the blade stays meanwhile and
// the plan ends later by as much. A tube in the airway, an esophageal miss or no retries left change nothing.
TEST(SyntheticOperator, PullsBackAndPushesAgainATubeSeenToMissTheTrachea) {
  recorder::OperatorSkill skill = recorder::operator_preset("expert");
  skill.esophageal_miss_chance = 0.0;
  skill.wander_rad = 0.0;  // the blade held still while the tube goes in again
  const auto scene = recorder::make_operator_scene(term_scene(), skill);
  const double length_m = scene.ett_length_m;
  const std::vector<std::string> names{"ett_in_airway", "ett_tip_position_m"};
  const auto look = [&](SyntheticOperator& op, double at_s, double in_airway, const Eigen::Vector3d& tip) {
    op.observe_frame(at_s, names, {{in_airway}, {tip.x(), tip.y(), tip.z()}});
  };
  const auto planned_tip = [&](const SyntheticOperator& op, double at_s) {
    return Eigen::Vector3d(op.ett_pose(at_s).apply(Eigen::Vector3d(length_m, 0, 0)));
  };

  SyntheticOperator placed(scene, skill, 1);
  const recorder::OperatorPlan first_plan = placed.plan();
  ASSERT_EQ(first_plan.tube_passes.size(), 1u);
  const double check_s = first_plan.ett_placed_s + 0.3;
  look(placed, check_s, 1.0, planned_tip(placed, check_s));        // in the trachea: done
  look(placed, check_s + 0.1, 0.0, planned_tip(placed, check_s));  // (looked already)
  EXPECT_EQ(placed.plan().tube_passes.size(), 1u);
  EXPECT_EQ(placed.plan().end_s, first_plan.end_s);
  const Eigen::Vector3d start = planned_tip(placed, 0.0);  // held outside the mouth (nothing steered)

  SyntheticOperator missed(scene, skill, 1);
  const Eigen::Vector3d target = planned_tip(missed, first_plan.ett_placed_s);
  look(missed, check_s - 0.01, 0.0, target);  // too early to look
  EXPECT_EQ(missed.plan().tube_passes.size(), 1u);
  const Eigen::Vector3d direction = missed.ett_pose(check_s).orientation * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d sideways = direction.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d caught = target + 0.006 * sideways - 0.004 * direction;  // 6 mm aside, 4 mm short
  const Eigen::Vector3d steer_before = missed.ett_pose(check_s).position;
  look(missed, check_s, 0.0, caught);
  const Eigen::Vector3d steer_m = missed.ett_pose(check_s).position - steer_before;  // this frame's steering
  const recorder::OperatorPlan& plan = missed.plan();
  ASSERT_EQ(plan.tube_passes.size(), 2u);
  const double path_m = (target - start).norm();
  const double pull_s = path_m / (2.0 * skill.ett_speed_m_per_s);
  EXPECT_NEAR(plan.tube_passes[1].start_s, check_s + pull_s + 0.5, 1e-9);
  // The same strokes and pauses as the first push.
  EXPECT_NEAR(plan.tube_passes[1].placed_s - plan.tube_passes[1].start_s,
              first_plan.tube_passes[0].placed_s - first_plan.tube_passes[0].start_s, 1e-9);
  const double later_s = plan.tube_passes[1].placed_s - first_plan.ett_placed_s;
  EXPECT_NEAR(plan.end_s, first_plan.end_s + later_s, 1e-9);
  EXPECT_NEAR(plan.attempts.back().withdraw_s, first_plan.attempts.back().withdraw_s + later_s, 1e-9);
  EXPECT_NEAR(plan.ett_placed_s, plan.tube_passes[1].placed_s, 1e-12);
  // Halfway back, back at the start, and at the end of the second push, at the same target.
  EXPECT_NEAR((planned_tip(missed, check_s + 0.5 * pull_s) - steer_m - 0.5 * (target + start)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((planned_tip(missed, plan.tube_passes[1].start_s) - steer_m - start).norm(), 0.0, 1e-9);
  EXPECT_NEAR((planned_tip(missed, plan.tube_passes[1].placed_s) - steer_m - target).norm(), 0.0, 1e-9);
  // The blade holds still until the new withdrawal time.
  const double blade_still_s = plan.attempts.back().withdraw_s - 0.01;
  EXPECT_NEAR((missed.scope_pose(blade_still_s).position - missed.scope_pose(check_s).position).norm(), 0.0, 1e-12);
  // One retry (the expert preset's): the second look changes nothing.
  look(missed, plan.tube_passes[1].placed_s + 0.3, 0.0, caught);
  EXPECT_EQ(missed.plan().tube_passes.size(), 2u);

  skill.tube_retries = 0;
  SyntheticOperator no_retry(scene, skill, 1);
  look(no_retry, check_s, 0.0, caught);
  EXPECT_EQ(no_retry.plan().tube_passes.size(), 1u);
  skill.tube_retries = 1;
  skill.esophageal_miss_chance = 1.0;
  SyntheticOperator esophageal(scene, skill, 1);
  look(esophageal, esophageal.plan().ett_placed_s + 0.3, 0.0, caught);
  EXPECT_EQ(esophageal.plan().tube_passes.size(), 1u);  // unnoticed
}
}  // namespace
}  // namespace eti

namespace eti {
namespace {
double mean_of(const std::vector<double>& v) {
  double sum = 0.0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}
double sd_of(const std::vector<double>& v) {
  const double m = mean_of(v);
  double sum = 0.0;
  for (double x : v) sum += (x - m) * (x - m);
  return std::sqrt(sum / static_cast<double>(v.size() - 1));
}

// A subject drawn from a seed: the same seed gives the same subject, style_spread 0 gives the preset itself, and over
// 400 seeds the head angle and the view sought spread as the seed's expert subjects' (table 5.5, condition (2):
// head angle 18.0 +- 7.57 deg; glottic opening SD 13-15 %), the gum loading as its force's (CV 0.6-0.8).
TEST(SubjectSkill, SeedsDrawSubjectsThatSpreadAsTheSeedsSubjects) {
  const recorder::OperatorSkill expert = recorder::operator_preset("expert");
  EXPECT_EQ(recorder::subject_skill(expert, 3).head_angle_deg, recorder::subject_skill(expert, 3).head_angle_deg);
  EXPECT_NE(recorder::subject_skill(expert, 3).head_angle_deg, recorder::subject_skill(expert, 4).head_angle_deg);
  recorder::OperatorSkill fixed = expert;
  fixed.style_spread = 0.0;
  EXPECT_EQ(recorder::subject_skill(fixed, 3).head_angle_deg, expert.head_angle_deg);
  EXPECT_EQ(recorder::subject_skill(fixed, 3).gum_pivot, expert.gum_pivot);
  std::vector<double> head, view, gum;
  for (std::uint64_t seed = 1; seed <= 400; ++seed) {
    const recorder::OperatorSkill s = recorder::subject_skill(expert, seed);
    EXPECT_NO_THROW(recorder::check_skill(s));
    head.push_back(s.head_angle_deg);
    view.push_back(s.glottic_view);
    gum.push_back(s.gum_pivot);
  }
  EXPECT_NEAR(mean_of(head), 18.0, 1.0);
  EXPECT_GT(sd_of(head), 6.5);  // clamped to [0, 30]: a little under 7.6
  EXPECT_LT(sd_of(head), 8.0);
  EXPECT_NEAR(mean_of(view), 0.7, 0.02);
  EXPECT_NEAR(sd_of(view), 0.13, 0.015);
  EXPECT_GT(sd_of(gum) / mean_of(gum), 0.55);
  EXPECT_LT(sd_of(gum) / mean_of(gum), 0.9);
}

// The view by sight: while the view is held, the aim moves by 6 % of the view's error per observed frame (a view
// seen too small raises the light toward the anterior commissure, too large lowers it); during the rocking, before
// the search and without the probe nothing changes.
TEST(SyntheticOperator, HoldsTheViewBySight) {
  recorder::OperatorSkill skill = recorder::operator_preset("expert");
  skill.wander_rad = 0.0;
  skill.slips_per_attempt = 0.0;
  const airway::AirwayScene& scene = term_scene();
  const recorder::OperatorScene view = recorder::make_operator_scene(scene, skill);
  SyntheticOperator op(view, skill, 1);
  const auto& at = op.plan().attempts.back();
  const auto opening = [&](double t) {
    const auto& g = view.landmarks.glottis_points_m;
    const geometry::Pose light = op.scope_pose(t) * scene.laryngoscope->tip_camera;
    return interaction::glottic_opening_fraction({g[0], g[1], 0.5 * (g[1] + g[2])}, light.position,
                                                 light.rotate(Eigen::Vector3d::UnitX()).normalized());
  };
  const double t = at.hold_s;
  const auto observe = [&](double at_s, double seen) { op.observe_frame(at_s, {"glottic_opening_frac"}, {{seen}}); };
  ASSERT_NEAR(opening(t), skill.glottic_view, 1e-9);
  observe(at.insert_s + 0.1, 0.0);                // still inserting
  observe(at.search_s + 0.1, 0.0);                // the aim rising
  op.observe_frame(t, {"gum_force_N"}, {{1.0}});  // no view probe
  EXPECT_NEAR(opening(t), skill.glottic_view, 1e-9);
  observe(t, skill.glottic_view - 0.5);  // half the glottis too little
  EXPECT_NEAR(opening(t), skill.glottic_view + 0.06 * 0.5, 1e-9);
  observe(t, 1.0);  // all of it: too much
  EXPECT_NEAR(opening(t), skill.glottic_view + 0.03 - 0.06 * (1.0 - skill.glottic_view), 1e-9);
}
}  // namespace
}  // namespace eti
