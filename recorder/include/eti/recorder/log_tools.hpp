#pragma once
// A human summary of a trial log (`eti log info`); `eti log recover` is schema::recover_trial_log.
#include <filesystem>
#include <string>
#include <vector>

namespace eti::recorder {

struct LogSummary {
  std::string trial_id, subject_id, session_id, condition, scene_name, input_source, tool_version, git_hash;
  std::string schema_version;
  std::string outcome;  // result, or "incomplete" when the log has no outcome
  long long frame_count = 0;
  double dt_s = 0;
  double duration_s = 0;
  long long seed = 0;
  std::vector<std::string> streams;  // one line each: "inputs/scope_tracker: 3600 samples, em_tracker at 120 Hz"
  std::uintmax_t file_bytes = 0;
};

/// Reads the summary; throws eti::Error for an unreadable or invalid log.
LogSummary summarize_log(const std::filesystem::path& path);
std::string format_summary(const LogSummary& summary);

}  // namespace eti::recorder
