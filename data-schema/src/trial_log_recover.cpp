// `eti log recover`: closes the `.partial` a killed recording left as a finished log.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/common/file_claim.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/schema/trial_log_writer.hpp"
#include "trial_log_h5.hpp"

namespace eti::schema {
namespace fs = std::filesystem;
namespace {
std::string first_error(const ValidationReport& report) {
  for (const auto& issue : report.issues)
    if (issue.severity == ValidationIssue::Severity::error) return issue.message;
  return "";
}

// "PATH: message", unless the message names the file already (errors of the guarded open do).
std::string naming_file(const fs::path& path, const std::string& message) {
  return message.starts_with(path.string() + ":") ? message : fmt::format("{}: {}", path.string(), message);
}

template <class T>
void copy_numeric_dataset(hid_t source, hid_t target, const std::string& path, long long keep_rows) {
  std::vector<hsize_t> shape;
  std::vector<T> values = h5::read_dataset<T>(source, path, &shape);
  if (keep_rows >= 0 && !shape.empty() && static_cast<hsize_t>(keep_rows) < shape[0]) {
    const size_t row = shape[0] == 0 ? 0 : values.size() / shape[0];
    shape[0] = static_cast<hsize_t>(keep_rows);
    values.resize(row * shape[0]);
  }
  h5::Handle dataset = h5::open_dataset(source, path);
  const std::string units = h5::read_string_attribute(dataset.get(), "units");
  if (shape.empty())
    h5::write_dataset(target, path, values, shape, units);
  else
    h5::write_compressed_rows(target, path, values, shape, units);
}

// Rewrites every object below `path` into the target file, cutting datasets listed in `complete_rows`.
// (H5Ocopy would be shorter, but HDF5 1.10 crashes copying from a file opened in SWMR-read mode.)
void copy_group(hid_t source, hid_t target, const std::string& path,
                const std::map<std::string, long long>& complete_rows) {
  h5::Handle group = h5::open_group(source, path.empty() ? "/" : path);
  for (const std::string& child : h5::list_children(group.get())) {
    const std::string child_path = path.empty() ? child : path + "/" + child;
    if (h5::is_group(source, child_path)) {
      h5::Handle source_group = h5::open_group(source, child_path);
      h5::Handle target_group = h5::require_group(target, child_path);
      h5::copy_attributes(source_group.get(), target_group.get());
      copy_group(source, target, child_path, complete_rows);
      continue;
    }
    const auto cut = complete_rows.find(child_path);
    const long long keep_rows = cut == complete_rows.end() ? -1 : cut->second;
    const std::string dtype = h5::dataset_dtype(source, child_path);
    if (dtype == "f64")
      copy_numeric_dataset<double>(source, target, child_path, keep_rows);
    else if (dtype == "i64")
      copy_numeric_dataset<std::int64_t>(source, target, child_path, keep_rows);
    else if (dtype == "i32")
      copy_numeric_dataset<std::int32_t>(source, target, child_path, keep_rows);
    else if (dtype == "u64")
      copy_numeric_dataset<std::uint64_t>(source, target, child_path, keep_rows);
    else if (dtype == "u8")
      copy_numeric_dataset<std::uint8_t>(source, target, child_path, keep_rows);
    else if (dtype == "string") {
      h5::write_string_list(target, child_path, h5::read_string_list(source, child_path));
    } else {
      throw Error(fmt::format("cannot recover dataset '{}' of dtype {}", child_path, dtype));
    }
  }
}

// The outcome a recording logged as its last events before it was killed while closing; "aborted" at the last
// complete frame when it logged none.
LoggedOutcome logged_outcome(hid_t log, const ValidationReport& report) {
  LoggedOutcome outcome{Outcome::aborted, 0.0, std::nullopt, true};
  if (report.frame_count > 0)
    outcome.end_time_s = h5::read_dataset<double>(log, "frames/time_s").at(report.frame_count - 1);
  const auto kinds = h5::read_dataset<std::int32_t>(log, "events/kind");
  const auto values = h5::read_dataset<double>(log, "events/value");
  const auto times = h5::read_dataset<double>(log, "events/time_s");
  const std::size_t events = std::min({kinds.size(), values.size(), times.size()});
  for (std::size_t i = 0; i < events; ++i) {
    const std::optional<EventKind> kind = event_kind_from_code(kinds[i]);
    if (kind == EventKind::ett_placed && !outcome.placement_time_s) outcome.placement_time_s = times[i];
    const bool whole_code = std::isfinite(values[i]) && std::abs(values[i]) < 1e6 && values[i] == std::trunc(values[i]);
    const std::optional<Outcome> result =
        whole_code ? outcome_from_code(static_cast<std::int64_t>(values[i])) : std::nullopt;
    if (kind == EventKind::outcome && result) {
      outcome.result = *result;
      outcome.end_time_s = times[i];
    }
  }
  if (outcome.result == Outcome::aborted) outcome.placement_time_s.reset();
  return outcome;
}
// A copy of a file whose writer was killed outside SWMR streaming, with the superblock's "open for writing" mark
// cleared so that the library opens it; removed with the object. The recording itself is never modified.
class UnmarkedCopy {
 public:
  UnmarkedCopy(const fs::path& input, const fs::path& output)
      : path_((output.has_parent_path() ? output.parent_path() : fs::path(".")) /
              fmt::format(".{}.unmarked-{}", input.filename().string(), ::getpid())) {
    fs::copy_file(input, path_, fs::copy_options::overwrite_existing);
    h5::clear_open_for_writing_mark(path_);
  }
  UnmarkedCopy(const UnmarkedCopy&) = delete;
  UnmarkedCopy& operator=(const UnmarkedCopy&) = delete;
  ~UnmarkedCopy() {
    std::error_code ignored;
    fs::remove(path_, ignored);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};
}  // namespace

void recover_trial_log(const fs::path& input, const fs::path& output, bool hdf5_1_8_format) {
  if (is_claimed(input))
    throw Error(fmt::format("{}: is being recorded now (an `eti record` holds it); recover it after that ends",
                            input.string()));
  ValidationReport report = validate_trial_log(input);
  std::optional<UnmarkedCopy> unmarked;
  if (!report.ok() && h5::marked_open_for_writing(input)) {
    unmarked.emplace(input, output);
    report = validate_trial_log(unmarked->path());
  }
  if (!report.ok()) throw Error(fmt::format("cannot recover: {}", naming_file(input, first_error(report))));
  h5::Handle source = open_trial_log(unmarked ? unmarked->path() : input);
  if (h5::exists(source.get(), "outcome"))
    throw Error(fmt::format("{}: is a finished log (it has an outcome); nothing to recover", input.string()));
  write_new_file_atomically(output, [&](const fs::path& temp_path) {
    h5::Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    if (hdf5_1_8_format) H5Pset_libver_bounds(access.get(), H5F_LIBVER_EARLIEST, H5F_LIBVER_V18);
    hid_t created = H5Fcreate(temp_path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get());
    if (created < 0) throw Error(fmt::format("cannot create {}", output.string()));
    h5::Handle target(created, H5Fclose);
    h5::copy_attributes(source.get(), target.get());
    std::map<std::string, long long> complete_rows(report.rows_beyond_complete.begin(),
                                                   report.rows_beyond_complete.end());
    copy_group(source.get(), target.get(), "", complete_rows);
    write_outcome(target.get(), logged_outcome(target.get(), report));
  });
  const ValidationReport recovered = validate_trial_log(output);
  if (!recovered.ok())
    throw Error(fmt::format("{}: recovered log does not validate: {}", output.string(), first_error(recovered)));
}
}  // namespace eti::schema
