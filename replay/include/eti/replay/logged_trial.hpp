#pragma once
// What the views need from a trial log (data-schema/trial-log-v1.json), read once: identity, the scene text,
// frame times, controls, instrument poses and the probes and events the overlays show. Optional datasets the log
// does not have stay empty.
#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "eti/geometry/pose.hpp"

namespace eti::render {

struct LoggedInstrument {
  std::vector<geometry::Pose> poses;  // one per frame (kinematic pose)
};

struct LoggedEvent {
  double time_s = 0;
  int kind = 0;
  double value = 0;
};

struct LoggedTrial {
  std::string trial_id, subject_id, session_id, condition;
  std::string scene_text;
  double dt_s = 0;
  std::vector<double> time_s;  // frames
  std::vector<double> head_angle_rad, jaw_angle_rad, table_angle_rad;
  std::map<std::string, LoggedInstrument> instruments;
  // probes (empty when absent)
  std::vector<double> gum_force_N, glottic_opening_frac, insertion_depth_m;
  std::vector<Eigen::Vector3d> blade_tip_m, sightline_hit_m;
  std::vector<int> sightline_label;
  std::vector<std::string> labels;
  std::vector<LoggedEvent> events;
  std::string outcome;  // outcome/result, "" when absent
  std::optional<double> outcome_time_s;

  size_t frame_count() const { return time_s.size(); }
  /// The last frame at or before `time_s` (clamped to the first and last frames).
  size_t frame_at(double time_s) const;
};

/// Reads a trial log; throws eti::Error (one line) for a file that is not a readable trial log or whose per-frame
/// datasets do not have one row per frame.
LoggedTrial read_logged_trial(const std::filesystem::path& path);

/// Event kind names of the schema's event_kind enum ("trial_start", ...); "event N" for unknown codes.
std::string event_kind_name(int kind);
}  // namespace eti::render
