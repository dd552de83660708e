#pragma once
// An example trial log drawn from analytic curves: a schema-complete file for demos, documentation and format
// checks while no simulator drives the recorder. It is labelled as such (meta/input_source = "example:analytic").
#include <cstdint>
#include <filesystem>
#include <string>

namespace eti::recorder {

struct ExampleTrial {
  std::string trial_id = "demo-001";
  std::string subject_id = "demo-subject";
  std::string session_id = "demo";
  std::string condition = "term";
  std::string scene_text;  // the scene description stored in /scene/text (required)
  std::uint64_t seed = 1;  // noise and timing jitter
  double duration_s = 30.0;
  double dt_s = 1.0 / 60.0;
  double skill = 0.5;  // 0 = novice (slow, more rocking, two attempts), 1 = expert
};

/// Writes the example log atomically to `path`.
void write_example_log(const std::filesystem::path& path, const ExampleTrial& trial);
}  // namespace eti::recorder
