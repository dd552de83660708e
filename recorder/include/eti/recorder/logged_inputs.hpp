#pragma once
// The input samples of a trial log, each assigned to the frame that consumed it: what a re-simulation feeds its
// Simulation (replay verification, re-simulated views).
#include <cstddef>
#include <utility>
#include <vector>

#include "eti/recorder/input_source.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::recorder {
struct LoggedInputs {
  std::vector<SensorInfo> sensors;
  /// Per frame, the last sample of each sensor consumed by that frame (sensor index, sample), in sensor order.
  std::vector<std::vector<std::pair<std::size_t, SensorSample>>> consumed;
};

/// Reads /inputs of a trial log for `frame_count` frames; samples of a frame in flight (sim_tick past the last
/// frame) are left out.
LoggedInputs read_logged_inputs(const schema::TrialLogReader& log, std::size_t frame_count);
}  // namespace eti::recorder
