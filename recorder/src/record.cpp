#include "eti/recorder/record.hpp"

#include <fmt/chrono.h>
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <optional>

#include "eti/common/error.hpp"
#include "eti/common/version.hpp"
#include "eti/recorder/latest_samples.hpp"
#include "eti/recorder/state_serialization.hpp"
#include "eti/recorder/trial_snapshot.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/trial_log_writer.hpp"

namespace eti::recorder {
namespace {
using schema::Attributes;
using schema::ColumnId;
using schema::TrialLogWriter;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

std::string join(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : ",") + name;
  return text;
}

struct SensorColumns {
  ColumnId device_time, receive_time, sim_tick, position, orientation;
  std::optional<ColumnId> activation;
};

struct InstrumentColumns {
  ColumnId position, orientation;
  std::optional<ColumnId> proxy_position, proxy_orientation;
};

struct ProbeColumn {
  ColumnId id;
  schema::ProbeDtype dtype;
};

// The log's layout, declared before streaming starts.
class LogLayout {
 public:
  LogLayout(TrialLogWriter& writer, const Simulation& simulation, const std::vector<SensorInfo>& sensors,
            bool realtime_lag)
      : writer_(writer) {
    for (const SensorInfo& sensor : sensors) {
      const std::string group = "inputs/" + sensor.id;
      Attributes attributes = {{"kind", sensor.kind}, {"rate_hz", sensor.rate_hz}};
      if (!sensor.activation_names.empty()) attributes["activation_names"] = join(sensor.activation_names);
      writer.add_group(group, attributes);
      SensorColumns columns{writer.declare(group + "/device_time_s"),    writer.declare(group + "/receive_time_s"),
                            writer.declare(group + "/sim_tick"),         writer.declare(group + "/position_m"),
                            writer.declare(group + "/orientation_wxyz"), std::nullopt};
      if (!sensor.activation_names.empty())
        columns.activation = writer.declare(group + "/activation", sensor.activation_names.size());
      sensors_.push_back(columns);
    }
    tick_ = writer.declare("frames/tick");
    time_ = writer.declare("frames/time_s");
    hash_ = writer.declare("frames/state_hash");
    if (realtime_lag) lag_ = writer.declare("frames/realtime_lag_s");
    if (simulation.has_controls())
      controls_ = {writer.declare("frames/controls/head_angle_rad"), writer.declare("frames/controls/jaw_angle_rad"),
                   writer.declare("frames/controls/table_angle_rad")};
    for (const InstrumentSpec& instrument : simulation.instruments()) {
      const std::string group = "frames/instruments/" + instrument.name;
      InstrumentColumns columns{writer.declare(group + "/kinematic_position_m"),
                                writer.declare(group + "/kinematic_orientation_wxyz"), std::nullopt, std::nullopt};
      if (instrument.has_proxy) {
        columns.proxy_position = writer.declare(group + "/proxy_position_m");
        columns.proxy_orientation = writer.declare(group + "/proxy_orientation_wxyz");
      }
      instruments_.push_back(columns);
    }
    for (const ProbeSpec& spec : simulation.probe_specs()) {
      const std::optional<schema::Probe> probe = schema::probe_from_name(spec.name);
      if (!probe) throw Error(fmt::format("the scene measures '{}', which is no probe of the schema", spec.name));
      probes_.push_back({writer.declare(*probe), schema::info(*probe).dtype});
    }
    if (const auto labels = simulation.probe_labels(); !labels.empty()) writer.write_strings("probes/labels", labels);
    if (simulation.has_haptics()) {
      writer.add_group("haptic");
      haptic_ = HapticColumns{writer.declare("haptic/time_s"), writer.declare("haptic/force_N"),
                              writer.declare("haptic/force_rigid_N"), writer.declare("haptic/force_soft_N")};
    }
    event_time_ = writer.declare("events/time_s");
    event_tick_ = writer.declare("events/tick");
    event_kind_ = writer.declare("events/kind");
    event_value_ = writer.declare("events/value");
    writer.add_group("snapshots", {{"format", std::string(kTrialStateFormat)}});
    snapshot_tick_ = writer.declare("snapshots/tick");
    snapshot_offset_ = writer.declare("snapshots/offset_bytes");
    snapshot_size_ = writer.declare("snapshots/size_bytes");
    snapshot_hash_ = writer.declare("snapshots/state_hash");
    snapshot_blob_ = writer.declare("snapshots/blob");
  }

  void sample(const SensorSample& s) {
    const SensorColumns& c = sensors_.at(s.sensor);
    writer_.append(c.device_time, s.device_time_s);
    writer_.append(c.receive_time, s.receive_time_s);
    writer_.append(c.sim_tick, s.sim_tick);
    writer_.append(c.position, std::span<const double>(s.position_m));
    writer_.append(c.orientation, std::span<const double>(s.orientation_wxyz));
    if (c.activation) writer_.append(*c.activation, std::span<const double>(s.activation));
  }

  void frame(const FrameRecord& r, std::optional<double> lag_s) {
    writer_.append(tick_, r.tick);
    writer_.append(time_, r.time_s);
    writer_.append(hash_, r.state_hash);
    if (lag_) writer_.append(*lag_, lag_s.value_or(0.0));
    if (controls_) {
      if (!r.controls_rad) throw Error(fmt::format("frame {}: the scene has controls but reported none", r.tick));
      for (int i = 0; i < 3; ++i) writer_.append((*controls_)[i], (*r.controls_rad)[i]);
    }
    if (r.instruments.size() != instruments_.size() || r.probes.size() != probes_.size())
      throw Error(fmt::format("frame {}: the scene reported {} instruments and {} probes, it declared {} and {}",
                              r.tick, r.instruments.size(), r.probes.size(), instruments_.size(), probes_.size()));
    for (size_t i = 0; i < instruments_.size(); ++i) {
      pose(instruments_[i].position, instruments_[i].orientation, r.instruments[i].kinematic);
      if (instruments_[i].proxy_position) {
        if (!r.instruments[i].proxy) throw Error(fmt::format("frame {}: instrument {} has no proxy pose", r.tick, i));
        pose(*instruments_[i].proxy_position, *instruments_[i].proxy_orientation, *r.instruments[i].proxy);
      }
    }
    for (size_t i = 0; i < probes_.size(); ++i) {
      const std::vector<double>& values = r.probes[i];
      if (probes_[i].dtype == schema::ProbeDtype::f64) {
        writer_.append(probes_[i].id, std::span<const double>(values));
      } else if (probes_[i].dtype == schema::ProbeDtype::u8) {
        const std::uint8_t v = values.at(0) != 0.0 ? 1 : 0;
        writer_.append(probes_[i].id, v);
      } else {
        writer_.append(probes_[i].id, static_cast<std::int32_t>(values.at(0)));
      }
    }
    if (!r.haptic.empty() && !haptic_)
      throw Error(fmt::format("frame {}: haptic ticks without a haptic group", r.tick));
    for (const HapticRow& row : r.haptic) {
      writer_.append(haptic_->time, row.time_s);
      writer_.append(haptic_->force, std::span<const double>(row.force_N));
      writer_.append(haptic_->force_rigid, std::span<const double>(row.force_rigid_N));
      writer_.append(haptic_->force_soft, std::span<const double>(row.force_soft_N));
    }
    for (const FrameEvent& event : r.events) {
      writer_.append(event_time_, r.time_s);
      writer_.append(event_tick_, r.tick);
      writer_.append(event_kind_, event.kind);
      writer_.append(event_value_, event.value);
    }
  }

  void event(std::int64_t tick, double time_s, schema::EventKind kind, double value) {
    writer_.append(event_time_, time_s);
    writer_.append(event_tick_, tick);
    writer_.append(event_kind_, code(kind));
    writer_.append(event_value_, value);
  }

  // Sections the last snapshot stored are referred to, not repeated (trial_snapshot.hpp).
  void snapshot(std::int64_t tick, std::uint64_t hash, const Simulation& simulation) {
    const std::vector<std::uint8_t> bytes = encoder_.encode(simulation.trial_model(), simulation.trial_state(), tick);
    writer_.append(snapshot_tick_, tick);
    writer_.append(snapshot_offset_, static_cast<std::uint64_t>(writer_.row_count(snapshot_blob_)));
    writer_.append(snapshot_size_, static_cast<std::uint64_t>(bytes.size()));
    writer_.append(snapshot_hash_, hash);
    writer_.append_rows(snapshot_blob_, std::span<const std::uint8_t>(bytes));
  }

 private:
  void pose(ColumnId position, ColumnId orientation, const sim::Pose& pose) {
    const std::array<double, 3> p = {pose.position.x(), pose.position.y(), pose.position.z()};
    const std::array<double, 4> q = {pose.orientation.w(), pose.orientation.x(), pose.orientation.y(),
                                     pose.orientation.z()};
    writer_.append(position, std::span<const double>(p));
    writer_.append(orientation, std::span<const double>(q));
  }

  TrialLogWriter& writer_;
  std::vector<SensorColumns> sensors_;
  ColumnId tick_, time_, hash_;
  std::optional<ColumnId> lag_;
  std::optional<std::array<ColumnId, 3>> controls_;
  std::vector<InstrumentColumns> instruments_;
  std::vector<ProbeColumn> probes_;
  struct HapticColumns {
    ColumnId time, force, force_rigid, force_soft;
  };
  std::optional<HapticColumns> haptic_;
  ColumnId event_time_, event_tick_, event_kind_, event_value_;
  ColumnId snapshot_tick_, snapshot_offset_, snapshot_size_, snapshot_hash_, snapshot_blob_;
  SnapshotEncoder encoder_;
};

Attributes meta_attributes(const Simulation& simulation, const InputSource& source, const RecordOptions& options) {
  const sim::SolverSettings& settings = simulation.model().settings;
  const auto now = std::chrono::floor<std::chrono::seconds>(std::chrono::system_clock::now());
  return {{"trial_id", options.trial_id},
          {"subject_id", options.subject_id},
          {"session_id", options.session_id},
          {"condition", options.condition},
          {"tool_version", std::string(tool_version())},
          {"git_hash", std::string(git_hash())},
          {"build_flags", std::string(build_flags())},
          {"start_utc", fmt::format("{:%Y-%m-%dT%H:%M:%SZ}", now)},
          {"seed", options.seed},
          {"dt_s", settings.frame_dt_s},
          {"substeps", std::int64_t{settings.substeps}},
          {"iterations", std::int64_t{settings.iterations}},
          {"threads", std::int64_t{options.threads}},
          {"input_source", source.description()},
          {"scene_name", simulation.scene_name()},
          {"model_fingerprint", fmt::format("{:016x}", simulation.model_fingerprint())}};
}

// How far a live trial runs behind its source's clock, measured when a frame's poll returns (the frame's inputs are
// then taken): logged per frame and reported through on_notice, at most once per kLagNoticeInterval_s; the
// source's disconnect is reported once.
class RealtimeMonitor {
 public:
  RealtimeMonitor(const InputSource& source, const RecordOptions& options) : source_(source), options_(options) {}
  bool has_clock() const { return source_.clock_s().has_value(); }

  std::optional<double> after_poll(double until_s) {
    const std::optional<double> clock_s = source_.clock_s();
    if (!clock_s) return std::nullopt;
    const double lag_s = std::max(0.0, *clock_s - until_s);
    max_lag_s_ = std::max(max_lag_s_, lag_s);
    if (lag_s > kLagNotice_s && *clock_s - last_notice_s_ >= kLagNoticeInterval_s) {
      notice(
          fmt::format("the simulation runs {:.2f} s behind real time at trial time {:.2f} s: every input sample "
                      "is still simulated at its own time stamp",
                      lag_s, until_s));
      last_notice_s_ = *clock_s;
    }
    if (source_.ended_by_disconnect() && !disconnect_reported_) {
      notice(
          fmt::format("{} disconnected at trial time {:.2f} s ({:.2f} s behind real time): the samples received "
                      "are simulated at their time stamps, then the trial ends with outcome aborted",
                      source_.description(), until_s, lag_s));
      disconnect_reported_ = true;
    }
    return lag_s;
  }
  double max_lag_s() const { return max_lag_s_; }

 private:
  void notice(const std::string& line) const {
    if (options_.on_notice) options_.on_notice(line);
  }
  const InputSource& source_;
  const RecordOptions& options_;
  double max_lag_s_ = 0;
  double last_notice_s_ = -std::numeric_limits<double>::infinity();
  bool disconnect_reported_ = false;
};

// The laryngoscope's proxy pose of a frame, for the device (nullopt without a virtual coupling).
std::optional<FrameFeedback::Pose> proxy_pose(const FrameRecord& record, std::optional<size_t> instrument) {
  if (!instrument || *instrument >= record.instruments.size() || !record.instruments[*instrument].proxy)
    return std::nullopt;
  const sim::Pose& p = *record.instruments[*instrument].proxy;
  return FrameFeedback::Pose{{p.position.x(), p.position.y(), p.position.z()},
                             {p.orientation.w(), p.orientation.x(), p.orientation.y(), p.orientation.z()}};
}

std::optional<size_t> proxy_instrument(const Simulation& simulation) {
  const std::vector<InstrumentSpec> instruments = simulation.instruments();
  for (size_t i = 0; i < instruments.size(); ++i)
    if (instruments[i].name == "laryngoscope" && instruments[i].has_proxy) return i;
  return std::nullopt;
}

// The frames of a trial, from the first poll of the source to the outcome, streamed through `writer`.
RecordResult record_frames(TrialLogWriter& writer, Simulation& simulation, InputSource& source,
                           const RecordOptions& options, Clock::time_point wall_start) {
  const std::vector<SensorInfo>& sensors = source.sensors();
  RealtimeMonitor realtime(source, options);
  LogLayout layout(writer, simulation, sensors, realtime.has_clock());
  writer.start();
  sim::ExecutionOptions execution;
  execution.threads = options.threads;
  // The log holds no solver residuals (they are outputs, not state, and nothing here reads them): not computed.
  execution.compute_residuals = false;
  const double dt_s = simulation.model().settings.frame_dt_s;
  const auto max_frames = static_cast<std::int64_t>(options.max_duration_s / dt_s + 0.5);
  LatestSamples latest(sensors.size());
  std::vector<SensorSample> batch;
  std::optional<FrameRecord> last;  // the last frame recorded
  RecordResult result;
  std::optional<double> placement_time_s;
  bool source_open = true;
  std::vector<std::string> probe_names;
  for (const ProbeSpec& spec : simulation.probe_specs()) probe_names.push_back(spec.name);
  const std::optional<size_t> proxy = proxy_instrument(simulation);
  for (std::int64_t tick = 0; source_open && tick < max_frames; ++tick) {
    batch.clear();
    const double until_s = static_cast<double>(tick + 1) * dt_s;
    source_open = source.poll(until_s, batch);
    const std::optional<double> lag_s = realtime.after_poll(until_s);
    for (SensorSample& sample : batch) {
      if (sample.sensor >= sensors.size()) throw Error(fmt::format("input sample of unknown sensor {}", sample.sensor));
      sample.sim_tick = tick;
      layout.sample(sample);
      latest.take(std::move(sample));
    }
    result.samples += static_cast<std::int64_t>(batch.size());
    FrameRecord record = simulation.advance(latest.latest(), execution);
    if (record.tick != tick) throw Error(fmt::format("the scene stepped frame {} when {} was due", record.tick, tick));
    for (const FrameEvent& event : record.events)
      if (event.kind == code(schema::EventKind::ett_placed) && !placement_time_s) placement_time_s = record.time_s;
    layout.frame(record, lag_s);
    source.observe_frame(record.time_s, probe_names, record.probes);
    source.feed_back({record.time_s, dt_s, record.haptic, proxy_pose(record, proxy)});
    ++result.frames;
    if (options.on_frame) options.on_frame(record, simulation);
    if ((tick + 1) % options.snapshot_every_frames == 0) {
      layout.snapshot(tick, record.state_hash, simulation);
      ++result.snapshots;
    }
    if ((tick + 1) % options.flush_every_frames == 0) {
      const auto flush_start = Clock::now();
      writer.flush();
      result.flush_wall_s += seconds_since(flush_start);
      if (options.on_flush) options.on_flush(result.frames, record.time_s);
    }
    last = std::move(record);
  }
  if (!last) throw Error("the input source ended before the first frame");
  result.max_realtime_lag_s = realtime.max_lag_s();
  result.outcome.result = source.ended_by_disconnect()
                              ? schema::Outcome::aborted
                              : schema::outcome_from_name(simulation.outcome()).value_or(schema::Outcome::none);
  result.outcome.end_time_s = last->time_s;
  result.outcome.placement_time_s = placement_time_s;
  layout.event(last->tick, last->time_s, schema::EventKind::outcome, code(result.outcome.result));
  layout.event(last->tick, last->time_s, schema::EventKind::trial_end, 0.0);
  const auto flush_start = Clock::now();
  result.path = writer.finish(result.outcome);
  result.flush_wall_s += seconds_since(flush_start);
  result.wall_s = seconds_since(wall_start);
  return result;
}
}  // namespace

RecordResult record_trial(const std::filesystem::path& path, Simulation& simulation, InputSource& source,
                          const RecordOptions& options) {
  if (options.snapshot_every_frames < 1 || options.flush_every_frames < 1)
    throw Error("snapshot and flush intervals must be at least one frame");
  if (simulation.state().frame != 0) throw Error("record_trial needs a simulation at its initial state");
  const std::vector<SensorInfo>& sensors = source.sensors();
  simulation.bind_sensors(sensors);
  const auto wall_start = Clock::now();
  TrialLogWriter writer(path, meta_attributes(simulation, source, options), options.scene_text,
                        {.move_aside_abandoned_partial = options.move_aside_abandoned_partial});
  try {
    return record_frames(writer, simulation, source, options, wall_start);
  } catch (...) {
    // A recording that failed before its first frame holds no trial: its empty `.partial` is removed.
    if (!writer.has_streamed_rows()) writer.discard();
    throw;
  }
}
}  // namespace eti::recorder
