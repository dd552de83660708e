#pragma once
// Writes small, schema-valid trial logs for tests (no simulator involved).
#include <cstdint>
#include <filesystem>
#include <string>

namespace eti::test {

/// A fresh, empty directory under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

struct MinimalLogOptions {
  int frame_count = 120;  // 2 s at 60 Hz
  double dt_s = 1.0 / 60.0;
  int sensor_samples = 240;  // 120 Hz tracker
  bool with_probes = true;
  bool with_outcome = true;
  std::string subject_id = "S01";
  std::string trial_id = "T001";
};

/// Writes a complete, valid trial log: meta, scene, one sensor, frames, controls, one instrument, probes,
/// events, outcome.
void write_minimal_trial_log(const std::filesystem::path& path, const MinimalLogOptions& options = {});
}  // namespace eti::test
