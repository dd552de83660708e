#pragma once
// Deterministic replay verification: rebuild the Simulation from the log's scene text, feed it the logged input
// samples frame by frame (each sample to the frame that consumed it) and check every frame's instrument poses,
// state hash, controls, probes and events against the log bit for bit. A seek (`from_s`) starts at the nearest
// snapshot at or before that time.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "eti/recorder/simulation.hpp"

namespace eti::recorder {

struct VerifyOptions {
  int threads = 1;
  std::optional<double> from_s;  // verify from the frame at this time on, starting at the nearest earlier snapshot
  /// Called after every replayed frame with the frames replayed so far and the frames to replay; for progress lines.
  std::function<void(std::int64_t done, std::int64_t total)> progress;
};

struct VerifyResult {
  bool identical = false;
  std::int64_t frame_count = 0;      // frames in the log
  std::int64_t first_frame = 0;      // first frame replayed
  std::int64_t frames_checked = 0;   // frames replayed and compared
  std::int64_t snapshot_tick = -1;   // the snapshot the replay started from (-1: the initial state)
  std::int64_t mismatch_frame = -1;  // first differing frame, -1 when identical
  std::string mismatch_stream;       // e.g. "frames/state_hash", "probes/gum_force_N"
  std::string message;               // one line: what differs, or a summary
  double wall_s = 0;                 // the whole verification
  double setup_wall_s = 0;   // of which: rebuilding the scene and reading the log (once, before the first frame)
  double replay_wall_s = 0;  // of which: replaying and comparing the frames (what compares with recording them)
};

/// Verifies `path` (a finished or .partial log). Throws eti::Error for an unreadable log, a scene the factory
/// cannot build, or a log recorded from another scene model (a clear refusal naming both fingerprints).
VerifyResult verify_log(const std::filesystem::path& path, const SimulationFactory& factory,
                        const VerifyOptions& options);
}  // namespace eti::recorder
