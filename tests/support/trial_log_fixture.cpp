#include "trial_log_fixture.hpp"

#include <fmt/format.h>

#include <cmath>
#include <random>
#include <vector>

#include "eti/common/h5.hpp"
#include "eti/schema/trial_log.hpp"

namespace eti::test {
namespace fs = std::filesystem;

TempDir::TempDir() {
  std::random_device entropy;
  path_ = fs::temp_directory_path() / ("eti-test-" + std::to_string(entropy()) + std::to_string(entropy()));
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ignored;
  fs::remove_all(path_, ignored);
}

void write_minimal_trial_log(const fs::path& path, const MinimalLogOptions& options) {
  h5::Handle file = h5::create_file(path);
  const hid_t root = file.get();
  h5::write_attribute(root, "schema_name", schema::kTrialLogName);
  h5::write_attribute(root, "schema_version", fmt::format("{}.{}", schema::kTrialLogMajor, schema::kTrialLogMinor));
  h5::write_attribute(root, "created_utc", "2026-01-01T00:00:00Z");

  h5::Handle meta = h5::require_group(root, "meta");
  for (auto [name, value] : {std::pair{"trial_id", options.trial_id}, std::pair{"subject_id", options.subject_id},
                             std::pair<const char*, std::string>{"session_id", "A"},
                             std::pair<const char*, std::string>{"condition", "term"},
                             std::pair<const char*, std::string>{"tool_version", "test"},
                             std::pair<const char*, std::string>{"git_hash", "test"},
                             std::pair<const char*, std::string>{"build_flags", "test"},
                             std::pair<const char*, std::string>{"start_utc", "2026-01-01T00:00:00Z"},
                             std::pair<const char*, std::string>{"input_source", "synthetic:test"},
                             std::pair<const char*, std::string>{"scene_name", "test"}})
    h5::write_attribute(meta.get(), name, value);
  h5::write_attribute(meta.get(), "seed", std::int64_t{7});
  h5::write_attribute(meta.get(), "dt_s", options.dt_s);
  h5::write_attribute(meta.get(), "substeps", std::int64_t{4});
  h5::write_attribute(meta.get(), "iterations", std::int64_t{2});
  h5::write_attribute(meta.get(), "threads", std::int64_t{1});

  h5::Handle scene = h5::require_group(root, "scene");
  h5::write_attribute(scene.get(), "format", "json");
  h5::write_string_dataset(root, "scene/text", R"({"name": "test"})");

  h5::require_group(root, "inputs");
  const auto samples = static_cast<hsize_t>(options.sensor_samples);
  const double sample_dt = options.frame_count * options.dt_s / options.sensor_samples;
  std::vector<double> device_time(samples), receive_time(samples), position(samples * 3), orientation(samples * 4);
  std::vector<std::int64_t> sim_tick(samples);
  for (hsize_t i = 0; i < samples; ++i) {
    device_time[i] = 100.0 + i * sample_dt;
    receive_time[i] = i * sample_dt + 0.002;
    sim_tick[i] = static_cast<std::int64_t>(std::floor(receive_time[i] / options.dt_s));
    position[3 * i] = 0.01 * std::sin(0.5 * i * sample_dt);
    position[3 * i + 1] = 0.02;
    position[3 * i + 2] = -0.05 + 0.001 * i * sample_dt;
    orientation[4 * i] = 1.0;
  }
  h5::Handle sensor = h5::require_group(root, "inputs/scope_tracker");
  h5::write_attribute(sensor.get(), "kind", "em_tracker");
  h5::write_attribute(sensor.get(), "rate_hz", 1.0 / sample_dt);
  h5::write_dataset(root, "inputs/scope_tracker/device_time_s", device_time, {samples}, "s");
  h5::write_dataset(root, "inputs/scope_tracker/receive_time_s", receive_time, {samples}, "s");
  h5::write_dataset(root, "inputs/scope_tracker/sim_tick", sim_tick, {samples}, "tick");
  h5::write_dataset(root, "inputs/scope_tracker/position_m", position, {samples, 3}, "m");
  h5::write_dataset(root, "inputs/scope_tracker/orientation_wxyz", orientation, {samples, 4}, "1");

  const auto frames = static_cast<hsize_t>(options.frame_count);
  std::vector<std::int64_t> tick(frames);
  std::vector<double> time(frames), zeros(frames, 0.0), head(frames), depth(frames), force(frames), pitch(frames),
      glottic(frames), frame_position(frames * 3, 0.0), frame_orientation(frames * 4, 0.0);
  std::vector<std::uint64_t> hash(frames);
  std::vector<std::uint8_t> in_mouth(frames);
  for (hsize_t i = 0; i < frames; ++i) {
    tick[i] = static_cast<std::int64_t>(i);
    time[i] = i * options.dt_s;
    hash[i] = 0x9e3779b97f4a7c15ULL * (i + 1);
    head[i] = 0.3;
    const double phase = static_cast<double>(i) / frames;
    in_mouth[i] = phase > 0.1 && phase < 0.9 ? 1 : 0;
    depth[i] = in_mouth[i] ? 0.06 * std::sin(M_PI * (phase - 0.1) / 0.8) : 0.0;
    force[i] = in_mouth[i] ? 2.0 + std::sin(10 * phase) : 0.0;
    pitch[i] = 0.2 * std::sin(8 * M_PI * phase);
    glottic[i] = in_mouth[i] ? 0.5 + 0.4 * std::sin(M_PI * phase) : 0.0;
    frame_orientation[4 * i] = 1.0;
  }
  h5::write_dataset(root, "frames/tick", tick, {frames}, "tick");
  h5::write_dataset(root, "frames/time_s", time, {frames}, "s");
  h5::write_dataset(root, "frames/state_hash", hash, {frames}, "1");
  h5::write_dataset(root, "frames/controls/head_angle_rad", head, {frames}, "rad");
  h5::write_dataset(root, "frames/controls/jaw_angle_rad", zeros, {frames}, "rad");
  h5::write_dataset(root, "frames/controls/table_angle_rad", zeros, {frames}, "rad");
  h5::write_dataset(root, "frames/instruments/laryngoscope/kinematic_position_m", frame_position, {frames, 3}, "m");
  h5::write_dataset(root, "frames/instruments/laryngoscope/kinematic_orientation_wxyz", frame_orientation, {frames, 4},
                    "1");

  if (options.with_probes) {
    h5::write_dataset(root, "probes/blade_in_mouth", in_mouth, {frames}, "1");
    h5::write_dataset(root, "probes/gum_force_N", force, {frames}, "N");
    h5::write_dataset(root, "probes/insertion_depth_m", depth, {frames}, "m");
    h5::write_dataset(root, "probes/blade_pitch_rad", pitch, {frames}, "rad");
    h5::write_dataset(root, "probes/blade_yaw_rad", zeros, {frames}, "rad");
    h5::write_dataset(root, "probes/glottic_opening_frac", glottic, {frames}, "1");
    h5::write_string_list(root, "probes/labels", {"tongue", "epiglottis", "glottis"});
  }

  const double first_in = 0.1 * options.frame_count * options.dt_s;
  const double last_in = 0.9 * options.frame_count * options.dt_s;
  std::vector<double> event_time = {0.0, first_in, last_in, time.back()};
  std::vector<std::int64_t> event_tick;
  for (double t : event_time) event_tick.push_back(static_cast<std::int64_t>(std::lround(t / options.dt_s)));
  std::vector<std::int32_t> event_kind = {0, 2, 3, 1};
  std::vector<double> event_value(event_time.size(), 0.0);
  const hsize_t events = event_time.size();
  h5::write_dataset(root, "events/time_s", event_time, {events}, "s");
  h5::write_dataset(root, "events/tick", event_tick, {events}, "tick");
  h5::write_dataset(root, "events/kind", event_kind, {events}, "1");
  h5::write_dataset(root, "events/value", event_value, {events}, "1");

  if (options.with_outcome) {
    h5::Handle outcome = h5::require_group(root, "outcome");
    h5::write_attribute(outcome.get(), "result", "trachea");
    h5::write_attribute(outcome.get(), "end_time_s", time.back());
  }
}
}  // namespace eti::test
