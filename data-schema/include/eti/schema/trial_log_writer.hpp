#pragma once
// The one trial-log writer (data-schema/trial-log-v1.json): streams a log to disk while the trial runs, or writes one
// offline (rows appended without start(), then finish()).
//
// Crash safety: the file is written as `<path>.partial` in HDF5 SWMR mode (single writer, multiple readers)
// with chunked, extendible, deflated datasets (h5::compressed_rows_creation). Every object is created before streaming
// starts (SWMR forbids new objects later), rows are buffered in memory and written by flush(); after a flush the file
// on disk is consistent, so a `kill -9` loses only what was appended since the last flush. finish() writes the outcome
// and renames the file to its final name: a file without the `.partial` suffix is always a finished log.
//
// No recording is lost: the writer refuses a final name that exists and a `.partial` that exists (a killed
// recording, kept for `eti log recover`, or a live one: it holds an exclusive claim on its `.partial`). finish()
// closes the streaming file first, then writes the outcome into a copy that takes the final name only if that
// name is free, so a kill at any point leaves the `.partial` complete and openable. The copy is made object by
// object: SWMR writing never reuses file space, so the `.partial` holds every flush's superseded copy of each
// compressed partial last chunk (it ends about as large as an uncompressed log), which the copy leaves behind.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "eti/schema/log_probes.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::schema {

using AttributeValue = std::variant<std::string, double, std::int64_t>;
using Attributes = std::map<std::string, AttributeValue>;

/// Index of a declared dataset in the writer.
struct ColumnId {
  size_t index = 0;
};

struct WriterOptions {
  /// A `.partial` a killed recording left is moved aside to `<name>.partial.<N>` (never deleted) instead of
  /// refusing to record.
  bool move_aside_abandoned_partial = false;
};

class TrialLogWriter {
 public:
  /// Creates `<final_path>.partial` (refusing to overwrite an existing final log), writes the header, the
  /// `meta` attributes and the scene text. `final_path` must not exist.
  TrialLogWriter(std::filesystem::path final_path, const Attributes& meta, std::string_view scene_text,
                 const WriterOptions& options = {});
  TrialLogWriter(const TrialLogWriter&) = delete;
  TrialLogWriter& operator=(const TrialLogWriter&) = delete;
  TrialLogWriter(TrialLogWriter&&) noexcept;
  TrialLogWriter& operator=(TrialLogWriter&&) noexcept;
  /// A writer destroyed without finish() flushes and closes, leaving the `.partial` file (an incomplete log).
  ~TrialLogWriter();

  // ---- before start(): declare the layout. Only what is declared exists in the log.
  /// Creates a group with attributes, e.g. ("inputs/scope_tracker", {kind, rate_hz}).
  void add_group(const std::string& path, const Attributes& attributes = {});
  /// Declares an appendable dataset; dtype, units and the fixed row shape come from the schema. `row_width` is
  /// needed only where the schema leaves a trailing dimension open (a sensor's activation channels).
  ColumnId declare(const std::string& path, std::optional<std::uint64_t> row_width = std::nullopt);
  /// Declares probes/<name> of the probe table.
  ColumnId declare(Probe probe);
  /// Writes a complete, fixed dataset now (labels, calibration matrices).
  void write_strings(const std::string& path, const std::vector<std::string>& values);
  void write_fixed(const std::string& path, const std::vector<double>& values, const std::vector<std::uint64_t>& shape);
  /// Switches the file to SWMR streaming. No new groups or datasets after this.
  void start();

  // ---- while recording.
  template <class T>
  void append(ColumnId column, std::span<const T> row);
  template <class T>
  void append(ColumnId column, const T& value) {
    append(column, std::span<const T>(&value, 1));
  }
  /// Appends several whole rows at once (`rows.size()` a multiple of the row width), e.g. a snapshot's bytes.
  template <class T>
  void append_rows(ColumnId column, std::span<const T> rows);
  /// Writes every buffered row and flushes the file: what is on disk is now a readable log.
  void flush();
  /// Rows appended to a column so far (buffered or written).
  std::uint64_t row_count(ColumnId column) const;

  /// Flushes, closes, writes the outcome and gives the log its final path, which it returns.
  std::filesystem::path finish(const LoggedOutcome& outcome);
  /// Whether any row was appended to any streamed dataset.
  bool has_streamed_rows() const;
  /// Closes and removes the `.partial` of a recording that holds no row (it failed before its first frame).
  void discard();

  const std::filesystem::path& partial_path() const;

 private:
  struct State;
  /// The column's buffer after checking that it holds `dtype` and that `values` are whole rows of it.
  std::vector<unsigned char>& pending_rows(ColumnId column, const char* dtype, std::size_t values, bool one_row);
  std::unique_ptr<State> state_;
};

/// Turns a killed recording (`x.h5.partial`) into a finished log at `output` (`eti log recover`): every object is
/// copied into a fresh, normally closed file, datasets are cut to their complete rows, and the outcome is the one the
/// recording logged as its last events (else `aborted`), with `recovered = 1`. `hdf5_1_8_format` writes the oldest
/// file format (for MATLAB before R2021b and other HDF5 1.8 readers). The input is never modified; the output is
/// written atomically.
void recover_trial_log(const std::filesystem::path& input, const std::filesystem::path& output, bool hdf5_1_8_format);

/// The partial-file name a recording of `final_path` streams to.
std::filesystem::path partial_path_for(const std::filesystem::path& final_path);
}  // namespace eti::schema
