#pragma once
// Runs of a per-frame 0/1 state ("blade in the mouth", "blade on the epiglottis") and their hysteresis.
// A run covers frames [first, last]; it lasts t[last] - t[first] + dt and the gap between runs a and b lasts
// t[b.first] - t[a.last] - dt, so k frames always last k * dt. Durations are compared with a 1e-9 s tolerance.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace eti::features {

inline constexpr double kDurationTolerance_s = 1e-9;

struct FrameRun {
  std::size_t first = 0;  // first frame in the state
  std::size_t last = 0;   // last frame in the state (inclusive)
};

/// Maximal runs of nonzero values.
std::vector<FrameRun> runs_of(std::span<const std::uint8_t> mask);

double run_duration_s(const FrameRun& run, std::span<const double> time_s, double dt_s);
double gap_duration_s(const FrameRun& before, const FrameRun& after, std::span<const double> time_s, double dt_s);

/// Hysteresis: first merges runs separated by a gap shorter than min_gap_s, then drops runs shorter than
/// min_duration_s.
std::vector<FrameRun> debounce(const std::vector<FrameRun>& runs, std::span<const double> time_s, double dt_s,
                               double min_duration_s, double min_gap_s);

struct TimedEvent {
  double time_s = 0.0;
  std::int32_t kind = 0;
  double value = 0.0;
};

/// A per-frame mask from start/stop events: frames with start <= t < stop are 1. A start while already on and a
/// stop while off are ignored; a start with no stop lasts to the end.
std::vector<std::uint8_t> mask_from_events(std::span<const TimedEvent> events, std::int32_t start_kind,
                                           std::int32_t stop_kind, std::span<const double> time_s);

/// 1 for frames inside any run.
std::vector<std::uint8_t> mask_of_runs(const std::vector<FrameRun>& runs, std::size_t frame_count);
}  // namespace eti::features
