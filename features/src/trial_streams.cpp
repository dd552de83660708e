#include "eti/features/trial_streams.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/trial_log.hpp"

namespace eti::features {
namespace {
std::string required_string(hid_t meta, const char* name) {
  if (!h5::has_attribute(meta, name)) throw Error(fmt::format("meta has no attribute '{}'", name));
  return h5::read_string_attribute(meta, name);
}

// One dataset with a single open (h5::read_dataset opens it three times; this reader runs once per stream of
// every log in a batch). The caller has checked that `path` is a dataset.
template <class T>
std::vector<T> read_existing_dataset(hid_t root, const std::string& path, std::vector<hsize_t>& shape) {
  h5::Handle dataset(H5Dopen2(root, path.c_str(), H5P_DEFAULT), H5Dclose);
  if (!dataset.valid()) throw Error(fmt::format("cannot open dataset '{}'", path));
  h5::Handle space(H5Dget_space(dataset.get()), H5Sclose);
  const int rank = space.valid() ? H5Sget_simple_extent_ndims(space.get()) : -1;
  if (rank < 0) throw Error(fmt::format("cannot read the shape of '{}'", path));
  shape.assign(static_cast<std::size_t>(rank), 0);
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), shape.data(), nullptr);
  hsize_t count = 1;
  for (hsize_t d : shape) count *= d;
  std::vector<T> data(count);
  if (count > 0 && H5Dread(dataset.get(), h5::native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0)
    throw Error(fmt::format("cannot read dataset '{}'", path));
  return data;
}

template <class T>
std::vector<T> read_required(hid_t root, const std::string& path) {
  if (!h5::is_dataset(root, path)) throw Error(fmt::format("no {}", path));
  std::vector<hsize_t> shape;
  std::vector<T> data = read_existing_dataset<T>(root, path, shape);
  if (shape.size() != 1) throw Error(fmt::format("{} is not one-dimensional", path));
  return data;
}

// A stream as stored, before its length is checked against the frames (`rows` = its first dimension).
template <class T>
struct RawStream {
  Stream<T> stream;
  std::size_t rows = 0;
  std::size_t width = 1;
  std::string path;
};

template <class T>
RawStream<T> read_raw_stream(hid_t root, const std::string& path, std::size_t width) {
  RawStream<T> raw{{}, 0, width, path};
  Stream<T>& stream = raw.stream;
  if (!h5::is_dataset(root, path)) {
    stream.missing_reason = fmt::format("no {} in the log", path);
    return raw;
  }
  try {
    std::vector<hsize_t> shape;
    stream.values = read_existing_dataset<T>(root, path, shape);
    if (shape.empty() || (width == 1 ? shape.size() != 1 : shape.size() != 2 || shape[1] != width))
      stream.missing_reason = fmt::format("{} has shape [{}], expected frames{}", path, fmt::join(shape, "x"),
                                          width == 1 ? "" : fmt::format(" x {}", width));
    else
      raw.rows = shape[0];
  } catch (const Error& e) {
    stream.missing_reason = fmt::format("{} is unreadable ({})", path, e.what());
  }
  if (!stream.missing_reason.empty()) stream.values.clear();
  return raw;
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

void read_meta(hid_t root, TrialStreams& trial) {
  if (!h5::is_group(root, "meta")) throw Error("no 'meta' group");
  h5::Handle meta = h5::open_group(root, "meta");
  trial.trial_id = required_string(meta.get(), "trial_id");
  trial.subject_id = required_string(meta.get(), "subject_id");
  trial.session_id = required_string(meta.get(), "session_id");
  trial.condition = required_string(meta.get(), "condition");
  if (!h5::has_attribute(meta.get(), "dt_s")) throw Error("meta has no attribute 'dt_s'");
  trial.dt_s = h5::read_double_attribute(meta.get(), "dt_s");
  if (!(trial.dt_s > 0) || !std::isfinite(trial.dt_s)) throw Error(fmt::format("meta/dt_s {} is not > 0", trial.dt_s));
}

// Every per-frame stream the features read, as stored.
struct RawStreams {
  RawStream<std::uint8_t> blade_in_mouth, ett_in_mouth, blade_on_epiglottis;
  RawStream<double> gum_force, depth, pitch, yaw, glottic, ett_velocity, head_angle;
};

RawStreams read_raw_streams(hid_t root) {
  return {read_raw_stream<std::uint8_t>(root, "probes/blade_in_mouth", 1),
          read_raw_stream<std::uint8_t>(root, "probes/ett_in_mouth", 1),
          read_raw_stream<std::uint8_t>(root, "probes/blade_on_epiglottis", 1),
          read_raw_stream<double>(root, "probes/gum_force_N", 1),
          read_raw_stream<double>(root, "probes/insertion_depth_m", 1),
          read_raw_stream<double>(root, "probes/blade_pitch_rad", 1),
          read_raw_stream<double>(root, "probes/blade_yaw_rad", 1),
          read_raw_stream<double>(root, "probes/glottic_opening_frac", 1),
          read_raw_stream<double>(root, "probes/ett_tip_velocity_m_per_s", 3),
          read_raw_stream<double>(root, "frames/controls/head_angle_rad", 1)};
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

// The events in time order; an incomplete log's event arrays may differ in length (a flush cut short).
void read_events(hid_t root, bool incomplete, TrialStreams& trial) {
  const auto event_time = read_required<double>(root, "events/time_s");
  const auto event_kind = read_required<std::int32_t>(root, "events/kind");
  std::vector<double> event_value(event_time.size(), 0.0);
  if (h5::is_dataset(root, "events/value")) event_value = read_required<double>(root, "events/value");
  std::size_t event_count = event_time.size();
  if (incomplete) event_count = std::min({event_time.size(), event_kind.size(), event_value.size()});
  if (event_kind.size() != event_count || event_value.size() != event_count || event_time.size() != event_count) {
    if (!incomplete) throw Error("events/time_s, events/kind and events/value differ in length");
  }
  for (std::size_t i = 0; i < event_count; ++i) {
    if (!std::isfinite(event_time[i])) throw Error(fmt::format("events/time_s is not finite at event {}", i));
    if (i > 0 && event_time[i] < event_time[i - 1]) throw Error(fmt::format("events/time_s decreases at event {}", i));
    trial.events.push_back({event_time[i], event_kind[i], event_value[i]});
  }
}

// The outcome from /outcome, or for an incomplete log from its last outcome event.
void read_outcome(hid_t root, bool incomplete, TrialStreams& trial) {
  if (!incomplete) {
    h5::Handle outcome = h5::open_group(root, "outcome");
    if (h5::has_attribute(outcome.get(), "result")) trial.outcome = h5::read_string_attribute(outcome.get(), "result");
    if (h5::has_attribute(outcome.get(), "placement_time_s"))
      trial.placement_time_s = h5::read_double_attribute(outcome.get(), "placement_time_s");
    if (h5::has_attribute(outcome.get(), "end_time_s"))
      trial.end_time_s = h5::read_double_attribute(outcome.get(), "end_time_s");
  } else {
    for (const TimedEvent& event : trial.events)
      if (event.kind == code(schema::EventKind::outcome)) trial.outcome = outcome_name(event.value);
  }
  if (!schema::outcome_from_name(trial.outcome))
    throw Error(fmt::format("outcome/result '{}' is not none, trachea, esophagus or aborted", trial.outcome));
}
}  // namespace

TrialStreams read_trial_streams(const std::filesystem::path& path) {
  try {
    h5::Handle file = schema::open_trial_log(path);
    const hid_t root = file.get();
    TrialStreams trial;
    read_meta(root, trial);
    const bool incomplete = !h5::is_group(root, "outcome");
    trial.time_s = read_required<double>(root, "frames/time_s");
    RawStreams raw = read_raw_streams(root);
    std::size_t frames = trial.time_s.size();
    if (incomplete) {
      frames = complete_rows(raw, frames);
      trial.time_s.resize(frames);
    }
    check_frame_times(trial.time_s);
    fit_streams(std::move(raw), frames, incomplete, trial);
    read_events(root, incomplete, trial);
    read_outcome(root, incomplete, trial);
    return trial;
  } catch (const Error& e) {
    const std::string message = e.what();
    // open_trial_log already names the file; add it where the message does not.
    if (message.rfind(path.string(), 0) == 0) throw;
    throw Error(fmt::format("{}: {}", path.string(), message));
  }
}
}  // namespace eti::features
