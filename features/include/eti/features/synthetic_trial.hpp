#pragma once
// Small schema-valid trial logs without the simulator: the benchmark's 60-s trial, test logs with exactly the
// probe and event sequences a test needs, and demo input for the plots.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "eti/features/intervals.hpp"

namespace eti::features {

struct TrialLogContent {
  std::string trial_id = "T001", subject_id = "S01", session_id = "A", condition = "term";
  double dt_s = 1.0 / 60.0;
  std::size_t frame_count = 0;
  std::map<std::string, std::vector<double>> probes_f64;       // probes/<name>, one value per frame
  std::map<std::string, std::vector<std::uint8_t>> probes_u8;  // probes/<name>, one value per frame
  std::map<std::string, std::vector<double>> probes_vec3;      // probes/<name>, frames x 3
  std::optional<std::vector<double>> head_angle_rad;           // frames/controls (omitted when absent)
  std::vector<TimedEvent> events;                              // in time order
  std::optional<std::string> outcome_result = "trachea";       // outcome group (omitted when absent)
  std::optional<double> placement_time_s;
};

/// Writes the content as a trial log (atomically) that passes eti::schema::validate_trial_log.
void write_trial_log(const std::filesystem::path& path, const TrialLogContent& content);

struct SyntheticTrialOptions {
  double duration_s = 60.0;
  double frame_rate_hz = 60.0;
  std::uint64_t seed = 1;
  double rocking_amplitude_deg = 6.0;  // amplitude of the blade's pitch oscillation
  double noise_deg = 0.3;              // white noise on the angles
};

/// A plausible trial: two laryngoscope attempts, one ETT attempt ending in placement, one blade slip, a head
/// adjustment; every probe the features read. Timeline scales with duration_s.
TrialLogContent make_synthetic_trial(const SyntheticTrialOptions& options = {});
}  // namespace eti::features
