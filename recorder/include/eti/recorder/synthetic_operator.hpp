#pragma once
// The synthetic operator: a deterministic, seeded performer of the whole ETI procedure that produces the sensor
// streams a trainee would (laryngoscope and ETT electromagnetic trackers, the hand controller) at device rates with
// device time stamps. It plans every motion from the scene's landmarks (after its own head positioning) and its skill
// parameters; the same scene, skill and seed give the same streams bit for bit.
//
// The procedure: head positioning to the chosen angle and jaw opening (hand-controller sticks, rate control), blade
// insertion along the tongue toward the vallecula, epiglottis lift, glottis search with rocking and repositions,
// gum pivoting (levering the handle back about the upper gums), suction (trigger pulses) when the scene has saliva,
// ETT insertion at the operator's speed toward the glottis (or the esophagus, with the skill's miss chance), a look
// at where the tube went (a tube aimed at the trachea that did not pass the cords is pulled back and pushed again
// along the same line, up to the skill's tube retries; an esophageal miss goes unnoticed), blade withdrawal. Failed
// attempts withdraw the blade and start again after a pause.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "eti/airway/anatomy.hpp"
#include "eti/airway/scene.hpp"
#include "eti/recorder/input_source.hpp"

namespace eti::recorder {

struct OperatorSkill {
  std::string preset = "intermediate";
  double speed = 0.8;                       // > 0; phase durations scale with 1 / speed
  double tremor_m = 0.0005;                 // RMS positional hand tremor (4-11 Hz)
  double tremor_rad = 0.004;                // RMS angular tremor
  double wander_rad = 0.02;                 // RMS of the hand's slow (0.3-2.5 Hz) wander in yaw (pitch: a quarter)
  double rocking_amplitude_rad = 0.09;      // pitch rocking while the view is sought (swings below the aim)
  double yaw_rocking_amplitude_rad = 0.09;  // side-to-side rocking about the lips meanwhile
  int rocking_count = 4;                    // pitch rocking cycles per attempt; the yaw rocks one cycle more
  int repositions = 2;                      // per attempt: the view lost (blade eased back) and found again
  /// 0..1: how hard the shaft is pressed onto the upper gums (the fulcrum) while the view is held: gum_pivot * 6 mm
  /// into the ridge, which the gum probe turns into force (scene stiffness: 1,000 N/m on term-default).
  double gum_pivot = 0.7;
  double head_angle_deg = 12.0;          // chosen head elevation
  double esophageal_miss_chance = 0.15;  // probability that the ETT goes into the esophagus
  int attempts = 2;                      // laryngoscopy attempts (the last one intubates)
  int tube_retries = 1;                  // times a tube seen to miss the trachea is pulled back and pushed again
  double ett_speed_m_per_s = 0.2;        // peak speed of the tube's stroke into the mouth (minimum jerk)
  double scope_rate_hz = 120.0;          // EM tracker rate, 75..120 Hz
  /// 0..1: the share of the glottis (posterior end 0, anterior commissure 1) the operator settles for once the
  /// epiglottis is lifted; it holds that view by sight (the glottic-opening probe) until the blade is withdrawn.
  double glottic_view = 0.5;
  double overshoot_m = 0.015;      // the tip first pushed this far past the epiglottis, then drawn back under it
  double slips_per_attempt = 0.6;  // mean number of times the tip slides off the epiglottis while the view is held
  double tube_ready_s = 10.0;      // from the view found to the tube's first stroke (taking and lining up the tube)
  double style_spread = 1.0;       // 0..2: how far subject_skill() departs from the preset (1: as the seed's subjects)
};

/// novice | intermediate | expert; throws eti::Error for another name.
OperatorSkill operator_preset(const std::string& name);
/// A JSON parameter file: {"preset": NAME, ...any OperatorSkill field...}; unknown keys and bad values are errors.
OperatorSkill read_operator_parameters(const std::filesystem::path& path);
/// Checks ranges; throws eti::Error naming the first bad field.
void check_skill(const OperatorSkill& skill);
/// One subject's own skill, drawn from the seed around the preset (speed, view, gum loading, head angle, tube speed,
/// rocking, repositions, overshoot), with the spreads of the seed's subjects times `style_spread`; the same preset
/// and seed give the same subject.
OperatorSkill subject_skill(const OperatorSkill& preset, std::uint64_t seed);

/// What the operator needs from the scene: landmarks with the head positioned, instrument geometry, sensor ids.
struct OperatorScene {
  eti::airway::Landmarks landmarks;   // with the operator's head and jaw angles applied
  Eigen::Vector3d blade_tip_local_m;  // blade tip in the laryngoscope frame
  eti::geometry::Pose tip_camera;     // blade light in the laryngoscope frame (looks along its +x)
  double ett_length_m = 0.0;          // connector to tip
  double head_angle_rad = 0.0;        // the head angle the landmarks were computed at
  double jaw_angle_rad = 0.0;
  double initial_head_rad = 0.0, initial_jaw_rad = 0.0;
  double head_rate_rad_per_s = 0.35, jaw_rate_rad_per_s = 0.35;  // hand-controller rate control (interaction)
  bool saliva = false;
  /// The blade's capsules (proximal and distal blade, not the handle) in the laryngoscope frame, axis on local x, and
  /// the gum ridge: a sphere of upper_gum_radius_m swept along upper_gum_arch_m (the procedural gums, placed at the
  /// operator's head angle; when a patient mesh replaced them, the arch is upper_gum_m twice: a sphere about it). Where
  /// the shaft meets the gums when the operator levers on them.
  struct Capsule {
    eti::geometry::Pose local_pose;
    double radius_m = 0.0, half_length_m = 0.0;
  };
  std::vector<Capsule> blade_capsules;
  std::vector<Eigen::Vector3d> upper_gum_arch_m;
  double upper_gum_radius_m = 0.0;
  std::string scope_sensor = "scope_tracker", ett_sensor = "ett_tracker", hand_sensor = "hand_controller";
};
/// Reads the landmarks of `scene` with the skill's head angle and a full jaw opening applied.
OperatorScene make_operator_scene(const eti::airway::AirwayScene& scene, const OperatorSkill& skill);

/// The operator's plan, for tests and summaries.
struct OperatorPlan {
  /// Phase start times of one laryngoscopy: the tip passes the lips (insert_s), reaches its deepest, past the
  /// epiglottis (deep_s), is drawn back under it and lifts (lift_s), is aimed at the view and rocks while seeking it
  /// (search_s), has found it after the rocking and the repositions (hold_s), leaves (withdraw_s) and is outside the
  /// mouth again (out_s).
  struct Attempt {
    double insert_s = 0, deep_s = 0, lift_s = 0, search_s = 0, hold_s = 0, withdraw_s = 0, out_s = 0;
    double view = 0;                   // the share of the glottis sought
    std::vector<double> reposition_s;  // each: the view lost (blade eased back) and found again
    std::vector<double> slip_s;        // each: the tip slides off the epiglottis and is put back under it
    bool intubates = false;
  };
  double positioning_end_s = 0;
  std::vector<Attempt> attempts;
  double ett_start_s = 0, ett_placed_s = 0;  // the first push starts, the last push ends
  struct TubePass {
    double start_s, placed_s;
  };
  std::vector<TubePass> tube_passes;  // the first push, then the retries decided while the trial runs
  bool esophageal = false;
  double end_s = 0;
};

class SyntheticOperator final : public InputSource {
 public:
  SyntheticOperator(const OperatorScene& scene, const OperatorSkill& skill, std::uint64_t seed);
  const std::vector<SensorInfo>& sensors() const override { return sensors_; }
  std::string description() const override { return "synthetic:" + skill_.preset; }
  bool poll(double until_s, std::vector<SensorSample>& out) override;
  /// Steers the tube by sight during its insertion: the connector moves sideways so that the logged tip
  /// (probe ett_tip_position_m) follows the planned line despite the tube's sag. A short look after each push
  /// (probe ett_in_airway) decides a retry: the tube is pulled back out of the mouth and pushed again along the
  /// same line (with the steering learned so far), and the rest of the plan moves later by as much.
  void observe_frame(double time_s, const std::vector<std::string>& probe_names,
                     const std::vector<std::vector<double>>& probe_values) override;

  const OperatorPlan& plan() const { return plan_; }
  /// The planned poses (no tremor) at time t: laryngoscope heel frame and ETT connector frame, world; the ETT's
  /// with the steering observed so far.
  eti::geometry::Pose scope_pose(double t_s) const;
  eti::geometry::Pose ett_pose(double t_s) const;

 private:
  struct EttLine {
    Eigen::Vector3d tip_m, direction;  // where the tube's tip should be at a time, and the line it follows
  };
  EttLine ett_line(double t_s) const;
  /// The tip's planned path: from outside the mouth to the target box's centre, through the esophageal entrance
  /// for an esophageal miss below the sniffing position. Built once, when the plan is made.
  std::vector<Eigen::Vector3d> ett_path() const;
  /// One push of the tube: the tip along `path_m` in minimum-jerk strokes separated by pauses, from start_s to
  /// placed_s, each stroke peaking at the skill's tube speed.
  struct TubeStroke {
    double start_s = 0, end_s = 0, from_m = 0, to_m = 0;  // times; arc lengths along the path
  };
  struct TubePush {
    double start_s = 0, placed_s = 0;
    std::vector<Eigen::Vector3d> path_m;
    double length_m = 0;
    std::vector<TubeStroke> strokes;
  };
  TubePush make_push(std::vector<Eigen::Vector3d> path_m, double start_s) const;
  static double pushed_m(const TubePush& push, double t_s);  // the tip's arc length along the path at t_s
  /// The tip pulled straight back from where the push before aimed it to its start, from start_s to end_s.
  struct TubePull {
    double start_s = 0, end_s = 0;
    Eigen::Vector3d from_m, to_m, direction;
  };
  /// The laryngoscope's pose during an attempt's phases (outside the mouth before and after it).
  eti::geometry::Pose attempt_pose(const OperatorPlan::Attempt& attempt, double t_s) const;
  /// The blade lifting the epiglottis with its light on `share` of the glottis, its shaft sunk press_m into the gums.
  eti::geometry::Pose aimed_pose(double share, double press_m) const;
  double aim_share(const OperatorPlan::Attempt& attempt, double t_s) const;
  Eigen::Vector2d wander_rad(const OperatorPlan::Attempt& attempt, double t_s) const;
  double gum_press_m(const OperatorPlan::Attempt& attempt, double t_s) const;
  /// What the hand adds while the view is sought and held: rocking, repositions, slips, the lever on the gums.
  eti::geometry::Pose seeking_pose(const OperatorPlan::Attempt& attempt, const eti::geometry::Pose& aimed,
                                   double t_s) const;
  eti::geometry::Pose entering(const eti::geometry::Pose& pose, const OperatorPlan::Attempt& attempt, double t_s) const;
  double rocking_pitch_rad(const OperatorPlan::Attempt& attempt, double t_s) const;
  bool in_excursion(const OperatorPlan::Attempt& attempt, double t_s) const;
  void plan_attempts(std::mt19937_64& rng);
  void correct_view(double time_s, double observed_opening);
  EttLine push_line(const TubePush& push, double t_s) const;
  void plan_retry(double time_s);
  SensorSample make_sample(std::size_t sensor, std::int64_t index);
  OperatorScene scene_;
  OperatorSkill skill_;
  std::uint64_t seed_;
  OperatorPlan plan_;
  std::vector<SensorInfo> sensors_;
  std::vector<double> rates_hz_, clock_offsets_s_;
  std::vector<std::int64_t> next_index_;
  double rock_s_ = 0, reposition_s_ = 0, slip_s_ = 0;  // durations of the rocking, a reposition, a slip
  double view_correction_ = 0;                         // the share of the glottis the aim is moved by, learned by sight
  std::size_t corrected_attempt_ = 0;
  Eigen::Vector3d ett_steer_m_ = Eigen::Vector3d::Zero();  // the hand's sideways offset of the ETT connector
  std::vector<TubePush> pushes_;                           // the first from the plan (ett_path()), then the retries
  std::vector<TubePull> pulls_;                            // pulls_[k] comes between pushes_[k] and pushes_[k + 1]
  int retries_left_ = 0;
  std::size_t pushes_checked_ = 0;
};
}  // namespace eti::recorder
