#pragma once
// The parts of a trial log (data-schema/trial-log-v1.json) the features are computed from. Reading never needs
// the simulator. A log that cannot be read at all (not HDF5, truncated, wrong schema version, no frames) throws
// eti::Error; an optional stream that is absent or unusable is kept as a reason instead of values.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "eti/features/intervals.hpp"

namespace eti::features {

/// One per-frame stream: values (frames x width, row-major) or the reason it is unavailable.
template <class T>
struct Stream {
  std::vector<T> values;
  std::string missing_reason;  // empty when values are usable
  bool available() const { return missing_reason.empty(); }
};

struct TrialStreams {
  std::string trial_id, subject_id, session_id, condition;
  std::string outcome = "none";  // none | trachea | esophagus | aborted
  double dt_s = 0.0;
  std::vector<double> time_s;  // frames/time_s
  std::vector<TimedEvent> events;
  std::optional<double> placement_time_s;  // outcome/placement_time_s
  std::optional<double> end_time_s;        // outcome/end_time_s

  Stream<std::uint8_t> blade_in_mouth, ett_in_mouth, blade_on_epiglottis;
  Stream<double> gum_force_N, insertion_depth_m, blade_pitch_rad, blade_yaw_rad, glottic_opening_frac;
  Stream<double> ett_tip_velocity_m_per_s;  // frames x 3
  Stream<double> head_angle_rad;            // frames/controls/head_angle_rad

  std::size_t frame_count() const { return time_s.size(); }
};

/// Reads a trial log; throws eti::Error (one line, naming the file) when the log as a whole is unusable.
TrialStreams read_trial_streams(const std::filesystem::path& path);
}  // namespace eti::features
