#include "eti/features/synthetic_trial.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/trial_log_writer.hpp"

namespace eti::features {
namespace fs = std::filesystem;
using schema::EventKind;

namespace {
using schema::TrialLogWriter;

schema::Attributes meta_attributes(const TrialLogContent& content) {
  schema::Attributes meta = {
      {"trial_id", content.trial_id},   {"subject_id", content.subject_id},     {"session_id", content.session_id},
      {"condition", content.condition}, {"tool_version", "features-synthetic"}, {"git_hash", "none"},
      {"build_flags", "none"},          {"start_utc", "2026-01-01T00:00:00Z"},  {"input_source", "synthetic:features"},
      {"scene_name", "synthetic"}};
  for (const char* one : {"seed", "substeps", "iterations", "threads"}) meta[one] = std::int64_t{1};
  meta["dt_s"] = content.dt_s;
  return meta;
}

// A whole dataset of rows at once (the trial is written offline, not streamed).
template <class T>
void put(TrialLogWriter& writer, const std::string& path, const std::vector<T>& rows) {
  writer.append_rows(writer.declare(path), std::span<const T>(rows));
}

// Writes the frames' tick, time and state hash; returns the last frame's time.
double write_frame_clock(TrialLogWriter& writer, const TrialLogContent& content) {
  const std::size_t frames = content.frame_count;
  std::vector<std::int64_t> tick(frames);
  std::vector<double> time(frames);
  std::vector<std::uint64_t> hash(frames);
  for (std::size_t i = 0; i < frames; ++i) {
    tick[i] = static_cast<std::int64_t>(i);
    time[i] = static_cast<double>(i) * content.dt_s;
    hash[i] = 0x9e3779b97f4a7c15ULL * (i + 1);
  }
  put(writer, "frames/tick", tick);
  put(writer, "frames/time_s", time);
  put(writer, "frames/state_hash", hash);
  return time.back();
}

// probes/<name> of the probe table, with one row per frame.
template <class T>
void put_probe(TrialLogWriter& writer, const std::string& name, const std::vector<T>& values, std::size_t frames) {
  const std::optional<schema::Probe> probe = schema::probe_from_name(name);
  if (!probe) throw Error(fmt::format("write_trial_log: '{}' is no probe of the schema", name));
  const std::size_t width = schema::info(*probe).width;
  if (values.size() != frames * width)
    throw Error(
        fmt::format("write_trial_log: {} has {} values for {} frames x {}", name, values.size(), frames, width));
  writer.append_rows(writer.declare(*probe), std::span<const T>(values));
}

// The head-angle controls (jaw and table at zero) and every probe stream.
void write_controls_and_probes(TrialLogWriter& writer, const TrialLogContent& content) {
  const std::size_t frames = content.frame_count;
  if (content.head_angle_rad) {
    if (content.head_angle_rad->size() != frames)
      throw Error(fmt::format("write_trial_log: head_angle_rad has {} values for {} frames",
                              content.head_angle_rad->size(), frames));
    const std::vector<double> zeros(frames, 0.0);
    put(writer, "frames/controls/head_angle_rad", *content.head_angle_rad);
    put(writer, "frames/controls/jaw_angle_rad", zeros);
    put(writer, "frames/controls/table_angle_rad", zeros);
  }
  for (const auto& [name, values] : content.probes_f64) put_probe(writer, name, values, frames);
  for (const auto& [name, values] : content.probes_u8) put_probe(writer, name, values, frames);
  for (const auto& [name, values] : content.probes_vec3) put_probe(writer, name, values, frames);
}

void write_events(TrialLogWriter& writer, const TrialLogContent& content) {
  std::vector<double> event_time, event_value;
  std::vector<std::int64_t> event_tick;
  std::vector<std::int32_t> event_kind;
  for (const TimedEvent& event : content.events) {
    event_time.push_back(event.time_s);
    event_tick.push_back(static_cast<std::int64_t>(std::floor(event.time_s / content.dt_s + 1e-9)));
    event_kind.push_back(event.kind);
    event_value.push_back(event.value);
  }
  put(writer, "events/time_s", event_time);
  put(writer, "events/tick", event_tick);
  put(writer, "events/kind", event_kind);
  put(writer, "events/value", event_value);
}

// Writes the log to `path`: finished with the outcome, or without one as an incomplete log (the `.partial` an
// unfinished writer leaves, under `path`).
void write_log_file(const fs::path& path, const TrialLogContent& content) {
  std::optional<schema::Outcome> outcome;
  if (content.outcome_result) {
    outcome = schema::outcome_from_name(*content.outcome_result);
    if (!outcome) throw Error(fmt::format("write_trial_log: '{}' is no outcome", *content.outcome_result));
  }
  {
    TrialLogWriter writer(path, meta_attributes(content), R"({"name": "synthetic"})");
    const double end_time_s = write_frame_clock(writer, content);
    write_controls_and_probes(writer, content);
    write_events(writer, content);
    if (outcome) {
      writer.finish({*outcome, end_time_s, content.placement_time_s});
      return;
    }
    writer.flush();
  }
  fs::rename(schema::partial_path_for(path), path);
}

// When things happen in the synthetic trial, as fractions of its duration T.
struct SyntheticTimeline {
  explicit SyntheticTimeline(double duration_s) : T(duration_s) {}
  double T;
  double a1 = 0.05 * T, b1 = 0.40 * T, a2 = 0.46 * T, b2 = 0.90 * T;  // laryngoscope attempts
  double ett_in = 0.66 * T, ett_out = 0.86 * T, placed = 0.83 * T;    // ETT attempt
  double slip_from = 0.60 * T, slip_to = 0.62 * T;                    // contact lost, blade stays in
  double head_at = 0.03 * T;
  static constexpr double kLiftOff_s = 0.1;  // the blade leaves the epiglottis as it is withdrawn: not a slip
};

// The probe streams and head angle of every frame, with seeded noise.
void fill_probes(const SyntheticTrialOptions& options, const SyntheticTimeline& when, TrialLogContent& content) {
  const std::size_t n = content.frame_count;
  const double T = when.T;
  const double a1 = when.a1, b1 = when.b1, a2 = when.a2, b2 = when.b2, ett_in = when.ett_in, ett_out = when.ett_out;
  constexpr double kLiftOff_s = SyntheticTimeline::kLiftOff_s;
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  constexpr double kRadPerDeg = std::numbers::pi / 180.0;
  std::vector<double> pitch(n), yaw(n), depth(n), force(n), glottic(n), head(n), velocity(3 * n, 0.0);
  std::vector<std::uint8_t> in_mouth(n), ett(n), contact(n);
  const double phase = std::uniform_real_distribution<double>(0.0, 2 * std::numbers::pi)(rng);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * content.dt_s;
    const bool in1 = t >= a1 && t < b1, in2 = t >= a2 && t < b2;
    in_mouth[i] = in1 || in2;
    const double progress = in1 ? (t - a1) / (b1 - a1) : in2 ? (t - a2) / (b2 - a2) : 0.0;
    const double bump = std::sin(std::numbers::pi * progress);
    depth[i] = in_mouth[i] ? 0.07 * std::sqrt(bump) : 0.0;
    force[i] = in_mouth[i] ? 1.5 + 2.5 * bump * bump + 0.2 * std::fabs(noise(rng)) : 0.0;
    glottic[i] = in_mouth[i] ? std::clamp(0.2 + 0.6 * bump + 0.02 * noise(rng), 0.0, 1.0) : 0.0;
    pitch[i] =
        (20.0 + 10.0 * progress + options.rocking_amplitude_deg * std::sin(2 * std::numbers::pi * 0.4 * t + phase) +
         options.noise_deg * noise(rng)) *
        kRadPerDeg;
    yaw[i] = (0.5 * options.rocking_amplitude_deg * std::sin(2 * std::numbers::pi * 0.25 * t) +
              options.noise_deg * noise(rng)) *
             kRadPerDeg;
    ett[i] = t >= ett_in && t < ett_out;
    if (ett[i]) {
      velocity[3 * i] = 0.06 * std::sin(std::numbers::pi * (t - ett_in) / (ett_out - ett_in));
      velocity[3 * i + 1] = 0.01 * noise(rng);
      velocity[3 * i + 2] = 0.02 * std::cos(std::numbers::pi * (t - ett_in) / (ett_out - ett_in));
    }
    contact[i] = ((t >= a1 + 0.1 * T && t < b1 - kLiftOff_s) || (t >= a2 + 0.05 * T && t < b2 - kLiftOff_s)) &&
                 !(t >= when.slip_from && t < when.slip_to);
    head[i] = t >= when.head_at ? 0.35 : 0.0;
  }
  content.probes_u8 = {{"blade_in_mouth", in_mouth}, {"ett_in_mouth", ett}, {"blade_on_epiglottis", contact}};
  content.probes_f64 = {{"blade_pitch_rad", pitch},
                        {"blade_yaw_rad", yaw},
                        {"insertion_depth_m", depth},
                        {"gum_force_N", force},
                        {"glottic_opening_frac", glottic}};
  content.probes_vec3 = {{"ett_tip_velocity_m_per_s", velocity}};
  content.head_angle_rad = head;
}

// Events at the frame times where the states change, in time order.
void fill_events(const SyntheticTimeline& when, TrialLogContent& content) {
  const double T = when.T;
  constexpr double kLiftOff_s = SyntheticTimeline::kLiftOff_s;
  const double end_s = static_cast<double>(content.frame_count - 1) * content.dt_s;
  auto frame_time = [&](double t) { return std::ceil(t / content.dt_s - 1e-9) * content.dt_s; };
  content.events = {{0.0, code(EventKind::trial_start), 0.0},
                    {frame_time(when.head_at), code(EventKind::head_adjust), 0.35},
                    {frame_time(when.a1), code(EventKind::blade_insertion), 0.0},
                    {frame_time(when.a1 + 0.1 * T), code(EventKind::epiglottis_contact_start), 0.0},
                    {frame_time(when.b1 - kLiftOff_s), code(EventKind::epiglottis_contact_end), 0.0},
                    {frame_time(when.b1), code(EventKind::blade_withdrawal), 0.0},
                    {frame_time(when.a2), code(EventKind::blade_insertion), 0.0},
                    {frame_time(when.a2 + 0.05 * T), code(EventKind::epiglottis_contact_start), 0.0},
                    {frame_time(when.slip_from), code(EventKind::epiglottis_contact_end), 0.0},
                    {frame_time(when.slip_to), code(EventKind::epiglottis_contact_start), 0.0},
                    {frame_time(when.ett_in), code(EventKind::ett_insertion), 0.0},
                    {frame_time(when.placed), code(EventKind::ett_placed), 0.0},
                    {frame_time(when.b2 - kLiftOff_s), code(EventKind::epiglottis_contact_end), 0.0},
                    {frame_time(when.ett_out), code(EventKind::ett_withdrawal), 0.0},
                    {frame_time(when.b2), code(EventKind::blade_withdrawal), 0.0},
                    {end_s, code(EventKind::outcome), static_cast<double>(code(schema::Outcome::trachea))},
                    {end_s, code(EventKind::trial_end), 0.0}};
  std::stable_sort(content.events.begin(), content.events.end(),
                   [](const TimedEvent& a, const TimedEvent& b) { return a.time_s < b.time_s; });
  content.placement_time_s = frame_time(when.placed);
}
}  // namespace

void write_trial_log(const fs::path& path, const TrialLogContent& content) {
  if (content.frame_count == 0) throw Error("write_trial_log: no frames");
  write_file_atomically(path, [&](const fs::path& temp) { write_log_file(temp, content); });
}

TrialLogContent make_synthetic_trial(const SyntheticTrialOptions& options) {
  if (!(options.duration_s >= 10.0) || !(options.frame_rate_hz > 0))
    throw Error("synthetic trial: duration must be >= 10 s and the frame rate > 0");
  TrialLogContent content;
  content.dt_s = 1.0 / options.frame_rate_hz;
  content.frame_count = static_cast<std::size_t>(std::llround(options.duration_s * options.frame_rate_hz));
  const SyntheticTimeline when(options.duration_s);
  fill_probes(options, when, content);
  fill_events(when, content);
  content.outcome_result = "trachea";
  return content;
}
}  // namespace eti::features
