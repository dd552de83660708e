#include "eti/recorder/synthetic_operator.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <utility>

#include "eti/common/error.hpp"
#include "eti/interaction/probes.hpp"
#include "eti/interaction/segment_triangle.hpp"

namespace eti::recorder {
namespace {
using eti::geometry::Pose;
constexpr double kPi = std::numbers::pi;
constexpr double kHandRate_hz = 90.0;  // hand controller
constexpr double kLatency_s = 0.003;   // device to host
constexpr double kClockDrift = 20e-6;  // device clocks run 20 ppm fast

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}
double min_jerk(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10 - 15 * x + 6 * x * x);
}
double bump(double u) { return u <= 0.0 || u >= 1.0 ? 0.0 : std::pow(std::sin(std::numbers::pi * u), 2); }
// A slip: off the epiglottis in the first third, back under it in the rest.
double slip_shape(double u) {
  if (u <= 0.0 || u >= 1.0) return 0.0;
  return u < 1.0 / 3.0 ? smoothstep(3.0 * u) : 1.0 - smoothstep(1.5 * (u - 1.0 / 3.0));
}
Eigen::Vector3d lerp(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double u) {
  return a + (b - a) * smoothstep(u);
}
double phase(double t, double start, double end) { return end > start ? (t - start) / (end - start) : 1.0; }

constexpr double kEttHeldOutside_m = 0.09;  // the tube tip's distance outside the mouth before the insertion
// Steering the tube by sight (per observed frame): a tenth of the tip's sideways miss, at most 0.2 mm a frame
// (12 mm/s at 60 Hz: a hand, not a jolt), at most 20 mm in all.
constexpr double kEttSteerGain = 0.1;
constexpr double kEttSteerStep_m = 2e-4;
constexpr double kEttSteerMax_m = 0.02;
// Below this head angle a tube pushed straight from the lips toward the esophagus stops on the posterior pharyngeal
// wall (term-coarse: 18.5 / 11.8 / 7.7 mm short at 6 / 12 / 18 degrees; it arrives at 30), so an esophageal miss
// follows the pharynx to the esophageal entrance first (then 4.0 / 3.3 / 3.0 mm from the box centre;
// tests/airway/ett_path_test.cpp).
constexpr double kStraightToEsophagusHead_rad = 24.0 * kPi / 180.0;
// The laryngoscopy at speed 1 (durations scale with 1 / speed): lips to the deepest point and back under the
// epiglottis (70 % of it going in), the lift onto the view, one yaw rocking cycle, a reposition, a slip, how long a
// failed attempt holds its partial view before giving up, the withdrawal, the pause before the next attempt.
constexpr double kInsert_s = 2.6, kDeepShare = 0.7, kLift_s = 1.2, kRockCycle_s = 0.7, kReposition_s = 1.6;
constexpr double kSlip_s = 0.9, kFailedHold_s = 2.5, kWithdraw_s = 1.5, kAttemptPause_s = 2.0, kEntryLead_s = 0.5;
// The blade enters 4 mm right of the midline turned 8 degrees toward it; a reposition drops the aim by 7 degrees
// and eases the blade back 3 mm; a slip draws the tip back 6 mm, off the epiglottis.
constexpr double kEntryOffset_m = 0.004, kEntryYaw_rad = 0.14;
constexpr double kRepositionDrop_rad = 0.12, kRepositionBack_m = 0.003, kSlipDrop_rad = 0.05, kSlipBack_m = 0.006;
// The view by sight: per observed frame the aim moves by 6 % of the view's error (about 0.3 s to settle at 60 Hz), at
// most 1.5 of the glottis' length (the gum ridge, holding the blade, turns its light up by about one).
constexpr double kViewGain = 0.06, kViewCorrectionMax = 1.5;
// The gums as the fulcrum: the shaft pressed gum_pivot * 6 mm into the ridge, built over 6 s once the view is found
// (slowly enough for the view to be held by sight meanwhile); the line of sight raised from the mouth's centre at
// most 1.5x the way to the gum landmark for it.
constexpr double kPressBuild_s = 6.0, kGumPressMax_m = 0.006;
constexpr double kRaiseMax = 1.5;
// The lift ends with the light 0.3 of the glottis' length below its posterior end; the aim then rises to the view
// sought in 0.8 s.
constexpr double kLiftAim = -0.3, kRise_s = 0.8;
// The wander in pitch is a quarter of that in yaw: a turn of the blade about the gums by 1 degree moves the view by
// about a fifth of the glottis, which the operator holds still.
constexpr double kPitchWanderShare = 0.25;
// Tube strokes are minimum-jerk moves (peak speed 1.875x their mean), 0.9 s apart at speed 1.
constexpr double kMinJerkPeakFactor = 1.875, kStrokePause_s = 0.9;
constexpr double kEttPassSpeed = 0.15;
constexpr double kEttBesideBlade_m = 0.007;
// The look after a push (it has to come before the blade is withdrawn, 1 s after the push ends), the pull-back at
// twice the pushing speed, and the pause before pushing again.
constexpr double kTubeCheckDelay_s = 0.3;
constexpr double kTubePullSpeedFactor = 2.0;
constexpr double kTubeRetryPause_s = 0.5;

// The blade shaft's gap to the gum ridge (surface to surface, < 0 when already inside) and the unit direction from
// the nearest shaft point toward the ridge's centre line: the gum arch the rigid layer collides with (as a
// capsule chain).
std::pair<double, Eigen::Vector3d> shaft_gap_to_gums(const OperatorScene& scene, const Pose& scope) {
  double best_gap = std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_direction = Eigen::Vector3d::UnitZ();
  const std::vector<Eigen::Vector3d>& arch = scene.upper_gum_arch_m;
  for (const OperatorScene::Capsule& capsule : scene.blade_capsules) {
    const Pose placed = scope * capsule.local_pose;
    const Eigen::Vector3d half_axis = capsule.half_length_m * placed.rotate(Eigen::Vector3d::UnitX());
    for (std::size_t k = 0; k + 1 < arch.size(); ++k) {
      const eti::interaction::SegmentSegmentClosest closest = eti::interaction::closest_segment_segment(
          placed.position - half_axis, placed.position + half_axis, arch[k], arch[k + 1]);
      const double gap = closest.distance_m - capsule.radius_m - scene.upper_gum_radius_m;
      if (gap < best_gap && closest.distance_m > 0.0) {
        best_gap = gap;
        best_direction = (closest.on_second - closest.on_first) / closest.distance_m;
      }
    }
  }
  return {best_gap, best_direction};
}

// Rotation whose +x is `forward` and whose +z is as close to `up_hint` as possible.
Eigen::Quaterniond frame_from(const Eigen::Vector3d& forward, const Eigen::Vector3d& up_hint) {
  const Eigen::Vector3d x = forward.normalized();
  const Eigen::Vector3d y = up_hint.cross(x).normalized();
  const Eigen::Vector3d z = x.cross(y);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  return Eigen::Quaterniond(r).normalized();
}

}  // namespace
OperatorScene make_operator_scene(const eti::airway::AirwayScene& scene, const OperatorSkill& skill) {
  if (!scene.laryngoscope || !scene.ett)
    throw Error("the synthetic operator needs a scene with a laryngoscope and an ETT");
  OperatorScene out;
  eti::airway::Controls controls = scene.initial_controls;
  controls.head_elevation_rad = skill.head_angle_deg * kPi / 180.0;
  controls.jaw_opening_rad = scene.limits.jaw_opening.max_rad;
  controls = eti::airway::clamp_controls(scene, controls);
  eti::sim::State state = eti::sim::initial_state(scene.model);
  state.frame_poses = eti::airway::skeleton_frame_poses(scene, controls);
  out.landmarks = eti::airway::current_landmarks(scene, state);
  out.blade_tip_local_m = scene.laryngoscope->tip_m;
  out.tip_camera = scene.laryngoscope->tip_camera;
  out.ett_length_m = scene.ett->length_m;
  out.head_angle_rad = controls.head_elevation_rad;
  out.jaw_angle_rad = controls.jaw_opening_rad;
  out.initial_head_rad = scene.initial_controls.head_elevation_rad;
  out.initial_jaw_rad = scene.initial_controls.jaw_opening_rad;
  out.saliva = scene.description.difficulty.saliva;
  const auto& capsules = scene.laryngoscope->capsules;
  for (std::size_t c = 1; c < capsules.size(); ++c)  // [0] is the handle
    out.blade_capsules.push_back(
        {capsules[c].local_pose, capsules[c].capsule.radius_m, capsules[c].capsule.half_length_m});
  out.upper_gum_radius_m =
      std::max(0.0, -scene.anatomy.signed_distance(eti::airway::Part::upper_gums, scene.anatomy.landmarks.upper_gum_m));
  const auto& gum_mesh = scene.meshes[static_cast<std::size_t>(eti::airway::Part::upper_gums)];
  if (const auto ridge = scene.anatomy.swept_spheres(eti::airway::Part::upper_gums);
      ridge && gum_mesh.rigid_frame >= 0) {
    const auto f = static_cast<std::size_t>(gum_mesh.rigid_frame);
    const Pose placed = state.frame_poses[f] * scene.rest_frame_poses[f].inverse();
    for (const Eigen::Vector3d& point : ridge->polyline_m) out.upper_gum_arch_m.push_back(placed.apply(point));
    out.upper_gum_radius_m = ridge->radius_m;
  } else {
    out.upper_gum_arch_m.assign(2, out.landmarks.upper_gum_m);  // a patient mesh's gums: the sphere about the middle
  }
  if (scene.description.laryngoscope) out.scope_sensor = scene.description.laryngoscope->sensor;
  if (scene.description.ett) out.ett_sensor = scene.description.ett->sensor;
  return out;
}

SyntheticOperator::SyntheticOperator(const OperatorScene& scene, const OperatorSkill& skill, std::uint64_t seed)
    : scene_(scene), skill_(skill), seed_(seed) {
  check_skill(skill_);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double slow = 1.0 / skill_.speed;
  rock_s_ = std::max(1.0, kRockCycle_s * (skill_.rocking_count + 1)) * slow;
  reposition_s_ = kReposition_s * slow;
  slip_s_ = kSlip_s * slow;
  // Positioning: the sticks move head and jaw at the controller's rates.
  const double head_s = std::abs(scene_.head_angle_rad - scene_.initial_head_rad) / scene_.head_rate_rad_per_s;
  const double jaw_s = std::abs(scene_.jaw_angle_rad - scene_.initial_jaw_rad) / scene_.jaw_rate_rad_per_s;
  plan_.positioning_end_s = 0.5 + head_s + jaw_s + 0.5;
  plan_attempts(rng);
  retries_left_ = plan_.esophageal ? 0 : skill_.tube_retries;  // an esophageal miss goes unnoticed

  sensors_ = {{scene_.scope_sensor, "em_tracker", skill_.scope_rate_hz, {}},
              {scene_.ett_sensor, "em_tracker", skill_.scope_rate_hz, {}},
              {scene_.hand_sensor, "hand_controller", kHandRate_hz, kHandControllerChannels}};
  for (size_t i = 0; i < sensors_.size(); ++i) {
    rates_hz_.push_back(sensors_[i].rate_hz);
    clock_offsets_s_.push_back(10.0 + 1000.0 * uniform(rng));
    next_index_.push_back(0);
  }
}

// Each attempt: insertion past the epiglottis and back under it, the lift onto the view, rocking and repositions
// while seeking it, then the view held (slips while it is) until the tube is placed or the attempt is given up.
void SyntheticOperator::plan_attempts(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double slow = 1.0 / skill_.speed;
  const auto vary = [&](double s) { return s * (0.85 + 0.3 * uniform(rng)); };  // from trial to trial
  double t = plan_.positioning_end_s;
  for (int a = 0; a < skill_.attempts; ++a) {
    OperatorPlan::Attempt at;
    at.intubates = a + 1 == skill_.attempts;
    at.view = at.intubates ? skill_.glottic_view : 0.5 * skill_.glottic_view;  // a failed attempt sees half as much
    at.insert_s = t;
    const double insertion_s = vary(kInsert_s * slow);
    at.deep_s = t + kDeepShare * insertion_s;
    at.lift_s = t + insertion_s;
    at.search_s = at.lift_s + vary(kLift_s * slow);
    at.hold_s = at.search_s + rock_s_;
    for (int r = 0; r < skill_.repositions; ++r, at.hold_s += reposition_s_) at.reposition_s.push_back(at.hold_s);
    const double held_until_s = at.hold_s + vary((at.intubates ? skill_.tube_ready_s : kFailedHold_s) * slow);
    std::poisson_distribution<int> slips(std::max(skill_.slips_per_attempt, 1e-9));
    for (int k = slips(rng); k > 0; --k)
      at.slip_s.push_back(at.hold_s + uniform(rng) * std::max(0.0, held_until_s - at.hold_s - slip_s_));
    std::sort(at.slip_s.begin(), at.slip_s.end());
    at.withdraw_s = held_until_s;
    if (at.intubates) {
      plan_.ett_start_s = held_until_s;
      plan_.esophageal = uniform(rng) < skill_.esophageal_miss_chance;
      TubePush push = make_push(ett_path(), plan_.ett_start_s);
      plan_.ett_placed_s = push.placed_s;
      plan_.tube_passes.push_back({push.start_s, push.placed_s});
      pushes_.push_back(std::move(push));
      at.withdraw_s = plan_.ett_placed_s + 1.0;
    }
    at.out_s = at.withdraw_s + kWithdraw_s * slow;
    plan_.attempts.push_back(at);
    t = at.out_s + kAttemptPause_s * slow;
  }
  plan_.end_s = plan_.attempts.back().out_s + 1.0;
}

// The blade with the epiglottis lifted: its light looks from `through_m` (in the mouth) through `target` (a point on
// the glottis' long axis), so the blade passes the lips on the line of sight, and its tip reaches 3 mm past the
// epiglottis tip (under it, lifting it).
Pose aimed_scope(const OperatorScene& scene, const Eigen::Vector3d& target_m, const Eigen::Vector3d& through_m) {
  const Eigen::Vector3d sight = (target_m - through_m).normalized();
  Eigen::Vector3d up = sight.cross(Eigen::Vector3d::UnitY()).normalized();
  if (up.z() < 0) up = -up;
  Pose light;
  light.orientation = frame_from(sight, up);
  const double tip_ahead_m = (scene.blade_tip_local_m - scene.tip_camera.position).x();  // along the blade
  light.position = target_m - ((target_m - scene.landmarks.epiglottis_tip_m).dot(sight) - 0.003 + tip_ahead_m) * sight;
  return light * scene.tip_camera.inverse();
}

// With the gums loaded, the line of sight passes the lips as high as the shaft touching the gum ridge (found by
// bisection on how far the line is raised from the mouth's centre toward the gums), and the hand turns the blade
// about its tip to press the shaft press_m further: the ridge holds the blade itself where it touches, so its
// light stays on `share` of the glottis while the gum probe reads the press.
Pose SyntheticOperator::aimed_pose(double share, double press_m) const {
  const auto& L = scene_.landmarks;
  const auto& g = L.glottis_points_m;
  const Eigen::Vector3d posterior = 0.5 * (g[1] + g[2]);
  const Eigen::Vector3d target = posterior + share * (g[0] - posterior);
  const auto through = [&](double raise) {
    return aimed_scope(scene_, target, L.mouth_entry_m + raise * (L.upper_gum_m - L.mouth_entry_m));
  };
  if (press_m <= 0.0 || scene_.blade_capsules.empty()) return through(0.0);
  const auto gap = [&](double raise) { return shaft_gap_to_gums(scene_, through(raise)).first; };
  double low = 0.0, high = kRaiseMax;
  if (gap(low) > 0.0 && gap(high) < 0.0)
    for (int i = 0; i < 30; ++i) {
      const double middle = 0.5 * (low + high);
      (gap(middle) > 0.0 ? low : high) = middle;
    }
  const Pose touching = gap(low) > 0.0 ? through(high) : through(low);
  const auto [gap_m, toward_gums] = shaft_gap_to_gums(scene_, touching);
  const Eigen::Vector3d tip = touching.apply(scene_.blade_tip_local_m);
  const Eigen::Vector3d lever = L.upper_gum_m - tip;
  const Eigen::Vector3d axis = lever.cross(toward_gums);
  if (!std::isfinite(gap_m) || axis.norm() < 1e-12) return touching;
  const Eigen::Quaterniond press(Eigen::AngleAxisd((press_m + std::max(gap_m, 0.0)) / lever.norm(), axis.normalized()));
  return {tip + press * (touching.position - tip), (press * touching.orientation).normalized()};
}

// The share of the glottis the light is aimed at: rising from below it as the epiglottis is lifted (the glottis
// comes into view from its posterior end), then the view sought, corrected by sight.
double SyntheticOperator::aim_share(const OperatorPlan::Attempt& at, double t) const {
  const double rise = smoothstep(phase(t, at.search_s, at.search_s + kRise_s / skill_.speed));
  return kLiftAim + (at.view + view_correction_ - kLiftAim) * rise;
}

// The hand's slow wander in pitch and yaw: five seeded sinusoids of 0.3-2.5 Hz per axis, scaled to the skill's RMS,
// easing in over the first half second of the search.
Eigen::Vector2d SyntheticOperator::wander_rad(const OperatorPlan::Attempt& at, double t) const {
  std::mt19937_64 rng(seed_ * 2654435761u + 11u);
  std::uniform_real_distribution<double> frequency(0.3, 2.5), phase_rad(0.0, 2 * kPi);
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int axis = 0; axis < 2; ++axis)
    for (int k = 0; k < 5; ++k) sum[axis] += std::sin(2 * kPi * frequency(rng) * t + phase_rad(rng));
  const double to_rms = 1.0 / std::sqrt(2.5);  // five unit sinusoids have RMS sqrt(5/2)
  return skill_.wander_rad * to_rms * smoothstep(phase(t, at.search_s, at.search_s + 0.5)) * sum;
}

double SyntheticOperator::rocking_pitch_rad(const OperatorPlan::Attempt& attempt, double t) const {
  const double u = phase(t, attempt.search_s, attempt.search_s + rock_s_);
  if (u <= 0.0 || u >= 1.0) return 0.0;
  // Below the aim: the view is at its best at the top of every swing.
  return -skill_.rocking_amplitude_rad * (1.0 - std::cos(2 * kPi * skill_.rocking_count * u));
}

bool SyntheticOperator::in_excursion(const OperatorPlan::Attempt& attempt, double t) const {
  const auto within = [t](const std::vector<double>& starts, double duration_s) {
    return std::any_of(starts.begin(), starts.end(), [&](double s) { return t >= s && t < s + duration_s; });
  };
  return t < attempt.search_s + kRise_s / skill_.speed || within(attempt.reposition_s, reposition_s_) ||
         within(attempt.slip_s, slip_s_) || rocking_pitch_rad(attempt, t) < -0.1 * skill_.rocking_amplitude_rad;
}

Pose SyntheticOperator::seeking_pose(const OperatorPlan::Attempt& at, const Pose& aimed, double t) const {
  const auto& L = scene_.landmarks;
  double drop_rad = 0.0, back_m = 0.0;
  for (double s : at.reposition_s) {
    const double b = bump(phase(t, s, s + reposition_s_));
    drop_rad += kRepositionDrop_rad * b;
    back_m += kRepositionBack_m * b;
  }
  for (double s : at.slip_s) {
    const double b = slip_shape(phase(t, s, s + slip_s_));
    drop_rad += kSlipDrop_rad * b;
    back_m += kSlipBack_m * b;
  }
  // The hand's wander turns the blade about its fulcrum on the upper gums, so the gum press holds steady.
  const Eigen::Vector2d wander = wander_rad(at, t);
  const Eigen::Quaterniond steady(Eigen::AngleAxisd(wander[1], aimed.rotate(Eigen::Vector3d::UnitZ())) *
                                  Eigen::AngleAxisd(kPitchWanderShare * wander[0], Eigen::Vector3d::UnitY()));
  Pose pose{L.upper_gum_m + steady * (aimed.position - L.upper_gum_m), (steady * aimed.orientation).normalized()};
  // Rocking and the excursions lose the view: pitch about the tip (around the lateral axis), the blade drawn back
  // along itself, yaw about the lips.
  const Eigen::Vector3d tip = pose.apply(scene_.blade_tip_local_m);
  const Eigen::Quaterniond pitch(Eigen::AngleAxisd(rocking_pitch_rad(at, t) - drop_rad, Eigen::Vector3d::UnitY()));
  pose.orientation = (pitch * pose.orientation).normalized();
  pose.position = tip + pitch * (pose.position - tip) - back_m * aimed.rotate(Eigen::Vector3d::UnitX());
  const double u = phase(t, at.search_s, at.search_s + rock_s_);
  const double yaw_rad =
      u > 0.0 && u < 1.0 ? skill_.yaw_rocking_amplitude_rad * std::sin(2 * kPi * (skill_.rocking_count + 1) * u) : 0.0;
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(yaw_rad, aimed.rotate(Eigen::Vector3d::UnitZ())));
  pose.orientation = (yaw * pose.orientation).normalized();
  pose.position = L.mouth_entry_m + yaw * (pose.position - L.mouth_entry_m);
  return pose;
}

// How far the hand presses the shaft into the upper gum ridge: building up once the view is found.
double SyntheticOperator::gum_press_m(const OperatorPlan::Attempt& at, double t) const {
  const double slow = 1.0 / skill_.speed;
  const double progress = smoothstep(phase(t, at.hold_s, at.hold_s + kPressBuild_s * slow));
  return kGumPressMax_m * skill_.gum_pivot * progress;
}

Pose SyntheticOperator::scope_pose(double t) const {
  const OperatorPlan::Attempt* current = &plan_.attempts.front();
  for (const OperatorPlan::Attempt& at : plan_.attempts)
    if (t >= at.insert_s) current = &at;
  return attempt_pose(*current, t);
}

Pose SyntheticOperator::attempt_pose(const OperatorPlan::Attempt& at, double t) const {
  const auto& L = scene_.landmarks;
  const Eigen::Vector3d into = (L.epiglottis_tip_m - L.mouth_entry_m).normalized();
  Eigen::Vector3d up = into.cross(Eigen::Vector3d::UnitY()).normalized();
  if (up.z() < 0) up = -up;  // the handle rises toward the ceiling (+z: the supine patient's anterior)
  const Eigen::Vector3d outside = L.mouth_entry_m - 0.03 * into + 0.01 * up;
  const Eigen::Vector3d vallecula = L.epiglottis_tip_m - 0.005 * into;
  // Past the epiglottis toward the glottis (the overshoot), then drawn back under it.
  const Eigen::Vector3d deep = vallecula + (0.005 + skill_.overshoot_m) * (L.glottis_center_m - vallecula).normalized();
  const Eigen::Quaterniond base = frame_from(into, up);
  const auto at_tip = [&](const Eigen::Vector3d& tip, const Eigen::Quaterniond& orientation) {
    return Pose{tip - orientation * scene_.blade_tip_local_m, orientation};
  };
  if (t < at.insert_s || t >= at.out_s) return entering(at_tip(outside, base), at, t);
  if (t < at.deep_s) return entering(at_tip(lerp(outside, deep, phase(t, at.insert_s, at.deep_s)), base), at, t);
  if (t < at.lift_s) return entering(at_tip(lerp(deep, vallecula, phase(t, at.deep_s, at.lift_s)), base), at, t);
  if (t < at.search_s) {
    const Pose aimed = aimed_pose(kLiftAim, 0.0);
    const double u = phase(t, at.lift_s, at.search_s);
    return at_tip(lerp(vallecula, aimed.apply(scene_.blade_tip_local_m), u),
                  base.slerp(smoothstep(u), aimed.orientation));
  }
  if (t < at.withdraw_s) return seeking_pose(at, aimed_pose(aim_share(at, t), gum_press_m(at, t)), t);
  const Pose held =
      seeking_pose(at, aimed_pose(aim_share(at, at.withdraw_s), gum_press_m(at, at.withdraw_s)), at.withdraw_s);
  const double u = phase(t, at.withdraw_s, at.out_s);
  return at_tip(lerp(held.apply(scene_.blade_tip_local_m), outside, u), held.orientation.slerp(smoothstep(u), base));
}

// The blade enters at the right corner of the mouth, turned toward the midline, and sweeps the tongue to the left
// on its way in.
Pose SyntheticOperator::entering(const Pose& pose, const OperatorPlan::Attempt& at, double t) const {
  if (t >= at.out_s) return pose;
  const double lead_s = kEntryLead_s / skill_.speed;  // moving to the corner before entering
  const double right = t < at.insert_s ? smoothstep(phase(t, at.insert_s - lead_s, at.insert_s))
                                       : 1.0 - smoothstep(phase(t, at.insert_s, at.lift_s));
  if (right == 0.0) return pose;
  const Eigen::Vector3d tip = pose.apply(scene_.blade_tip_local_m);
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(kEntryYaw_rad * right, pose.rotate(Eigen::Vector3d::UnitZ())));
  Pose turned;
  turned.orientation = (yaw * pose.orientation).normalized();
  turned.position = tip + yaw * (pose.position - tip) - kEntryOffset_m * right * Eigen::Vector3d::UnitY();
  return turned;
}

std::vector<Eigen::Vector3d> SyntheticOperator::ett_path() const {
  const auto& L = scene_.landmarks;
  const Eigen::Vector3d back = (L.mouth_entry_m - L.glottis_center_m).normalized();
  // From the right corner of the mouth, beside the blade: the straight line to the glottis passes the lips
  // kEttBesideBlade_m right of their centre.
  const double lips_to_glottis_m = (L.mouth_entry_m - L.glottis_center_m).norm();
  const Eigen::Vector3d right = -Eigen::Vector3d::UnitY();
  std::vector<Eigen::Vector3d> path{L.mouth_entry_m + kEttHeldOutside_m * back +
                                    kEttBesideBlade_m * (lips_to_glottis_m + kEttHeldOutside_m) / lips_to_glottis_m *
                                        right};
  if (plan_.esophageal && scene_.head_angle_rad < kStraightToEsophagusHead_rad)
    path.push_back(L.esophagus_box.entry_m());
  path.push_back(plan_.esophageal ? L.esophagus_box.pose.position : L.airway_box.pose.position);
  return path;
}

// Strokes: into the mouth (1 cm past the lips) at the skill's speed, on to 15 mm short of the target at 0.6x that,
// then through the cords at 0.3x; each after a pause in which the hand lines the tip up by sight.
SyntheticOperator::TubePush SyntheticOperator::make_push(std::vector<Eigen::Vector3d> path_m, double start_s) const {
  TubePush push;
  push.start_s = start_s;
  push.path_m = std::move(path_m);
  for (std::size_t i = 1; i < push.path_m.size(); ++i) push.length_m += (push.path_m[i] - push.path_m[i - 1]).norm();
  std::mt19937_64 rng(seed_ * 7919u + 17u);  // every push of a trial pauses alike
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double total_m = push.length_m;
  const double mouth_m = std::min(total_m, kEttHeldOutside_m + 0.01);
  const std::array<std::pair<double, double>, 2> strokes = {{{mouth_m, 1.0}, {total_m, kEttPassSpeed}}};
  double t = start_s, from_m = 0.0;
  for (const auto& [to_m, speed_share] : strokes) {
    if (to_m <= from_m) continue;
    if (from_m > 0.0) t += kStrokePause_s / skill_.speed * (0.7 + 0.6 * uniform(rng));
    const double duration_s = kMinJerkPeakFactor * (to_m - from_m) / (speed_share * skill_.ett_speed_m_per_s);
    push.strokes.push_back({t, t + duration_s, from_m, to_m});
    t += duration_s;
    from_m = to_m;
  }
  push.placed_s = t;
  return push;
}

double SyntheticOperator::pushed_m(const TubePush& push, double t) {
  double s = 0.0;
  for (const TubeStroke& stroke : push.strokes) {
    if (t <= stroke.start_s) break;
    s = stroke.from_m + (stroke.to_m - stroke.from_m) * min_jerk(phase(t, stroke.start_s, stroke.end_s));
  }
  return s;
}

SyntheticOperator::EttLine SyntheticOperator::push_line(const TubePush& push, double t) const {
  const std::vector<Eigen::Vector3d>& path = push.path_m;
  // Held outside the mouth (clear of the laryngoscope's handle) until the insertion starts, then in strokes along
  // the path from that same point: no jump for the tube's springs to turn into a tip-speed spike.
  const Eigen::Vector3d first_leg = (path[1] - path[0]).normalized();
  double left_m = pushed_m(push, t);
  for (std::size_t i = 1; i < path.size(); ++i) {
    const double leg_m = (path[i] - path[i - 1]).norm();
    if (left_m <= leg_m || i + 1 == path.size()) {
      const Eigen::Vector3d tip = path[i - 1] + (path[i] - path[i - 1]) * (leg_m > 0.0 ? left_m / leg_m : 0.0);
      if (i == 1) return {tip, first_leg};
      // Past the first leg the hand pivots the tube about the lips.
      const Eigen::Vector3d lips = path[0] + (scene_.landmarks.mouth_entry_m - path[0]).dot(first_leg) * first_leg;
      return {tip, (tip - lips).normalized()};
    }
    left_m -= leg_m;
  }
  return {path.back(), first_leg};
}

SyntheticOperator::EttLine SyntheticOperator::ett_line(double t) const {
  // The latest push that has started, or the pull-back before it (pulls_[k - 1] precedes pushes_[k]).
  for (std::size_t k = pushes_.size(); k-- > 1;) {
    if (t >= pushes_[k].start_s) return push_line(pushes_[k], t);
    const TubePull& pull = pulls_[k - 1];
    if (t >= pull.start_s) {
      const double u = std::min(1.0, phase(t, pull.start_s, pull.end_s));
      return {pull.from_m + (pull.to_m - pull.from_m) * u, pull.direction};
    }
  }
  return push_line(pushes_.front(), t);
}

void SyntheticOperator::plan_retry(double time_s) {
  const TubePush& last = pushes_.back();
  const EttLine placed = push_line(last, last.placed_s);
  // The next push follows the same line, the hand keeping the sideways correction it had learned by sight (aiming
  // past the miss instead overshot: of two expert tubes caught 6-7 mm beside the larynx, aimed as far to the other
  // side, neither reached the trachea, one ended 6 mm on the other side; pushed along the same line, both did).
  TubePull pull;
  pull.start_s = time_s;
  pull.end_s = time_s + last.length_m / (kTubePullSpeedFactor * skill_.ett_speed_m_per_s);
  pull.from_m = placed.tip_m;
  pull.to_m = last.path_m.front();
  pull.direction = placed.direction;
  TubePush next = make_push(last.path_m, pull.end_s + kTubeRetryPause_s);
  // The blade stays where it is meanwhile; the rest of the plan moves later by as much.
  OperatorPlan::Attempt& attempt = plan_.attempts.back();
  const double later_s = next.placed_s - last.placed_s;
  attempt.withdraw_s += later_s;
  attempt.out_s += later_s;
  plan_.end_s += later_s;
  plan_.ett_placed_s = next.placed_s;
  plan_.tube_passes.push_back({next.start_s, next.placed_s});
  pulls_.push_back(pull);
  pushes_.push_back(std::move(next));
  --retries_left_;
}

Pose SyntheticOperator::ett_pose(double t) const {
  const EttLine line = ett_line(t);
  Eigen::Vector3d up = line.direction.cross(Eigen::Vector3d::UnitY()).normalized();
  if (up.z() < 0) up = -up;
  Pose pose;
  pose.orientation = frame_from(line.direction, up);
  pose.position = line.tip_m - line.direction * scene_.ett_length_m + ett_steer_m_;
  return pose;
}

void SyntheticOperator::correct_view(double time_s, double observed) {
  std::size_t index = 0;
  for (std::size_t a = 0; a < plan_.attempts.size(); ++a)
    if (time_s >= plan_.attempts[a].insert_s) index = a;
  if (index != corrected_attempt_) {  // a new attempt starts from the plan's aim
    corrected_attempt_ = index;
    view_correction_ = 0.0;
  }
  const OperatorPlan::Attempt& at = plan_.attempts[index];
  if (time_s < at.search_s || time_s >= at.withdraw_s || in_excursion(at, time_s) || !std::isfinite(observed)) return;
  view_correction_ =
      std::clamp(view_correction_ + kViewGain * (at.view - observed), -kViewCorrectionMax, kViewCorrectionMax);
}

void SyntheticOperator::observe_frame(double time_s, const std::vector<std::string>& probe_names,
                                      const std::vector<std::vector<double>>& probe_values) {
  auto probe = [&](const char* name, std::size_t size) -> const std::vector<double>* {
    const auto named = std::find(probe_names.begin(), probe_names.end(), name);
    const auto index = static_cast<std::size_t>(named - probe_names.begin());
    if (named == probe_names.end() || index >= probe_values.size() || probe_values[index].size() != size)
      return nullptr;
    return &probe_values[index];
  };
  // The view by sight: the aim follows the share of the glottis the blade light shows.
  if (const std::vector<double>* opening = probe("glottic_opening_frac", 1)) correct_view(time_s, (*opening)[0]);
  if (time_s <= plan_.ett_start_s) return;  // the hand steers once the tube is on its way
  const std::vector<double>* tip_value = probe("ett_tip_position_m", 3);
  if (!tip_value) return;
  const Eigen::Vector3d tip((*tip_value)[0], (*tip_value)[1], (*tip_value)[2]);
  if (!tip.allFinite()) return;
  // The look after the latest push: a tube that did not pass the cords is pulled back and pushed again.
  if (pushes_checked_ < pushes_.size() && time_s >= pushes_.back().placed_s + kTubeCheckDelay_s) {
    ++pushes_checked_;
    const std::vector<double>* in_airway = probe("ett_in_airway", 1);
    if (retries_left_ > 0 && in_airway && !((*in_airway)[0] > 0.5)) plan_retry(time_s);
  }
  // The tube is a cantilever held at its connector and its tip sags 5-9 mm under its weight, so an operator steers
  // by sight: the connector moves sideways by the integral of the tip's distance from the line it should follow.
  const EttLine line = ett_line(time_s);
  Eigen::Vector3d miss = line.tip_m - tip;
  miss -= miss.dot(line.direction) * line.direction;
  Eigen::Vector3d change = kEttSteerGain * miss;
  if (change.norm() > kEttSteerStep_m) change *= kEttSteerStep_m / change.norm();
  ett_steer_m_ += change;
  if (ett_steer_m_.norm() > kEttSteerMax_m) ett_steer_m_ *= kEttSteerMax_m / ett_steer_m_.norm();
}

SensorSample SyntheticOperator::make_sample(std::size_t sensor, std::int64_t index) {
  const double t = index / rates_hz_[sensor];
  SensorSample sample;
  sample.sensor = sensor;
  sample.device_time_s = clock_offsets_s_[sensor] + t * (1.0 + kClockDrift);
  sample.receive_time_s = t + kLatency_s;
  if (sensor == 2) {
    const double head_s = std::abs(scene_.head_angle_rad - scene_.initial_head_rad) / scene_.head_rate_rad_per_s;
    const double jaw_s = std::abs(scene_.jaw_angle_rad - scene_.initial_jaw_rad) / scene_.jaw_rate_rad_per_s;
    const double head = t >= 0.5 && t < 0.5 + head_s ? 1.0 : 0.0;
    const double jaw = t >= 0.5 + head_s && t < 0.5 + head_s + jaw_s ? 1.0 : 0.0;
    double suction = 0.0;
    if (scene_.saliva)
      for (const auto& at : plan_.attempts)
        if (t >= at.search_s && t < at.search_s + 1.0) suction = 1.0;
    sample.activation = {head, jaw, 0.0, suction};
    return sample;
  }
  Pose pose = sensor == 0 ? scope_pose(t) : ett_pose(t);
  // Tremor: three seeded sinusoids at 4-11 Hz per axis (deterministic in time), scaled to the skill's RMS.
  std::mt19937_64 rng(seed_ * 1000003u + sensor);
  std::uniform_real_distribution<double> frequency(4.0, 11.0), phase_rad(0.0, 2 * kPi);
  Eigen::Vector3d shake = Eigen::Vector3d::Zero(), turn = Eigen::Vector3d::Zero();
  for (int axis = 0; axis < 3; ++axis)
    for (int k = 0; k < 3; ++k) {
      shake[axis] += std::sin(2 * kPi * frequency(rng) * t + phase_rad(rng));
      turn[axis] += std::sin(2 * kPi * frequency(rng) * t + phase_rad(rng));
    }
  const double to_rms = 1.0 / std::sqrt(1.5);  // three unit sinusoids have RMS sqrt(3/2)
  pose.position += skill_.tremor_m * to_rms * shake;
  const Eigen::Vector3d angle = skill_.tremor_rad * to_rms * turn;
  if (angle.norm() > 0)
    pose.orientation =
        (Eigen::Quaterniond(Eigen::AngleAxisd(angle.norm(), angle.normalized())) * pose.orientation).normalized();
  sample.position_m = {pose.position.x(), pose.position.y(), pose.position.z()};
  sample.orientation_wxyz = {pose.orientation.w(), pose.orientation.x(), pose.orientation.y(), pose.orientation.z()};
  return sample;
}

bool SyntheticOperator::poll(double until_s, std::vector<SensorSample>& out) {
  const size_t first = out.size();
  bool more = false;
  for (size_t sensor = 0; sensor < sensors_.size(); ++sensor) {
    while (true) {
      const double t = next_index_[sensor] / rates_hz_[sensor];
      if (t > plan_.end_s) break;
      more = true;
      if (t + kLatency_s > until_s) break;
      out.push_back(make_sample(sensor, next_index_[sensor]++));
    }
  }
  std::stable_sort(out.begin() + static_cast<std::ptrdiff_t>(first), out.end(),
                   [](const SensorSample& a, const SensorSample& b) { return a.receive_time_s < b.receive_time_s; });
  bool remaining = false;
  for (size_t sensor = 0; sensor < sensors_.size(); ++sensor)
    if (next_index_[sensor] / rates_hz_[sensor] <= plan_.end_s) remaining = true;
  (void)more;
  return remaining;
}
}  // namespace eti::recorder