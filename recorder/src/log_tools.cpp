#include "eti/recorder/log_tools.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "eti/common/error.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::recorder {
namespace fs = std::filesystem;
namespace {
std::string first_error(const schema::ValidationReport& report) {
  for (const auto& issue : report.issues)
    if (issue.severity == schema::ValidationIssue::Severity::error) return issue.message;
  return "";
}

// "PATH: message", unless the message names the file already (errors of the guarded open do).
std::string naming_file(const fs::path& path, const std::string& message) {
  return message.starts_with(path.string() + ":") ? message : fmt::format("{}: {}", path.string(), message);
}

void read_meta(const schema::TrialLogReader& log, LogSummary& summary) {
  summary.trial_id = log.required_meta_text("trial_id");
  summary.subject_id = log.required_meta_text("subject_id");
  summary.session_id = log.required_meta_text("session_id");
  summary.condition = log.required_meta_text("condition");
  summary.scene_name = log.required_meta_text("scene_name");
  summary.input_source = log.required_meta_text("input_source");
  summary.tool_version = log.required_meta_text("tool_version");
  summary.git_hash = log.required_meta_text("git_hash");
  summary.dt_s = log.required_meta_number("dt_s");
  summary.seed = log.meta_integer("seed").value_or(0);
}

// The probes/ datasets of the log, in name order.
std::string probe_names(const schema::TrialLogReader& log, std::size_t& count) {
  std::vector<std::string> names;
  for (const schema::ProbeInfo& probe : schema::kProbes)
    if (log.probe<double>(probe.id)) names.emplace_back(probe.name);
  if (!log.probe_labels().empty()) names.emplace_back("labels");
  std::sort(names.begin(), names.end());
  count = names.size();
  std::string joined;
  for (const std::string& name : names) joined += (joined.empty() ? "" : ", ") + name;
  return joined;
}

void list_streams(const schema::TrialLogReader& log, LogSummary& summary) {
  for (const std::string& id : log.sensor_ids()) {
    const schema::SensorRows sensor = log.sensor(id);
    summary.streams.push_back(fmt::format("inputs/{}: {} samples, {} at {:g} Hz", id, sensor.device_time_s.size(),
                                          sensor.kind, sensor.rate_hz));
  }
  for (const std::string& name : log.instrument_names()) {
    const bool proxy = log.instrument(name).proxy_position_m.has_value();
    summary.streams.push_back(fmt::format("frames/instruments/{}: kinematic{} poses", name, proxy ? " + proxy" : ""));
  }
  if (log.control(schema::Control::head_angle_rad))
    summary.streams.emplace_back("frames/controls: head, jaw, table angles");
  std::size_t probe_count = 0;
  const std::string probes = probe_names(log, probe_count);
  if (probe_count > 0) summary.streams.push_back(fmt::format("probes ({}): {}", probe_count, probes));
  if (const auto haptic = log.haptic())
    summary.streams.push_back(fmt::format("haptic: {} samples", haptic->time_s.size()));
  summary.streams.push_back(fmt::format("events: {}", log.events().size()));
  if (const schema::SnapshotIndex snapshots = log.snapshot_index(); !snapshots.empty())
    summary.streams.push_back(fmt::format("snapshots: {}", snapshots.ticks.size()));
}
}  // namespace

LogSummary summarize_log(const fs::path& path) {
  const schema::ValidationReport report = schema::validate_trial_log(path);
  if (!report.ok()) throw Error(naming_file(path, first_error(report)));
  const schema::TrialLogReader log(path);
  LogSummary summary;
  summary.schema_version = report.schema_version;
  summary.frame_count = report.frame_count;
  summary.file_bytes = fs::file_size(path);
  read_meta(log, summary);
  summary.duration_s = summary.frame_count * summary.dt_s;
  if (const std::optional<schema::LoggedOutcome> outcome = log.outcome()) {
    summary.outcome = std::string(schema::name(outcome->result)) + (outcome->recovered ? " (recovered)" : "");
  } else {
    summary.outcome = "incomplete";
  }
  list_streams(log, summary);
  return summary;
}

std::string format_summary(const LogSummary& s) {
  std::string text;
  text += fmt::format("trial      {}  subject {}  session {}  condition {}\n", s.trial_id, s.subject_id, s.session_id,
                      s.condition);
  text += fmt::format("scene      {}  input {}  seed {}\n", s.scene_name, s.input_source, s.seed);
  text += fmt::format("duration   {:.2f} s  ({} frames at {:.4g} ms)\n", s.duration_s, s.frame_count, s.dt_s * 1e3);
  text += fmt::format("outcome    {}\n", s.outcome);
  text +=
      fmt::format("written by eti {} (git {}), trial-log schema {}\n", s.tool_version, s.git_hash, s.schema_version);
  text += fmt::format("size       {:.1f} KiB\n", s.file_bytes / 1024.0);
  text += "streams\n";
  for (const std::string& stream : s.streams) text += "  " + stream + "\n";
  return text;
}
}  // namespace eti::recorder
