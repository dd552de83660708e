#include "eti/features/intervals.hpp"

#include <algorithm>

namespace eti::features {

std::vector<FrameRun> runs_of(std::span<const std::uint8_t> mask) {
  std::vector<FrameRun> runs;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (mask[i] == 0) continue;
    if (!runs.empty() && runs.back().last + 1 == i)
      runs.back().last = i;
    else
      runs.push_back({i, i});
  }
  return runs;
}

double run_duration_s(const FrameRun& run, std::span<const double> time_s, double dt_s) {
  return time_s[run.last] - time_s[run.first] + dt_s;
}

double gap_duration_s(const FrameRun& before, const FrameRun& after, std::span<const double> time_s, double dt_s) {
  return time_s[after.first] - time_s[before.last] - dt_s;
}

std::vector<FrameRun> debounce(const std::vector<FrameRun>& runs, std::span<const double> time_s, double dt_s,
                               double min_duration_s, double min_gap_s) {
  std::vector<FrameRun> merged;
  for (const FrameRun& run : runs) {
    if (!merged.empty() && gap_duration_s(merged.back(), run, time_s, dt_s) < min_gap_s - kDurationTolerance_s)
      merged.back().last = run.last;
    else
      merged.push_back(run);
  }
  std::vector<FrameRun> kept;
  for (const FrameRun& run : merged)
    if (run_duration_s(run, time_s, dt_s) >= min_duration_s - kDurationTolerance_s) kept.push_back(run);
  return kept;
}

std::vector<std::uint8_t> mask_from_events(std::span<const TimedEvent> events, std::int32_t start_kind,
                                           std::int32_t stop_kind, std::span<const double> time_s) {
  std::vector<std::uint8_t> mask(time_s.size(), 0);
  bool on = false;
  double start_time = 0.0;
  auto fill = [&](double from, double to) {
    auto begin = std::lower_bound(time_s.begin(), time_s.end(), from);
    auto end = std::lower_bound(time_s.begin(), time_s.end(), to);
    for (auto it = begin; it < end; ++it) mask[static_cast<std::size_t>(it - time_s.begin())] = 1;
  };
  for (const TimedEvent& event : events) {
    if (event.kind == start_kind && !on) {
      on = true;
      start_time = event.time_s;
    } else if (event.kind == stop_kind && on) {
      on = false;
      fill(start_time, event.time_s);
    }
  }
  if (on && !time_s.empty()) {
    auto begin = std::lower_bound(time_s.begin(), time_s.end(), start_time);
    for (auto it = begin; it < time_s.end(); ++it) mask[static_cast<std::size_t>(it - time_s.begin())] = 1;
  }
  return mask;
}

std::vector<std::uint8_t> mask_of_runs(const std::vector<FrameRun>& runs, std::size_t frame_count) {
  std::vector<std::uint8_t> mask(frame_count, 0);
  for (const FrameRun& run : runs)
    for (std::size_t i = run.first; i <= run.last && i < frame_count; ++i) mask[i] = 1;
  return mask;
}
}  // namespace eti::features
