#pragma once
// The record loop: reads an input source, steps a Simulation frame by frame and streams the complete trial log
// (data-schema/trial-log-v1.json) as it goes: meta, scene text, every raw sample with its three time bases, per-frame
// hashes, instrument poses, controls and probes, events, periodic eti-trial-state-2 snapshots (the whole trial state),
// and the outcome.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "eti/recorder/input_source.hpp"
#include "eti/recorder/simulation.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::recorder {

struct RecordOptions {
  std::string trial_id = "trial";
  std::string subject_id = "subject";
  std::string session_id = "session";
  std::string condition = "default";
  std::int64_t seed = 1;
  int threads = 1;
  int snapshot_every_frames = 60;
  int flush_every_frames = 30;
  double max_duration_s = 600.0;  // a trial ends when its source ends or after this long
  std::string scene_text;         // stored in /scene/text; the Simulation must have been built from it
  /// Moves an interrupted recording's `.partial` aside instead of refusing (`eti record --force`).
  bool move_aside_abandoned_partial = false;
  /// Called after every flush (frames so far, trial time); for progress lines.
  std::function<void(std::int64_t frames, double time_s)> on_flush;
  /// Called with one-line notices for the terminal: a live source's simulation running behind real time (at most one
  /// line per kLagNoticeInterval_s) and its disconnect.
  std::function<void(const std::string& line)> on_notice;
  /// Called after every frame is logged, with its record and the simulation at the end of the frame (for a live
  /// view; it may feed the input source before the next poll).
  std::function<void(const FrameRecord& record, const Simulation& simulation)> on_frame;
};

struct RecordResult {
  std::filesystem::path path;
  std::int64_t frames = 0;
  std::int64_t samples = 0;
  std::int64_t snapshots = 0;
  schema::LoggedOutcome outcome;
  double wall_s = 0;              // wall time of the whole recording
  double flush_wall_s = 0;        // of which in flush()
  double max_realtime_lag_s = 0;  // a live source: the most any frame started behind its clock (frames/realtime_lag_s)
};

/// A live trial's frame that starts more than this behind real time is reported (RecordOptions::on_notice).
inline constexpr double kLagNotice_s = 0.1;
/// At most one lag notice per this much wall time.
inline constexpr double kLagNoticeInterval_s = 5.0;

/// Records one trial to `path` (streamed to `path.partial`, renamed when finished). A source that ends by
/// disconnecting closes the log with outcome "aborted". A live source with a clock (InputSource::clock_s) gets
/// frames/realtime_lag_s and every frame's feed_back. Throws eti::Error; a failure mid-trial leaves the .partial
/// file (readable up to the last flush), never a file under the final name.
RecordResult record_trial(const std::filesystem::path& path, Simulation& simulation, InputSource& source,
                          const RecordOptions& options);
}  // namespace eti::recorder
