#pragma once
// Log housekeeping: a human summary of a log, and recovery of a killed recording.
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

/// Turns a killed recording (`x.h5.partial`) into a finished log at `output`: every object is copied into a fresh,
/// normally closed file, datasets are cut to their complete rows, and the outcome says `aborted` with
/// `recovered = 1`. `hdf5_1_8_format` writes the oldest file format (for MATLAB before R2021b and other
/// HDF5 1.8 readers). The input is never modified; the output is written atomically.
void recover_log(const std::filesystem::path& input, const std::filesystem::path& output, bool hdf5_1_8_format);
}  // namespace eti::recorder
