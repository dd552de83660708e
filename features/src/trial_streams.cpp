#include "eti/features/trial_streams.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "eti/common/error.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::features {
namespace {
using schema::Probe;

// A stream as stored, before its length is checked against the frames (`rows` = its first dimension).
template <class T>
struct RawStream {
  Stream<T> stream;
  std::size_t rows = 0;
  std::size_t width = 1;
  std::string path;
};

// A stream from `read` (nullopt when the log lacks it); a stream the reader refuses is missing, with its reason.
template <class T, class Read>
RawStream<T> read_raw_stream(std::string path, std::size_t width, Read read) {
  RawStream<T> raw{{}, 0, width, std::move(path)};
  try {
    std::optional<schema::Rows<T>> rows = read();
    if (!rows) {
      raw.stream.missing_reason = fmt::format("no {} in the log", raw.path);
      return raw;
    }
    raw.stream.values = std::move(rows->values);
    raw.rows = rows->rows;
  } catch (const Error& e) {
    raw.stream.missing_reason = fmt::format("{} is unreadable ({})", raw.path, e.what());
    raw.stream.values.clear();
  }
  return raw;
}

template <class T>
RawStream<T> read_raw_probe(const schema::TrialLogReader& log, Probe probe) {
  const schema::ProbeInfo& entry = schema::info(probe);
  return read_raw_stream<T>(fmt::format("probes/{}", entry.name), entry.width, [&] { return log.probe<T>(probe); });
}

RawStream<double> read_raw_control(const schema::TrialLogReader& log, schema::Control control) {
  return read_raw_stream<double>(fmt::format("frames/controls/{}", schema::name(control)), 1,
                                 [&]() -> std::optional<schema::Rows<double>> {
                                   std::optional<std::vector<double>> values = log.control(control);
                                   if (!values) return std::nullopt;
                                   const std::uint64_t rows = values->size();
                                   return schema::Rows<double>{std::move(*values), rows, 1};
                                 });
}

// The stream over exactly `frames` rows: a complete log's streams must have that length; an incomplete log's
// (no /outcome) may be longer by rows of a flush cut short, which are dropped (data-schema/trial-log-v1.md).
template <class T>
Stream<T> fit_to_frames(RawStream<T> raw, std::size_t frames, bool incomplete) {
  Stream<T>& stream = raw.stream;
  if (!stream.available()) return std::move(stream);
  if (raw.rows != frames && !(incomplete && raw.rows > frames)) {
    stream.missing_reason =
        fmt::format("{} has shape [{}], expected {} frames{}", raw.path,
                    raw.width == 1 ? fmt::format("{}", raw.rows) : fmt::format("{}x{}", raw.rows, raw.width), frames,
                    raw.width == 1 ? "" : fmt::format(" x {}", raw.width));
  } else {
    stream.values.resize(frames * raw.width);
    if constexpr (std::is_floating_point_v<T>) {
      for (std::size_t i = 0; i < stream.values.size(); ++i)
        if (!std::isfinite(stream.values[i])) {
          stream.missing_reason = fmt::format("{} is not finite at frame {}", raw.path, i / raw.width);
          break;
        }
    }
  }
  if (!stream.missing_reason.empty()) stream.values.clear();
  return std::move(stream);
}

// The result an outcome event's value codes; "none" for a value that is no declared code.
std::string outcome_name(double value) {
  if (!std::isfinite(value) || std::abs(value) > 1e6) return "none";
  const std::optional<schema::Outcome> outcome = schema::outcome_from_code(std::lround(value));
  return outcome ? std::string(schema::name(*outcome)) : "none";
}

void read_meta(const schema::TrialLogReader& log, TrialStreams& trial) {
  trial.trial_id = log.required_meta_text("trial_id");
  trial.subject_id = log.required_meta_text("subject_id");
  trial.session_id = log.required_meta_text("session_id");
  trial.condition = log.required_meta_text("condition");
  trial.dt_s = log.required_meta_number("dt_s");
  if (!(trial.dt_s > 0) || !std::isfinite(trial.dt_s)) throw Error(fmt::format("meta/dt_s {} is not > 0", trial.dt_s));
}

// Every per-frame stream the features read, as stored.
struct RawStreams {
  RawStream<std::uint8_t> blade_in_mouth, ett_in_mouth, blade_on_epiglottis;
  RawStream<double> gum_force, depth, pitch, yaw, glottic, ett_velocity, head_angle;
};

RawStreams read_raw_streams(const schema::TrialLogReader& log) {
  return {read_raw_probe<std::uint8_t>(log, Probe::blade_in_mouth),
          read_raw_probe<std::uint8_t>(log, Probe::ett_in_mouth),
          read_raw_probe<std::uint8_t>(log, Probe::blade_on_epiglottis),
          read_raw_probe<double>(log, Probe::gum_force_N),
          read_raw_probe<double>(log, Probe::insertion_depth_m),
          read_raw_probe<double>(log, Probe::blade_pitch_rad),
          read_raw_probe<double>(log, Probe::blade_yaw_rad),
          read_raw_probe<double>(log, Probe::glottic_opening_frac),
          read_raw_probe<double>(log, Probe::ett_tip_velocity_m_per_s),
          read_raw_control(log, schema::Control::head_angle_rad)};
}

// An incomplete log's complete rows: the shortest length along 'frames'.
std::size_t complete_rows(const RawStreams& raw, std::size_t time_rows) {
  std::size_t frames = time_rows;
  for (std::size_t rows : {raw.blade_in_mouth.rows, raw.ett_in_mouth.rows, raw.blade_on_epiglottis.rows})
    if (rows > 0) frames = std::min(frames, rows);
  for (std::size_t rows : {raw.gum_force.rows, raw.depth.rows, raw.pitch.rows, raw.yaw.rows, raw.glottic.rows,
                           raw.ett_velocity.rows, raw.head_angle.rows})
    if (rows > 0) frames = std::min(frames, rows);
  return frames;
}

void check_frame_times(const std::vector<double>& time_s) {
  if (time_s.empty()) throw Error("frames/time_s is empty");
  for (std::size_t i = 0; i < time_s.size(); ++i) {
    if (!std::isfinite(time_s[i])) throw Error(fmt::format("frames/time_s is not finite at frame {}", i));
    if (i > 0 && !(time_s[i] > time_s[i - 1]))
      throw Error(fmt::format("frames/time_s does not increase at frame {}", i));
  }
}

void fit_streams(RawStreams raw, std::size_t frames, bool incomplete, TrialStreams& trial) {
  trial.blade_in_mouth = fit_to_frames(std::move(raw.blade_in_mouth), frames, incomplete);
  trial.ett_in_mouth = fit_to_frames(std::move(raw.ett_in_mouth), frames, incomplete);
  trial.blade_on_epiglottis = fit_to_frames(std::move(raw.blade_on_epiglottis), frames, incomplete);
  trial.gum_force_N = fit_to_frames(std::move(raw.gum_force), frames, incomplete);
  trial.insertion_depth_m = fit_to_frames(std::move(raw.depth), frames, incomplete);
  trial.blade_pitch_rad = fit_to_frames(std::move(raw.pitch), frames, incomplete);
  trial.blade_yaw_rad = fit_to_frames(std::move(raw.yaw), frames, incomplete);
  trial.glottic_opening_frac = fit_to_frames(std::move(raw.glottic), frames, incomplete);
  trial.ett_tip_velocity_m_per_s = fit_to_frames(std::move(raw.ett_velocity), frames, incomplete);
  trial.head_angle_rad = fit_to_frames(std::move(raw.head_angle), frames, incomplete);
}

// The events, which must be at finite times in order (the reader cuts an incomplete log's to their complete rows).
void read_events(const schema::TrialLogReader& log, TrialStreams& trial) {
  const std::vector<schema::LoggedEvent> events = log.events();
  for (std::size_t i = 0; i < events.size(); ++i) {
    if (!std::isfinite(events[i].time_s)) throw Error(fmt::format("events/time_s is not finite at event {}", i));
    if (i > 0 && events[i].time_s < events[i - 1].time_s)
      throw Error(fmt::format("events/time_s decreases at event {}", i));
    trial.events.push_back({events[i].time_s, code(events[i].kind), events[i].value});
  }
}

// The outcome from /outcome, or for an incomplete log from its last outcome event.
void read_outcome(const schema::TrialLogReader& log, TrialStreams& trial) {
  if (const std::optional<schema::LoggedOutcome> outcome = log.outcome()) {
    trial.outcome = schema::name(outcome->result);
    trial.placement_time_s = outcome->placement_time_s;
    trial.end_time_s = outcome->end_time_s;
    return;
  }
  for (const TimedEvent& event : trial.events)
    if (event.kind == code(schema::EventKind::outcome)) trial.outcome = outcome_name(event.value);
}
}  // namespace

TrialStreams read_trial_streams(const std::filesystem::path& path) {
  try {
    const schema::TrialLogReader log(path);
    TrialStreams trial;
    read_meta(log, trial);
    const bool incomplete = !log.complete();
    trial.time_s = log.frame_times_s();
    RawStreams raw = read_raw_streams(log);
    std::size_t frames = trial.time_s.size();
    if (incomplete) {
      frames = complete_rows(raw, frames);
      trial.time_s.resize(frames);
    }
    check_frame_times(trial.time_s);
    fit_streams(std::move(raw), frames, incomplete, trial);
    read_events(log, trial);
    read_outcome(log, trial);
    return trial;
  } catch (const Error& e) {
    const std::string message = e.what();
    // The reader names the file; add it where the message does not.
    if (message.rfind(path.string(), 0) == 0) throw;
    throw Error(fmt::format("{}: {}", path.string(), message));
  }
}
}  // namespace eti::features
