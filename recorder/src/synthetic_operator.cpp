#include "eti/recorder/synthetic_operator.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <utility>

#include "eti/common/error.hpp"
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
constexpr double kGumPressMax_m = 0.006;  // shaft depth into the gum ridge at gum_pivot 1 (scaled by gum_pivot^2)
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

void require(bool ok, const std::string& what) {
  if (!ok) throw Error("operator parameters: " + what);
}
}  // namespace

void check_skill(const OperatorSkill& s) {
  require(s.speed > 0 && s.speed <= 5, "speed must be in (0, 5]");
  require(s.tremor_m >= 0 && s.tremor_m <= 0.01, "tremor_m must be in [0, 0.01]");
  require(s.tremor_rad >= 0 && s.tremor_rad <= 0.1, "tremor_rad must be in [0, 0.1]");
  require(s.rocking_amplitude_rad >= 0 && s.rocking_amplitude_rad <= 0.5, "rocking_amplitude_rad must be in [0, 0.5]");
  require(s.rocking_count >= 0 && s.rocking_count <= 20, "rocking_count must be in [0, 20]");
  require(s.repositions >= 0 && s.repositions <= 20, "repositions must be in [0, 20]");
  require(s.gum_pivot >= 0 && s.gum_pivot <= 1, "gum_pivot must be in [0, 1]");
  require(s.head_angle_deg >= 0 && s.head_angle_deg <= 30, "head_angle_deg must be in [0, 30]");
  require(s.esophageal_miss_chance >= 0 && s.esophageal_miss_chance <= 1, "esophageal_miss_chance must be in [0, 1]");
  require(s.attempts >= 1 && s.attempts <= 10, "attempts must be in [1, 10]");
  require(s.tube_retries >= 0 && s.tube_retries <= 5, "tube_retries must be in [0, 5]");
  require(s.ett_speed_m_per_s > 0.001 && s.ett_speed_m_per_s <= 0.2, "ett_speed_m_per_s must be in (0.001, 0.2]");
  require(s.glottic_view >= 0 && s.glottic_view <= 1, "glottic_view must be in [0, 1]");
  require(s.scope_rate_hz >= 75 && s.scope_rate_hz <= 120, "scope_rate_hz must be in [75, 120] (EM tracker rates)");
}

OperatorSkill operator_preset(const std::string& name) {
  OperatorSkill s;
  s.preset = name;
  if (name == "novice") {
    s.speed = 0.6, s.tremor_m = 0.0012, s.tremor_rad = 0.008, s.rocking_amplitude_rad = 0.15, s.rocking_count = 5;
    s.repositions = 4, s.gum_pivot = 0.8, s.head_angle_deg = 6, s.esophageal_miss_chance = 0.3, s.attempts = 3;
    s.ett_speed_m_per_s = 0.008, s.scope_rate_hz = 120, s.glottic_view = 0.3;
  } else if (name == "intermediate") {
    // the defaults
  } else if (name == "expert") {
    s.speed = 1.4, s.tremor_m = 0.0003, s.tremor_rad = 0.002, s.rocking_amplitude_rad = 0.04, s.rocking_count = 1;
    s.repositions = 1, s.gum_pivot = 0.1, s.head_angle_deg = 18, s.esophageal_miss_chance = 0.03, s.attempts = 1;
    s.ett_speed_m_per_s = 0.025, s.scope_rate_hz = 120, s.glottic_view = 0.85;
  } else {
    throw Error(fmt::format("unknown operator preset '{}' (novice, intermediate, expert)", name));
  }
  return s;
}

OperatorSkill read_operator_parameters(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("cannot read operator parameters {}", path.string()));
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not JSON: {}", path.string(), e.what()));
  }
  if (!json.is_object()) throw Error(fmt::format("{}: expected a JSON object", path.string()));
  OperatorSkill s = operator_preset(json.value("preset", std::string("intermediate")));
  try {
    for (const auto& [key, value] : json.items()) {
      if (key == "preset") continue;
      if (key == "speed")
        s.speed = value.get<double>();
      else if (key == "tremor_m")
        s.tremor_m = value.get<double>();
      else if (key == "tremor_rad")
        s.tremor_rad = value.get<double>();
      else if (key == "rocking_amplitude_rad")
        s.rocking_amplitude_rad = value.get<double>();
      else if (key == "rocking_count")
        s.rocking_count = value.get<int>();
      else if (key == "repositions")
        s.repositions = value.get<int>();
      else if (key == "gum_pivot")
        s.gum_pivot = value.get<double>();
      else if (key == "head_angle_deg")
        s.head_angle_deg = value.get<double>();
      else if (key == "esophageal_miss_chance")
        s.esophageal_miss_chance = value.get<double>();
      else if (key == "attempts")
        s.attempts = value.get<int>();
      else if (key == "tube_retries")
        s.tube_retries = value.get<int>();
      else if (key == "glottic_view")
        s.glottic_view = value.get<double>();
      else if (key == "ett_speed_m_per_s")
        s.ett_speed_m_per_s = value.get<double>();
      else if (key == "scope_rate_hz")
        s.scope_rate_hz = value.get<double>();
      else
        throw Error(fmt::format("{}: unknown operator parameter '{}'", path.string(), key));
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: {}", path.string(), e.what()));
  }
  s.preset = "file:" + path.filename().string();
  check_skill(s);
  return s;
}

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
  // Positioning: the sticks move head and jaw at the controller's rates.
  const double head_s = std::abs(scene_.head_angle_rad - scene_.initial_head_rad) / scene_.head_rate_rad_per_s;
  const double jaw_s = std::abs(scene_.jaw_angle_rad - scene_.initial_jaw_rad) / scene_.jaw_rate_rad_per_s;
  plan_.positioning_end_s = 0.5 + head_s + jaw_s + 0.5;
  double t = plan_.positioning_end_s;
  for (int a = 0; a < skill_.attempts; ++a) {
    OperatorPlan::Attempt attempt;
    attempt.intubates = a + 1 == skill_.attempts;
    attempt.insert_s = t;
    attempt.lift_s = t + 3.0 * slow * (0.9 + 0.2 * uniform(rng));
    attempt.search_s = attempt.lift_s + 1.5 * slow;
    const double search_s = (1.0 + 1.0 * skill_.rocking_count + 0.7 * skill_.repositions) * slow;
    attempt.withdraw_s = attempt.search_s + search_s;
    if (attempt.intubates) {
      plan_.ett_start_s = attempt.withdraw_s;
      plan_.esophageal = uniform(rng) < skill_.esophageal_miss_chance;
      TubePush push;
      push.start_s = plan_.ett_start_s;
      push.path_m = ett_path();
      for (std::size_t i = 1; i < push.path_m.size(); ++i)
        push.length_m += (push.path_m[i] - push.path_m[i - 1]).norm();
      push.placed_s = push.start_s + push.length_m / skill_.ett_speed_m_per_s;
      plan_.ett_placed_s = push.placed_s;
      plan_.tube_passes.push_back({push.start_s, push.placed_s});
      pushes_.push_back(std::move(push));
      attempt.withdraw_s = plan_.ett_placed_s + 1.0;
    }
    attempt.out_s = attempt.withdraw_s + 1.5 * slow;
    plan_.attempts.push_back(attempt);
    t = attempt.out_s + 2.0 * slow;  // pause before the next attempt
    for (int r = 0; r < 2 * std::max(1, skill_.repositions); ++r)
      search_offsets_m_.push_back((uniform(rng) - 0.5) * 0.006 * slow);
  }
  plan_.end_s = plan_.attempts.back().out_s + 1.0;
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

// The blade with the epiglottis lifted: its light looks from the mouth entry through `target` (a point on the
// glottis' long axis), so the blade passes the lips on the line of sight, and its tip reaches 3 mm past the
// epiglottis tip (under it, lifting it).
Pose aimed_scope(const OperatorScene& scene, const Eigen::Vector3d& target_m) {
  const Eigen::Vector3d sight = (target_m - scene.landmarks.mouth_entry_m).normalized();
  Eigen::Vector3d up = sight.cross(Eigen::Vector3d::UnitY()).normalized();
  if (up.z() < 0) up = -up;
  Pose light;
  light.orientation = frame_from(sight, up);
  const double tip_ahead_m = (scene.blade_tip_local_m - scene.tip_camera.position).x();  // along the blade
  light.position = target_m - ((target_m - scene.landmarks.epiglottis_tip_m).dot(sight) - 0.003 + tip_ahead_m) * sight;
  return light * scene.tip_camera.inverse();
}

Pose SyntheticOperator::scope_pose(double t) const {
  const auto& L = scene_.landmarks;
  const Eigen::Vector3d into = (L.epiglottis_tip_m - L.mouth_entry_m).normalized();
  const Eigen::Vector3d lateral = Eigen::Vector3d::UnitY();
  Eigen::Vector3d up = into.cross(lateral).normalized();
  if (up.z() < 0) up = -up;  // the handle rises toward the ceiling (+z: the supine patient's anterior)
  const Eigen::Vector3d outside = L.mouth_entry_m - 0.03 * into + 0.01 * up;
  const Eigen::Vector3d vallecula = L.epiglottis_tip_m - 0.005 * into;
  // Lifting the epiglottis turns the blade onto the line of sight to the glottis (the skill's glottic view: a failed
  // attempt sees half as much).
  const auto& g = L.glottis_points_m;
  const Eigen::Vector3d posterior = 0.5 * (g[1] + g[2]);
  auto aimed = [&](bool intubates) {
    const double view = intubates ? skill_.glottic_view : 0.5 * skill_.glottic_view;
    return aimed_scope(scene_, posterior + view * (g[0] - posterior));
  };
  const Eigen::Quaterniond base = frame_from(into, up);
  Eigen::Vector3d tip = outside;
  Eigen::Quaterniond orientation = base;
  double pitch = 0.0, pivot = 0.0;
  for (size_t a = 0; a < plan_.attempts.size(); ++a) {
    const auto& at = plan_.attempts[a];
    if (t < at.insert_s) break;
    const int moves = std::max(1, skill_.repositions);
    const Pose lifted = aimed(at.intubates);
    const Eigen::Vector3d search = lifted.apply(scene_.blade_tip_local_m);
    auto searched = [&](double u) {
      // repositions: piecewise-smooth moves between offset targets (lateral and vertical)
      const double k = std::clamp(u, 0.0, 1.0) * moves;
      const int i = std::min(static_cast<int>(k), moves - 1);
      const auto offset = [&](int j) {
        if (j < 0 || skill_.repositions == 0) return Eigen::Vector3d(Eigen::Vector3d::Zero());
        const size_t base_index = a * 2 * moves + 2 * j;
        return Eigen::Vector3d(search_offsets_m_[base_index] * lateral + search_offsets_m_[base_index + 1] * up);
      };
      return Eigen::Vector3d(search + offset(i - 1) + (offset(i) - offset(i - 1)) * smoothstep(k - i));
    };
    if (t < at.lift_s) {
      tip = lerp(outside, vallecula, phase(t, at.insert_s, at.lift_s));
      orientation = base;
    } else if (t < at.search_s) {
      const double u = phase(t, at.lift_s, at.search_s);
      tip = lerp(vallecula, search, u);
      orientation = base.slerp(smoothstep(u), lifted.orientation);
    } else if (t < at.withdraw_s) {
      const double search_end = at.intubates ? plan_.ett_start_s : at.withdraw_s;
      const double u = phase(t, at.search_s, search_end);
      tip = searched(u);
      orientation = lifted.orientation;
      pitch = skill_.rocking_amplitude_rad * std::sin(2 * kPi * skill_.rocking_count * std::min(u, 1.0));
      pivot = skill_.gum_pivot * 0.2 * smoothstep(u / 0.5);  // up to 0.2 rad levered back about the gums
    } else {
      const double u = phase(t, at.withdraw_s, at.out_s);
      tip = lerp(searched(1.0), outside, u);
      orientation = lifted.orientation.slerp(smoothstep(u), base);
      pivot = skill_.gum_pivot * 0.2 * (1.0 - smoothstep(u));
    }
  }
  const Eigen::Quaterniond rocked =
      orientation * Eigen::Quaterniond(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()));
  Pose pose;
  pose.orientation = rocked;
  pose.position = tip - rocked * scene_.blade_tip_local_m;
  if (pivot != 0.0) {
    // levering: rotate the whole instrument about the upper gums, handle back (tip up)
    const Eigen::Quaterniond lever(Eigen::AngleAxisd(-pivot, lateral));
    pose.orientation = (lever * pose.orientation).normalized();
    pose.position = L.upper_gum_m + lever * (pose.position - L.upper_gum_m);
    // ...with the shaft pressed onto and into the gum ridge as the lever builds up (the fulcrum is loaded).
    const double progress = pivot / (skill_.gum_pivot * 0.2);
    const double press_m = kGumPressMax_m * skill_.gum_pivot * skill_.gum_pivot;
    if (!scene_.blade_capsules.empty() && press_m > 0.0) {
      const auto [gap_m, toward_gums] = shaft_gap_to_gums(scene_, pose);
      if (std::isfinite(gap_m)) pose.position += progress * std::max(gap_m + press_m, 0.0) * toward_gums;
    }
  }
  return pose;
}

std::vector<Eigen::Vector3d> SyntheticOperator::ett_path() const {
  const auto& L = scene_.landmarks;
  const Eigen::Vector3d back = (L.mouth_entry_m - L.glottis_center_m).normalized();
  std::vector<Eigen::Vector3d> path{L.mouth_entry_m + kEttHeldOutside_m * back};
  if (plan_.esophageal && scene_.head_angle_rad < kStraightToEsophagusHead_rad)
    path.push_back(L.esophagus_box.entry_m());
  path.push_back(plan_.esophageal ? L.esophagus_box.pose.position : L.airway_box.pose.position);
  return path;
}

SyntheticOperator::EttLine SyntheticOperator::push_line(const TubePush& push, double t) const {
  const std::vector<Eigen::Vector3d>& path = push.path_m;
  const double u = t <= push.start_s ? 0.0 : std::min(1.0, phase(t, push.start_s, push.placed_s));
  // Held outside the mouth (clear of the laryngoscope's handle) until the insertion starts, then at constant speed
  // along the path from that same point: no jump for the tube's springs to turn into a tip-speed spike.
  const Eigen::Vector3d first_leg = (path[1] - path[0]).normalized();
  if (path.size() == 2) return {path[0] + (path[1] - path[0]) * u, first_leg};
  double left_m = u * push.length_m;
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
  TubePush next;
  next.start_s = pull.end_s + kTubeRetryPause_s;
  next.path_m = last.path_m;
  next.length_m = last.length_m;
  next.placed_s = next.start_s + next.length_m / skill_.ett_speed_m_per_s;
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

void SyntheticOperator::observe_frame(double time_s, const std::vector<std::string>& probe_names,
                                      const std::vector<std::vector<double>>& probe_values) {
  if (time_s <= plan_.ett_start_s) return;  // the hand steers once the tube is on its way
  auto probe = [&](const char* name, std::size_t size) -> const std::vector<double>* {
    const auto named = std::find(probe_names.begin(), probe_names.end(), name);
    const auto index = static_cast<std::size_t>(named - probe_names.begin());
    if (named == probe_names.end() || index >= probe_values.size() || probe_values[index].size() != size)
      return nullptr;
    return &probe_values[index];
  };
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
