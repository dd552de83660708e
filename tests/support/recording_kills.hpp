#pragma once
// Kills `eti record` at chosen or random points and sorts what each kill left: a finished log, a `.partial` that
// `eti log recover` closes, nothing yet (killed before the recording began), or a lost recording.
#include <filesystem>
#include <string>

namespace eti::test {

struct KilledRecording {
  bool killed = false;  // false: the command ended before the kill
  double wall_s = 0;
};

/// Runs `executable arguments` and kills it with SIGKILL `after_s` seconds after `partial` (the recording's
/// `.partial`) appears, so the kill lands at the same point of the recording however slowly the command starts on a
/// loaded machine. Not killed when the command ends first.
KilledRecording kill_recording(const std::string& executable, const std::string& arguments,
                               const std::filesystem::path& partial, double after_s);

struct KillOutcomes {
  int finished = 0;     // a finished log that validates with every frame
  int recovered = 0;    // a .partial that `eti log recover` closed into a valid log
  int not_started = 0;  // killed before any frame was flushed: nothing to keep
  int lost = 0;         // anything else
  std::string details;  // one line per lost recording
  std::string summary() const;
};

/// Records `count` capsule-pusher trials into `directory`, each killed at a random point between the moment its
/// `.partial` appears and just after the time a whole recording takes from then (so some kills land in the close),
/// and sorts the results.
KillOutcomes kill_at_random_points(const std::string& executable, const std::filesystem::path& directory, int count,
                                   unsigned seed);
}  // namespace eti::test
