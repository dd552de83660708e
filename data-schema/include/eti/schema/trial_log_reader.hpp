#pragma once
// Typed reading of a trial log (data-schema/trial-log-v1.json), the one way every module reads logs.
//
// The file is opened guarded (h5::open_file_read: a file the library crashes or hangs on becomes an error), and each
// accessor checks what it reads against the schema (dtype through conversion, rank, row width, the sizes of related
// columns) before it allocates, so a corrupt or hostile log ends in one eti::Error line "PATH: what is wrong".
// Datasets are read as stored: the rows of an incomplete log (no /outcome) may differ by one flush between columns,
// and fitting them to the complete frames is the caller's choice (data-schema/trial-log-v1.md).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "eti/schema/log_enums.hpp"
#include "eti/schema/log_probes.hpp"

namespace eti::schema {

/// A dataset of `rows` rows of `width` values, row-major.
template <class T>
struct Rows {
  std::vector<T> values;
  std::uint64_t rows = 0;
  std::uint64_t width = 1;
};

/// frames/controls/<name>.
enum class Control { head_angle_rad, jaw_angle_rad, table_angle_rad };
std::string_view name(Control control);

struct LoggedEvent {
  double time_s = 0;
  std::int64_t tick = -1;  // -1 in a log without events/tick
  EventKind kind = EventKind::trial_start;
  double value = 0;  // 0 in a log without events/value
};

/// One sensor of /inputs as logged.
struct SensorRows {
  std::string id;
  std::string kind;
  double rate_hz = 0;
  std::vector<std::string> activation_names;  // one per activation column
  std::vector<double> device_time_s, receive_time_s;
  std::vector<std::int64_t> sim_tick;
  Rows<double> position_m, orientation_wxyz;
  Rows<double> activation;                               // width 0 when the sensor has no activation channels
  std::optional<std::vector<double>> world_from_device;  // 4x4, row-major
};

/// frames/instruments/<name>.
struct InstrumentRows {
  std::string name;
  Rows<double> kinematic_position_m, kinematic_orientation_wxyz;
  std::optional<Rows<double>> proxy_position_m, proxy_orientation_wxyz;
};

struct HapticRows {
  std::vector<double> time_s;
  Rows<double> force_N;
  std::optional<Rows<double>> force_rigid_N, force_soft_N;
};

/// The /snapshots index; every column has one entry per snapshot.
struct SnapshotIndex {
  std::vector<std::int64_t> ticks;  // the frame whose end each snapshot holds, ascending
  std::vector<std::uint64_t> offsets_bytes, sizes_bytes, state_hashes;
  std::uint64_t blob_bytes = 0;  // bytes of snapshots/blob on disk (a snapshot past them was never flushed)
  std::string format;
  bool empty() const { return ticks.empty(); }
};
/// Whether snapshot `s`'s bytes lie inside the blob (one written after the last flush does not).
bool snapshot_flushed(const SnapshotIndex& index, std::size_t s);
/// The latest snapshot whose bytes are in the blob and whose tick is at most `frame`.
std::optional<std::size_t> latest_snapshot_at_or_before(const SnapshotIndex& index, std::int64_t frame);

struct LoggedOutcome {
  Outcome result = Outcome::none;
  double end_time_s = 0;
  std::optional<double> placement_time_s;
  bool recovered = false;  // closed by `eti log recover`
};

class TrialLogReader {
 public:
  /// Opens the log guarded and checks its schema name and major version; throws eti::Error otherwise.
  explicit TrialLogReader(const std::filesystem::path& path);
  TrialLogReader(TrialLogReader&&) noexcept;
  TrialLogReader& operator=(TrialLogReader&&) noexcept;
  ~TrialLogReader();

  const std::filesystem::path& path() const;
  /// Whether the log was finished (it has /outcome); an incomplete log is one a recording left or `log recover` read.
  bool complete() const;

  /// A text or number attribute of /meta; nullopt when absent.
  std::optional<std::string> meta_text(std::string_view name) const;
  std::optional<double> meta_number(std::string_view name) const;
  std::optional<std::int64_t> meta_integer(std::string_view name) const;
  /// The same, throwing "PATH: meta has no attribute 'NAME'" when absent.
  std::string required_meta_text(std::string_view name) const;
  double required_meta_number(std::string_view name) const;
  std::string scene_text() const;

  std::uint64_t frame_rows() const;  // rows of frames/tick, without reading them
  std::vector<std::int64_t> frame_ticks() const;
  std::vector<double> frame_times_s() const;
  std::vector<std::uint64_t> frame_state_hashes() const;
  /// frames/controls/<name>; nullopt when the log has no such control.
  std::optional<std::vector<double>> control(Control control) const;
  std::vector<std::string> instrument_names() const;
  InstrumentRows instrument(const std::string& name) const;

  /// probes/<name> as `T` (double, std::int32_t or std::uint8_t; HDF5 converts); nullopt when the log has no such
  /// probe. Rows have the table's width.
  template <class T>
  std::optional<Rows<T>> probe(Probe probe) const;
  std::vector<std::string> probe_labels() const;  // empty when the log has none

  /// The events as stored (times unchecked); an incomplete log's are cut to its shortest events column.
  std::vector<LoggedEvent> events() const;
  std::vector<std::string> sensor_ids() const;
  SensorRows sensor(const std::string& id) const;
  std::optional<HapticRows> haptic() const;

  SnapshotIndex snapshot_index() const;  // empty when the log has no snapshots
  /// Snapshot `s`'s bytes: a hyperslab of snapshots/blob, the rest is not read.
  std::vector<std::uint8_t> snapshot_bytes(const SnapshotIndex& index, std::size_t s) const;

  std::optional<LoggedOutcome> outcome() const;  // nullopt in an incomplete log

 private:
  struct File;
  std::unique_ptr<File> file_;
};
}  // namespace eti::schema
