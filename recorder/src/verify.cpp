#include "eti/recorder/verify.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cstring>
#include <map>

#include "eti/common/error.hpp"
#include "eti/recorder/latest_samples.hpp"
#include "eti/recorder/logged_inputs.hpp"
#include "eti/recorder/state_serialization.hpp"
#include "eti/schema/log_enums.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::recorder {
namespace {
using Clock = std::chrono::steady_clock;

bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

struct TableDifference {
  std::int64_t tick;
  std::string stream, message;
};

// The parts of a log a replay needs, in memory.
struct LoggedTrial {
  std::string scene_text;
  std::string fingerprint;  // empty when the log has none
  std::vector<SensorInfo> sensors;
  // Per frame, the last sample of each sensor consumed by that frame.
  std::vector<std::vector<std::pair<std::size_t, SensorSample>>> consumed;
  std::vector<FrameRecord> frames;
  std::optional<schema::TrialLogReader> file;  // kept open: each snapshot's bytes are read when the replay reaches it
  schema::SnapshotIndex snapshots;
  std::string unread_snapshot_format;  // the format of snapshots this eti does not read (then `snapshots` is empty)
  std::string outcome;                 // empty when the log has none
  std::vector<HapticRow> haptic;       // the whole haptic stream (empty without one)
  std::optional<TableDifference> table_difference;  // a logged table that contradicts the frames
};

// The bytes of snapshot `s` when they lie inside the blob (a snapshot written after the last flush does not).
std::optional<std::vector<std::uint8_t>> snapshot_bytes(const LoggedTrial& log, size_t s) {
  if (!schema::snapshot_flushed(log.snapshots, s)) return std::nullopt;
  return log.file->snapshot_bytes(log.snapshots, s);
}

// Whether the logged snapshot of `tick` (if there is one) holds the replayed state: its hash and its bytes.
std::optional<std::string> snapshot_difference(const LoggedTrial& log, size_t& cursor, std::int64_t tick,
                                               const Simulation& simulation, std::uint64_t replayed_hash) {
  const std::vector<std::int64_t>& ticks = log.snapshots.ticks;
  while (cursor < ticks.size() && ticks[cursor] < tick) ++cursor;
  if (cursor >= ticks.size() || ticks[cursor] != tick) return std::nullopt;
  const size_t s = cursor++;
  if (log.snapshots.state_hashes[s] != replayed_hash)
    return fmt::format("snapshot row {} says {:016x}, replayed {:016x}", s, log.snapshots.state_hashes[s],
                       replayed_hash);
  const auto bytes = snapshot_bytes(log, s);
  if (!bytes) return std::nullopt;  // after the last flush of an incomplete log
  // Compared as states: which sections a snapshot refers to depends on the snapshots before it.
  const trial::TrialState logged =
      restore_trial(simulation.trial_model(), *bytes, earlier_snapshots(*log.file, log.snapshots));
  if (!(logged == simulation.trial_state()))
    return fmt::format("snapshot row {} ({} bytes) is not the replayed state", s, bytes->size());
  return std::nullopt;
}

// frames/tick, time_s and state_hash: the frame records the rest is filled into.
void read_frame_rows(const schema::TrialLogReader& file, LoggedTrial& log) {
  const auto ticks = file.frame_ticks();
  const auto times = file.frame_times_s();
  const auto hashes = file.frame_state_hashes();
  const size_t frame_count = std::min({ticks.size(), times.size(), hashes.size()});
  log.frames.resize(frame_count);
  for (size_t i = 0; i < frame_count; ++i) {
    if (ticks[i] != static_cast<std::int64_t>(i))
      throw Error(fmt::format("{}: frames/tick[{}] is {}, not {}", file.path().string(), i, ticks[i], i));
    log.frames[i].tick = ticks[i];
    log.frames[i].time_s = times[i];
    log.frames[i].state_hash = hashes[i];
  }
}

// A column a replay compares against must have at least one row per frame.
void check_rows(const std::optional<std::vector<double>>& column, std::size_t rows, std::string_view what,
                const schema::TrialLogReader& file) {
  if (!column) throw Error(fmt::format("{}: the log has no {}", file.path().string(), what));
  if (column->size() < rows) throw Error(fmt::format("{}: {} has fewer rows than frames", file.path().string(), what));
}

void read_controls(const schema::TrialLogReader& file, LoggedTrial& log) {
  const size_t frames = log.frames.size();
  const auto head = file.control(schema::Control::head_angle_rad);
  const auto jaw = file.control(schema::Control::jaw_angle_rad);
  const auto table = file.control(schema::Control::table_angle_rad);
  check_rows(head, frames, "frames/controls/head_angle_rad", file);
  check_rows(jaw, frames, "frames/controls/jaw_angle_rad", file);
  check_rows(table, frames, "frames/controls/table_angle_rad", file);
  for (size_t i = 0; i < frames; ++i)
    log.frames[i].controls_rad = std::array<double, 3>{(*head)[i], (*jaw)[i], (*table)[i]};
}

std::vector<sim::Pose> poses_of(const schema::Rows<double>& p, const schema::Rows<double>& q, size_t frame_count,
                                const std::string& what, const schema::TrialLogReader& file) {
  if (p.rows < frame_count || q.rows < frame_count)
    throw Error(fmt::format("{}: {} has fewer rows than frames", file.path().string(), what));
  std::vector<sim::Pose> poses(frame_count);
  for (size_t i = 0; i < frame_count; ++i) {
    poses[i].position = {p.values[3 * i], p.values[3 * i + 1], p.values[3 * i + 2]};
    poses[i].orientation =
        Eigen::Quaterniond(q.values[4 * i], q.values[4 * i + 1], q.values[4 * i + 2], q.values[4 * i + 3]);
  }
  return poses;
}

void read_instruments(const schema::TrialLogReader& file, const Simulation& simulation, LoggedTrial& log) {
  const size_t frame_count = log.frames.size();
  for (const InstrumentSpec& instrument : simulation.instruments()) {
    const schema::InstrumentRows rows = file.instrument(instrument.name);
    const std::string group = "frames/instruments/" + instrument.name;
    const auto kinematic =
        poses_of(rows.kinematic_position_m, rows.kinematic_orientation_wxyz, frame_count, group + "/kinematic", file);
    std::vector<sim::Pose> proxy;
    if (instrument.has_proxy) {
      if (!rows.proxy_position_m || !rows.proxy_orientation_wxyz)
        throw Error(fmt::format("{}: {} has no proxy poses", file.path().string(), group));
      proxy = poses_of(*rows.proxy_position_m, *rows.proxy_orientation_wxyz, frame_count, group + "/proxy", file);
    }
    for (size_t i = 0; i < frame_count; ++i)
      log.frames[i].instruments.push_back(
          {kinematic[i], instrument.has_proxy ? std::optional<sim::Pose>(proxy[i]) : std::nullopt});
  }
}

void read_probes(const schema::TrialLogReader& file, const Simulation& simulation, LoggedTrial& log) {
  const size_t frame_count = log.frames.size();
  for (const ProbeSpec& spec : simulation.probe_specs()) {
    const std::optional<schema::Probe> probe = schema::probe_from_name(spec.name);
    if (!probe) throw Error(fmt::format("the scene measures '{}', which is no probe of the schema", spec.name));
    const auto rows = file.probe<double>(*probe);
    if (!rows || rows->rows < frame_count)
      throw Error(fmt::format("{}: probes/{} has fewer rows than frames", file.path().string(), spec.name));
    const auto width = static_cast<size_t>(rows->width);
    for (size_t i = 0; i < frame_count; ++i)
      log.frames[i].probes.emplace_back(rows->values.begin() + width * i, rows->values.begin() + width * (i + 1));
  }
}

// The scene's events into their frames; an event not stamped with its frame's time is the log's table difference.
void read_events(const schema::TrialLogReader& file, LoggedTrial& log) {
  const size_t frame_count = log.frames.size();
  const std::vector<schema::LoggedEvent> events = file.events();
  for (size_t i = 0; i < events.size(); ++i) {
    const schema::LoggedEvent& event = events[i];
    if (event.tick < 0 || static_cast<size_t>(event.tick) >= frame_count) continue;
    const double frame_time_s = log.frames[event.tick].time_s;
    if (!log.table_difference && !same_bits(event.time_s, frame_time_s))
      log.table_difference = TableDifference{
          event.tick, "events/time_s",
          fmt::format("event row {} is at {:.17g} s, its frame at {:.17g} s", i, event.time_s, frame_time_s)};
    // trial_end and outcome are written by the record loop after the last frame, not by the scene
    if (event.kind == schema::EventKind::trial_end || event.kind == schema::EventKind::outcome) continue;
    log.frames[event.tick].events.push_back({code(event.kind), event.value});
  }
}

void read_haptics(const schema::TrialLogReader& file, LoggedTrial& log) {
  const std::optional<schema::HapticRows> haptic = file.haptic();
  if (!haptic) return;
  if (!haptic->force_rigid_N || !haptic->force_soft_N)
    throw Error(fmt::format("{}: haptic has no force_rigid_N / force_soft_N", file.path().string()));
  const size_t rows = std::min<std::uint64_t>(
      {haptic->time_s.size(), haptic->force_N.rows, haptic->force_rigid_N->rows, haptic->force_soft_N->rows});
  log.haptic.resize(rows);
  for (size_t i = 0; i < rows; ++i) {
    log.haptic[i].time_s = haptic->time_s[i];
    std::copy_n(haptic->force_N.values.begin() + 3 * i, 3, log.haptic[i].force_N.begin());
    std::copy_n(haptic->force_rigid_N->values.begin() + 3 * i, 3, log.haptic[i].force_rigid_N.begin());
    std::copy_n(haptic->force_soft_N->values.begin() + 3 * i, 3, log.haptic[i].force_soft_N.begin());
  }
}

LoggedTrial read_logged_trial(const std::filesystem::path& path, const Simulation& simulation) {
  LoggedTrial log;
  const schema::TrialLogReader& file = log.file.emplace(path);
  log.scene_text = file.scene_text();
  log.fingerprint = file.meta_text("model_fingerprint").value_or("");
  read_frame_rows(file, log);
  LoggedInputs inputs = read_logged_inputs(file, log.frames.size());
  log.sensors = std::move(inputs.sensors);
  log.consumed = std::move(inputs.consumed);
  if (simulation.has_controls()) read_controls(file, log);
  read_instruments(file, simulation, log);
  read_probes(file, simulation, log);
  read_events(file, log);
  if (simulation.has_haptics()) read_haptics(file, log);
  log.snapshots = restorable_snapshot_index(file, log.unread_snapshot_format);
  if (const std::optional<schema::LoggedOutcome> outcome = file.outcome()) log.outcome = schema::name(outcome->result);
  return log;
}

std::string pose_text(const sim::Pose& pose) {
  return fmt::format("({:.17g}, {:.17g}, {:.17g} | {:.17g}, {:.17g}, {:.17g}, {:.17g})", pose.position.x(),
                     pose.position.y(), pose.position.z(), pose.orientation.w(), pose.orientation.x(),
                     pose.orientation.y(), pose.orientation.z());
}
bool same_pose(const sim::Pose& a, const sim::Pose& b) {
  return same_bits(a.position.x(), b.position.x()) && same_bits(a.position.y(), b.position.y()) &&
         same_bits(a.position.z(), b.position.z()) && same_bits(a.orientation.w(), b.orientation.w()) &&
         same_bits(a.orientation.x(), b.orientation.x()) && same_bits(a.orientation.y(), b.orientation.y()) &&
         same_bits(a.orientation.z(), b.orientation.z());
}
std::string values_text(const std::vector<double>& values) {
  std::string text;
  for (double v : values) text += fmt::format("{}{:.17g}", text.empty() ? "" : ", ", v);
  return values.size() == 1 ? text : "(" + text + ")";
}

// The first stream in which `replayed` differs from `logged`, with both values; nullopt when identical.
std::optional<std::pair<std::string, std::string>> first_difference(const Simulation& simulation,
                                                                    const FrameRecord& logged,
                                                                    const FrameRecord& replayed) {
  const auto instruments = simulation.instruments();
  for (size_t i = 0; i < instruments.size(); ++i) {
    const std::string group = "frames/instruments/" + instruments[i].name;
    if (!same_pose(logged.instruments[i].kinematic, replayed.instruments.at(i).kinematic))
      return std::pair{group + "/kinematic_pose",
                       fmt::format("logged {}, replayed {}", pose_text(logged.instruments[i].kinematic),
                                   pose_text(replayed.instruments[i].kinematic))};
    if (instruments[i].has_proxy && !same_pose(*logged.instruments[i].proxy, *replayed.instruments[i].proxy))
      return std::pair{group + "/proxy_pose",
                       fmt::format("logged {}, replayed {}", pose_text(*logged.instruments[i].proxy),
                                   pose_text(*replayed.instruments[i].proxy))};
  }
  if (logged.state_hash != replayed.state_hash)
    return std::pair{std::string("frames/state_hash"),
                     fmt::format("logged {:016x}, replayed {:016x}", logged.state_hash, replayed.state_hash)};
  if (logged.controls_rad) {
    static const char* kNames[3] = {"head_angle_rad", "jaw_angle_rad", "table_angle_rad"};
    for (int c = 0; c < 3; ++c)
      if (!same_bits((*logged.controls_rad)[c], replayed.controls_rad.value()[c]))
        return std::pair{
            fmt::format("frames/controls/{}", kNames[c]),
            fmt::format("logged {:.17g}, replayed {:.17g}", (*logged.controls_rad)[c], (*replayed.controls_rad)[c])};
  }
  const auto probes = simulation.probe_specs();
  for (size_t p = 0; p < probes.size(); ++p) {
    const auto& a = logged.probes[p];
    const auto& b = replayed.probes.at(p);
    bool same = a.size() == b.size();
    for (size_t k = 0; same && k < a.size(); ++k) same = same_bits(a[k], b[k]);
    if (!same)
      return std::pair{"probes/" + probes[p].name,
                       fmt::format("logged {}, replayed {}", values_text(a), values_text(b))};
  }
  bool same_events = logged.events.size() == replayed.events.size();
  for (size_t e = 0; same_events && e < logged.events.size(); ++e)
    same_events =
        logged.events[e].kind == replayed.events[e].kind && same_bits(logged.events[e].value, replayed.events[e].value);
  if (!same_events)
    return std::pair{std::string("events"),
                     fmt::format("logged {} events, replayed {}", logged.events.size(), replayed.events.size())};
  return std::nullopt;
}
bool same_row(const HapticRow& a, const HapticRow& b) {
  if (!same_bits(a.time_s, b.time_s)) return false;
  for (int k = 0; k < 3; ++k)
    if (!same_bits(a.force_N[k], b.force_N[k]) || !same_bits(a.force_rigid_N[k], b.force_rigid_N[k]) ||
        !same_bits(a.force_soft_N[k], b.force_soft_N[k]))
      return false;
  return true;
}

// Compares a replayed frame's haptic ticks with the logged stream from row `cursor` on (advanced past them). A log
// cut by a crash may end inside the frame: rows past its end are not compared.
std::optional<std::string> haptic_difference(const std::vector<HapticRow>& logged, size_t& cursor,
                                             const std::vector<HapticRow>& replayed) {
  for (const HapticRow& row : replayed) {
    if (cursor >= logged.size()) return std::nullopt;
    if (!same_row(logged[cursor], row))
      return fmt::format(
          "haptic row {} (t = {:.17g} s): logged force ({:.17g}, {:.17g}, {:.17g}), replayed t = {:.17g} s "
          "({:.17g}, {:.17g}, {:.17g})",
          cursor, logged[cursor].time_s, logged[cursor].force_N[0], logged[cursor].force_N[1],
          logged[cursor].force_N[2], row.time_s, row.force_N[0], row.force_N[1], row.force_N[2]);
    ++cursor;
  }
  return std::nullopt;
}

// The log's simulation, rebuilt from its scene text; refused when the scene or its model differs from the log's.
std::unique_ptr<Simulation> rebuild_simulation(const std::filesystem::path& path, const SimulationFactory& factory) {
  const std::string scene_text = schema::TrialLogReader(path).scene_text();
  try {
    return factory(scene_text);
  } catch (const Error& e) {
    throw Error(fmt::format("refusing to verify {}: its scene cannot be rebuilt here: {}", path.string(), e.what()));
  }
}

void check_fingerprint(const std::filesystem::path& path, const LoggedTrial& log, const Simulation& simulation) {
  const std::string rebuilt = fmt::format("{:016x}", simulation.model_fingerprint());
  if (!log.fingerprint.empty() && log.fingerprint != rebuilt)
    throw Error(fmt::format(
        "refusing to verify {}: it was recorded with scene model {}, this tool builds {} from its scene text (a "
        "different scene version or engine)",
        path.string(), log.fingerprint, rebuilt));
}

// With --from: restores the latest flushed snapshot before the target frame (a snapshot of the target frame itself has
// nothing left to check before it) after checking its hash, and feeds the inputs up to it. Returns the first frame to
// replay (0 without a usable snapshot).
std::int64_t start_from_snapshot(const std::filesystem::path& path, const LoggedTrial& log, double from_s,
                                 Simulation& simulation, LatestSamples& latest, VerifyResult& result) {
  const auto target = std::lower_bound(log.frames.begin(), log.frames.end(), from_s,
                                       [](const FrameRecord& f, double t) { return f.time_s < t; });
  const auto target_frame = static_cast<std::int64_t>(target - log.frames.begin());
  const auto s = schema::latest_snapshot_at_or_before(log.snapshots, std::min(target_frame, result.frame_count) - 1);
  if (!s) return 0;
  result.snapshot_tick = log.snapshots.ticks[*s];
  const std::vector<std::uint8_t> bytes = log.file->snapshot_bytes(log.snapshots, *s);
  const EarlierSnapshot earlier = earlier_snapshots(*log.file, log.snapshots);
  const std::uint64_t hash = sim::state_hash(restore_trial(simulation.trial_model(), bytes, earlier).engine);
  if (hash != log.snapshots.state_hashes[*s] || hash != log.frames[result.snapshot_tick].state_hash)
    throw Error(fmt::format("{}: snapshot at frame {} hashes to {:016x}, the log says {:016x}", path.string(),
                            result.snapshot_tick, hash, log.frames[result.snapshot_tick].state_hash));
  simulation.restore(bytes, earlier);
  for (std::int64_t tick = 0; tick <= result.snapshot_tick; ++tick) latest.take_frame(log.consumed[tick]);
  return result.snapshot_tick + 1;
}

// Where replaying frames `start`.. first departs from the log: (stream, what differs) at result.mismatch_frame.
std::optional<std::pair<std::string, std::string>> replay_frames(const LoggedTrial& log, std::int64_t start,
                                                                 const VerifyOptions& options, Simulation& simulation,
                                                                 LatestSamples& latest, VerifyResult& result,
                                                                 size_t& haptic_cursor) {
  sim::ExecutionOptions execution;
  execution.threads = options.threads;
  // The log holds no solver residuals (they are outputs, not state, and nothing here reads them): not computed.
  execution.compute_residuals = false;
  const double start_time_s = start > 0 ? log.frames[start - 1].time_s : 0.0;
  haptic_cursor = static_cast<size_t>(std::upper_bound(log.haptic.begin(), log.haptic.end(), start_time_s,
                                                       [](double t, const HapticRow& row) { return t < row.time_s; }) -
                                      log.haptic.begin());
  size_t snapshot_cursor = 0;
  for (std::int64_t tick = start; tick < result.frame_count; ++tick) {
    latest.take_frame(log.consumed[tick]);
    FrameRecord replayed = simulation.advance(latest.latest(), execution);
    ++result.frames_checked;
    if (options.progress) options.progress(result.frames_checked, result.frame_count - start);
    auto difference = first_difference(simulation, log.frames[tick], replayed);
    if (!difference && simulation.has_haptics())
      if (auto haptic = haptic_difference(log.haptic, haptic_cursor, replayed.haptic))
        difference = std::pair{std::string("haptic"), *haptic};
    if (!difference)
      if (auto snapshot = snapshot_difference(log, snapshot_cursor, tick, simulation, replayed.state_hash))
        difference = std::pair{std::string("snapshots"), *snapshot};
    if (!difference && log.table_difference && log.table_difference->tick == tick)
      difference = std::pair{log.table_difference->stream, log.table_difference->message};
    if (difference) {
      result.mismatch_frame = tick;
      return difference;
    }
  }
  return std::nullopt;
}

// After every frame matched: the whole haptic stream and the outcome, then the summary line.
void check_trial_end(const LoggedTrial& log, const Simulation& simulation, std::int64_t start, int threads,
                     size_t haptic_cursor, VerifyResult& result) {
  if (!log.outcome.empty() && simulation.has_haptics() && haptic_cursor != log.haptic.size()) {
    result.mismatch_frame = result.frame_count - 1;
    result.mismatch_stream = "haptic";
    result.message =
        fmt::format("haptic stream differs: logged {} ticks, replayed {}", log.haptic.size(), haptic_cursor);
  } else if (!log.outcome.empty() && log.outcome != "aborted" && simulation.outcome() != log.outcome) {
    result.mismatch_frame = result.frame_count - 1;
    result.mismatch_stream = "outcome";
    result.message = fmt::format("outcome differs: logged {}, replayed {}", log.outcome, simulation.outcome());
  } else {
    result.identical = true;
    result.message = fmt::format(
        "{} frames identical (frames {}..{}{}, {} threads)", result.frames_checked, start, result.frame_count - 1,
        result.snapshot_tick >= 0 ? fmt::format(", from the snapshot at frame {}", result.snapshot_tick) : "", threads);
    if (simulation.has_haptics()) result.message += fmt::format(", {} haptic ticks", haptic_cursor);
    if (!log.unread_snapshot_format.empty())
      result.message += fmt::format(
          "; its snapshots ({}) are of a format this eti does not read (it reads {}), so "
          "they were not compared and the replay started at frame 0",
          log.unread_snapshot_format, kTrialStateFormat);
  }
}
}  // namespace

VerifyResult verify_log(const std::filesystem::path& path, const SimulationFactory& factory,
                        const VerifyOptions& options) {
  const auto wall_start = Clock::now();
  std::unique_ptr<Simulation> simulation = rebuild_simulation(path, factory);
  LoggedTrial log = read_logged_trial(path, *simulation);
  check_fingerprint(path, log, *simulation);
  simulation->bind_sensors(log.sensors);

  VerifyResult result;
  result.frame_count = static_cast<std::int64_t>(log.frames.size());
  LatestSamples latest(log.sensors.size());
  const std::int64_t start =
      options.from_s ? start_from_snapshot(path, log, *options.from_s, *simulation, latest, result) : 0;
  result.first_frame = start;

  const auto replay_start = Clock::now();
  result.setup_wall_s = std::chrono::duration<double>(replay_start - wall_start).count();
  size_t haptic_cursor = 0;
  if (const auto difference = replay_frames(log, start, options, *simulation, latest, result, haptic_cursor)) {
    result.mismatch_stream = difference->first;
    result.message = fmt::format("frame {} (t = {:.4f} s): {} differs: {}", result.mismatch_frame,
                                 log.frames[result.mismatch_frame].time_s, difference->first, difference->second);
  } else {
    check_trial_end(log, *simulation, start, options.threads, haptic_cursor, result);
  }
  result.wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  result.replay_wall_s = std::chrono::duration<double>(Clock::now() - replay_start).count();
  return result;
}
}  // namespace eti::recorder
