#include "eti/replay/logged_trial.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

#include "eti/common/error.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::render {
namespace {
using schema::Probe;

// A per-frame column: one row per frame, or nothing when the log lacks it.
template <typename T>
std::vector<T> frame_rows(std::optional<schema::Rows<T>> rows, size_t frames, const std::string& what,
                          const std::string& log) {
  if (!rows) return {};
  if (rows->rows != frames)
    throw Error(fmt::format("{}: {} has shape that is not [{}{}]", log, what, frames,
                            rows->width > 1 ? fmt::format(", {}", rows->width) : ""));
  return std::move(rows->values);
}

std::vector<double> control_rows(const schema::TrialLogReader& file, schema::Control control, size_t frames) {
  std::optional<std::vector<double>> values = file.control(control);
  if (!values) return {};
  const std::uint64_t rows = values->size();
  return frame_rows<double>(schema::Rows<double>{std::move(*values), rows, 1}, frames,
                            fmt::format("frames/controls/{}", schema::name(control)), file.path().string());
}

template <typename T>
std::vector<T> probe_rows(const schema::TrialLogReader& file, Probe probe, size_t frames) {
  return frame_rows<T>(file.probe<T>(probe), frames, fmt::format("probes/{}", schema::info(probe).name),
                       file.path().string());
}

std::vector<Eigen::Vector3d> as_points(const std::vector<double>& flat) {
  std::vector<Eigen::Vector3d> points(flat.size() / 3);
  for (size_t i = 0; i < points.size(); ++i) points[i] = Eigen::Vector3d(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]);
  return points;
}

void read_instruments(const schema::TrialLogReader& file, size_t frames, LoggedTrial& trial) {
  const std::string name = file.path().string();
  for (const std::string& instrument : file.instrument_names()) {
    schema::InstrumentRows rows = file.instrument(instrument);
    const std::string base = "frames/instruments/" + instrument;
    const auto position =
        frame_rows<double>(std::move(rows.kinematic_position_m), frames, base + "/kinematic_position_m", name);
    const auto orientation = frame_rows<double>(std::move(rows.kinematic_orientation_wxyz), frames,
                                                base + "/kinematic_orientation_wxyz", name);
    LoggedInstrument& out = trial.instruments[instrument];
    out.poses.resize(frames);
    for (size_t i = 0; i < frames; ++i) {
      out.poses[i].position = Eigen::Vector3d(position[3 * i], position[3 * i + 1], position[3 * i + 2]);
      Eigen::Quaterniond q(orientation[4 * i], orientation[4 * i + 1], orientation[4 * i + 2], orientation[4 * i + 3]);
      // A logged zero quaternion (a tool never seen) renders at identity rather than as NaN.
      out.poses[i].orientation = q.norm() > 1e-9 ? q.normalized() : Eigen::Quaterniond::Identity();
    }
  }
}

void read_probes(const schema::TrialLogReader& file, size_t frames, LoggedTrial& trial) {
  trial.gum_force_N = probe_rows<double>(file, Probe::gum_force_N, frames);
  trial.glottic_opening_frac = probe_rows<double>(file, Probe::glottic_opening_frac, frames);
  trial.insertion_depth_m = probe_rows<double>(file, Probe::insertion_depth_m, frames);
  trial.blade_tip_m = as_points(probe_rows<double>(file, Probe::blade_tip_position_m, frames));
  trial.sightline_hit_m = as_points(probe_rows<double>(file, Probe::sightline_hit_m, frames));
  for (std::int32_t label : probe_rows<std::int32_t>(file, Probe::sightline_label, frames))
    trial.sightline_label.push_back(label);
  trial.labels = file.probe_labels();
}
}  // namespace

size_t LoggedTrial::frame_at(double t) const {
  if (time_s.empty()) throw Error("trial log has no frames");
  const auto after = std::upper_bound(time_s.begin(), time_s.end(), t + 1e-9);
  return after == time_s.begin() ? 0 : static_cast<size_t>(after - time_s.begin()) - 1;
}

LoggedTrial read_logged_trial(const std::filesystem::path& path) {
  const std::string name = path.string();
  const schema::TrialLogReader file(path);
  LoggedTrial trial;
  try {
    trial.trial_id = file.required_meta_text("trial_id");
    trial.subject_id = file.required_meta_text("subject_id");
    trial.session_id = file.required_meta_text("session_id");
    trial.condition = file.required_meta_text("condition");
    trial.dt_s = file.required_meta_number("dt_s");
    trial.scene_text = file.scene_text();
    trial.time_s = file.frame_times_s();
  } catch (const Error& error) {
    std::string_view problem = error.what();
    if (problem.starts_with(name + ": ")) problem.remove_prefix(name.size() + 2);
    throw Error(fmt::format("{}: not a complete trial log: {}", name, problem));
  }
  const size_t frames = trial.time_s.size();
  if (frames == 0) throw Error(fmt::format("{}: the log has no frames", name));
  trial.head_angle_rad = control_rows(file, schema::Control::head_angle_rad, frames);
  trial.jaw_angle_rad = control_rows(file, schema::Control::jaw_angle_rad, frames);
  trial.table_angle_rad = control_rows(file, schema::Control::table_angle_rad, frames);
  read_instruments(file, frames, trial);
  read_probes(file, frames, trial);
  for (const schema::LoggedEvent& event : file.events())
    trial.events.push_back({event.time_s, code(event.kind), event.value});
  if (const std::optional<schema::LoggedOutcome> outcome = file.outcome()) {
    trial.outcome = schema::name(outcome->result);
    trial.outcome_time_s = outcome->end_time_s;
  }
  return trial;
}

std::string event_kind_name(int kind) {
  const std::optional<schema::EventKind> known = schema::event_kind_from_code(kind);
  return known ? std::string(schema::name(*known)) : fmt::format("event {}", kind);
}
}  // namespace eti::render
