#include "eti/schema/trial_log_writer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/common/file_claim.hpp"
#include "eti/common/h5.hpp"
#include "eti/schema/trial_log.hpp"
#include "trial_log_h5.hpp"

namespace eti::schema {
namespace fs = std::filesystem;

struct TrialLogWriter::State {
  struct Column {
    std::string path;
    std::string dtype;
    hsize_t row_width = 1;
    std::vector<hsize_t> row_shape;  // trailing dimensions
    size_t element_size = 8;
    std::vector<unsigned char> pending;  // rows not yet written
    hsize_t written_rows = 0;
    hsize_t pending_rows = 0;
    h5::Handle dataset;
  };
  void check_open(const char* operation) const;
  void check_declaring(const std::string& path) const;
  void write_pending(Column& column);
  void flush();

  std::filesystem::path final_path;
  std::filesystem::path partial_path;
  FileClaim claim;
  h5::Handle file;
  std::vector<Column> columns;
  bool streaming = false;
  bool finished = false;
};

namespace {
void write_attributes(hid_t object, const Attributes& attributes) {
  for (const auto& attribute : attributes)
    std::visit([&](const auto& v) { h5::write_attribute(object, attribute.first, v); }, attribute.second);
}

template <class T>
const char* dtype_of();
template <>
const char* dtype_of<double>() {
  return "f64";
}
template <>
const char* dtype_of<std::int64_t>() {
  return "i64";
}
template <>
const char* dtype_of<std::int32_t>() {
  return "i32";
}
template <>
const char* dtype_of<std::uint64_t>() {
  return "u64";
}
template <>
const char* dtype_of<std::uint8_t>() {
  return "u8";
}

hid_t native_type_of(const std::string& dtype) {
  if (dtype == "f64") return H5T_NATIVE_DOUBLE;
  if (dtype == "i64") return H5T_NATIVE_INT64;
  if (dtype == "i32") return H5T_NATIVE_INT32;
  if (dtype == "u64") return H5T_NATIVE_UINT64;
  if (dtype == "u8") return H5T_NATIVE_UINT8;
  throw Error(fmt::format("trial-log writer: dtype {} cannot be streamed", dtype));
}

// The first free `<partial>.N`: where an abandoned partial is moved aside.
fs::path aside_path_for(const fs::path& partial) {
  for (int n = 1;; ++n) {
    fs::path aside(fmt::format("{}.{}", partial.string(), n));
    if (!fs::exists(aside)) return aside;
  }
}

FileClaim claim_partial(const fs::path& final_path, const fs::path& partial, const WriterOptions& options) {
  FileClaim::Refusal refusal = FileClaim::Refusal::none;
  FileClaim claim = FileClaim::create(partial, refusal);
  if (refusal == FileClaim::Refusal::exists_abandoned && options.move_aside_abandoned_partial) {
    const fs::path aside = aside_path_for(partial);
    fs::rename(partial, aside);
    std::fprintf(stderr, "eti: moved the interrupted recording %s aside to %s\n", partial.c_str(), aside.c_str());
    claim = FileClaim::create(partial, refusal);
  }
  switch (refusal) {
    case FileClaim::Refusal::exists_live:
      throw Error(fmt::format("{}: another `eti record` is recording {} now; choose another -o", partial.string(),
                              final_path.string()));
    case FileClaim::Refusal::exists_abandoned:
      throw Error(fmt::format(
          "{}: an interrupted recording of {} is kept there; `eti log recover {}` closes it as a log, or --force "
          "moves it aside and records anew",
          partial.string(), final_path.string(), partial.string()));
    case FileClaim::Refusal::none:
      break;
  }
  if (!claim.held()) throw Error(fmt::format("cannot create {}", partial.string()));
  return claim;
}

// Copies the datasets below `path` with H5Ocopy, groups and attributes one by one (HDF5 1.10's H5Ocopy crashes on
// a group whose many text attributes are stored densely, as /meta's are).
void copy_objects(hid_t source, hid_t target, const std::string& path, hid_t copy_properties) {
  h5::Handle group = h5::open_group(source, path);
  for (const std::string& child : h5::list_children(group.get())) {
    const std::string child_path = path == "/" ? child : path + "/" + child;
    if (h5::is_group(source, child_path)) {
      h5::Handle target_group = h5::require_group(target, child_path);
      h5::copy_attributes(h5::open_group(source, child_path).get(), target_group.get());
      copy_objects(source, target, child_path, copy_properties);
      continue;
    }
    if (H5Ocopy(source, child_path.c_str(), target, child_path.c_str(), copy_properties, H5P_DEFAULT) < 0)
      throw Error(fmt::format("cannot copy '{}'", child_path));
    h5::copy_attributes(h5::open_dataset(source, child_path).get(), h5::open_dataset(target, child_path).get());
  }
}

// A copy of the closed streaming file, object by object. SWMR writing never reuses file space (a reader may still
// look at it), so the space of every partial last chunk that a flush compressed again stays behind as garbage;
// H5Ocopy takes only the chunks in use, still compressed, so the copy costs about a read of the log.
h5::Handle copy_compacted(const fs::path& source_path, const fs::path& target_path) {
  h5::Handle source(H5Fopen(source_path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!source.valid()) throw Error(fmt::format("cannot open {}", source_path.string()));
  h5::Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_libver_bounds(access.get(), H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  h5::Handle target(H5Fcreate(target_path.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, access.get()), H5Fclose);
  if (!target.valid()) throw Error(fmt::format("cannot create {}", target_path.string()));
  h5::Handle copy_properties(H5Pcreate(H5P_OBJECT_COPY), H5Pclose);
  H5Pset_copy_object(copy_properties.get(), H5O_COPY_WITHOUT_ATTR_FLAG);
  h5::copy_attributes(source.get(), target.get());
  try {
    copy_objects(source.get(), target.get(), "/", copy_properties.get());
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", source_path.string(), e.what()));
  }
  return target;
}
}  // namespace

fs::path partial_path_for(const fs::path& final_path) { return fs::path(final_path.string() + ".partial"); }

TrialLogWriter::TrialLogWriter(fs::path final_path, const Attributes& meta, std::string_view scene_text,
                               const WriterOptions& options)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.final_path = std::move(final_path);
  s.partial_path = partial_path_for(s.final_path);
  if (s.final_path.empty()) throw Error("the trial log needs a file name (-o)");
  if (fs::exists(s.final_path))
    throw Error(fmt::format("{} exists already; a recording never overwrites a log", s.final_path.string()));
  s.claim = claim_partial(s.final_path, s.partial_path, options);
  h5::silence_library_errors();
  // SWMR needs the latest file format.
  h5::Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  H5Pset_libver_bounds(access.get(), H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  hid_t file = H5Fcreate(s.partial_path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.get());
  if (file < 0) throw Error(fmt::format("cannot create {}", s.partial_path.string()));
  s.file = h5::Handle(file, H5Fclose);
  write_trial_log_header(s.file.get());
  add_group("meta", meta);
  add_group("scene", {{"format", std::string("json")}});
  h5::write_string_dataset(s.file.get(), "scene/text", scene_text);
  add_group("inputs");
}

TrialLogWriter::TrialLogWriter(TrialLogWriter&&) noexcept = default;
TrialLogWriter& TrialLogWriter::operator=(TrialLogWriter&&) noexcept = default;

TrialLogWriter::~TrialLogWriter() {
  if (!state_ || !state_->file.valid() || state_->finished) return;
  try {
    state_->flush();
  } catch (...) {
    // A destructor must not throw; what was flushed before stays readable.
  }
}

void TrialLogWriter::State::check_open(const char* operation) const {
  if (!file.valid() || finished) throw Error(fmt::format("trial-log writer: {} after finish()", operation));
}

void TrialLogWriter::State::check_declaring(const std::string& path) const {
  check_open("declare");
  if (streaming) throw Error(fmt::format("trial-log writer: '{}' declared after start()", path));
}

void TrialLogWriter::add_group(const std::string& path, const Attributes& attributes) {
  state_->check_declaring(path);
  group_spec(path);  // the schema must know it
  h5::Handle group = h5::require_group(state_->file.get(), path);
  write_attributes(group.get(), attributes);
}

namespace {
// The trailing dimensions of an appendable dataset's rows, from the schema (an open one from `row_width`).
std::vector<hsize_t> row_shape_of(const std::string& path, const nlohmann::json& spec,
                                  std::optional<std::uint64_t> row_width) {
  const nlohmann::json& shape = spec.at("shape");
  if (shape.empty() || !shape[0].is_string())
    throw Error(fmt::format("trial-log writer: '{}' is not an appendable dataset", path));
  std::vector<hsize_t> row_shape;
  for (size_t axis = 1; axis < shape.size(); ++axis) {
    if (shape[axis].is_number_integer())
      row_shape.push_back(shape[axis].get<hsize_t>());
    else if (row_width.has_value())
      row_shape.push_back(*row_width);
    else
      throw Error(
          fmt::format("trial-log writer: '{}' needs a row width for '{}'", path, shape[axis].get<std::string>()));
  }
  return row_shape;
}

h5::Handle create_rows_dataset(hid_t file, const std::string& path, const std::string& dtype,
                               const std::vector<hsize_t>& row_shape, size_t element_size) {
  std::vector<hsize_t> dims = {0};
  std::vector<hsize_t> max_dims = {H5S_UNLIMITED};
  for (hsize_t d : row_shape) {
    dims.push_back(d);
    max_dims.push_back(d);
  }
  h5::Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), max_dims.data()), H5Sclose);
  h5::Handle create = h5::compressed_rows_creation(row_shape, element_size);
  h5::Handle link(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(link.get(), 1);
  hid_t dataset =
      H5Dcreate2(file, path.c_str(), native_type_of(dtype), space.get(), link.get(), create.get(), H5P_DEFAULT);
  if (dataset < 0) throw Error(fmt::format("trial-log writer: cannot create '{}'", path));
  return h5::Handle(dataset, H5Dclose);
}
}  // namespace

ColumnId TrialLogWriter::declare(const std::string& path, std::optional<std::uint64_t> row_width) {
  state_->check_declaring(path);
  const nlohmann::json& spec = dataset_spec(path);
  State::Column column;
  column.path = path;
  column.dtype = spec.at("dtype").get<std::string>();
  column.row_shape = row_shape_of(path, spec, row_width);
  column.row_width = 1;
  for (hsize_t d : column.row_shape) column.row_width *= d;
  column.element_size = H5Tget_size(native_type_of(column.dtype));
  column.dataset = create_rows_dataset(state_->file.get(), path, column.dtype, column.row_shape, column.element_size);
  h5::write_attribute(column.dataset.get(), "units", spec.at("units").get<std::string>());
  state_->columns.push_back(std::move(column));
  return ColumnId{state_->columns.size() - 1};
}

ColumnId TrialLogWriter::declare(Probe probe) { return declare(fmt::format("probes/{}", info(probe).name)); }

void TrialLogWriter::write_strings(const std::string& path, const std::vector<std::string>& values) {
  state_->check_declaring(path);
  dataset_spec(path);
  h5::write_string_list(state_->file.get(), path, values);
}

void TrialLogWriter::write_fixed(const std::string& path, const std::vector<double>& values,
                                 const std::vector<std::uint64_t>& shape) {
  state_->check_declaring(path);
  const nlohmann::json& spec = dataset_spec(path);
  h5::write_dataset(state_->file.get(), path, values, std::vector<hsize_t>(shape.begin(), shape.end()),
                    spec.at("units").get<std::string>());
}

void TrialLogWriter::start() {
  state_->check_open("start");
  if (state_->streaming) return;
  if (H5Fstart_swmr_write(state_->file.get()) < 0)
    throw Error(fmt::format("cannot start SWMR writing on {}", state_->partial_path.string()));
  state_->streaming = true;
}

std::vector<unsigned char>& TrialLogWriter::pending_rows(ColumnId id, const char* dtype, std::size_t values,
                                                         bool one_row) {
  state_->check_open("append");
  if (id.index >= state_->columns.size()) throw Error("trial-log writer: unknown column");
  State::Column& column = state_->columns[id.index];
  if (column.dtype != dtype)
    throw Error(fmt::format("trial-log writer: '{}' holds {}, not {}", column.path, column.dtype, dtype));
  if (one_row ? values != column.row_width : values % column.row_width != 0)
    throw Error(fmt::format("trial-log writer: '{}' rows have {} values, got {}{}", column.path, column.row_width,
                            values, one_row ? "" : " in all"));
  column.pending_rows += values / column.row_width;
  return column.pending;
}

template <class T>
void TrialLogWriter::append(ColumnId id, std::span<const T> row) {
  std::vector<unsigned char>& pending = pending_rows(id, dtype_of<T>(), row.size(), true);
  const auto* bytes = reinterpret_cast<const unsigned char*>(row.data());
  pending.insert(pending.end(), bytes, bytes + row.size_bytes());
}

template <class T>
void TrialLogWriter::append_rows(ColumnId id, std::span<const T> rows) {
  std::vector<unsigned char>& pending = pending_rows(id, dtype_of<T>(), rows.size(), false);
  const auto* bytes = reinterpret_cast<const unsigned char*>(rows.data());
  pending.insert(pending.end(), bytes, bytes + rows.size_bytes());
}

template void TrialLogWriter::append_rows<std::uint8_t>(ColumnId, std::span<const std::uint8_t>);
template void TrialLogWriter::append_rows<double>(ColumnId, std::span<const double>);
template void TrialLogWriter::append_rows<std::int64_t>(ColumnId, std::span<const std::int64_t>);
template void TrialLogWriter::append_rows<std::int32_t>(ColumnId, std::span<const std::int32_t>);
template void TrialLogWriter::append_rows<std::uint64_t>(ColumnId, std::span<const std::uint64_t>);
template void TrialLogWriter::append<double>(ColumnId, std::span<const double>);
template void TrialLogWriter::append<std::int64_t>(ColumnId, std::span<const std::int64_t>);
template void TrialLogWriter::append<std::int32_t>(ColumnId, std::span<const std::int32_t>);
template void TrialLogWriter::append<std::uint64_t>(ColumnId, std::span<const std::uint64_t>);
template void TrialLogWriter::append<std::uint8_t>(ColumnId, std::span<const std::uint8_t>);

void TrialLogWriter::State::write_pending(Column& column) {
  if (column.pending_rows == 0) return;
  std::vector<hsize_t> new_dims = {column.written_rows + column.pending_rows};
  new_dims.insert(new_dims.end(), column.row_shape.begin(), column.row_shape.end());
  if (H5Dset_extent(column.dataset.get(), new_dims.data()) < 0)
    throw Error(fmt::format("trial-log writer: cannot extend '{}'", column.path));
  h5::Handle file_space(H5Dget_space(column.dataset.get()), H5Sclose);
  std::vector<hsize_t> start(new_dims.size(), 0);
  start[0] = column.written_rows;
  std::vector<hsize_t> count = new_dims;
  count[0] = column.pending_rows;
  H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  h5::Handle memory_space(H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr), H5Sclose);
  if (H5Dwrite(column.dataset.get(), native_type_of(column.dtype), memory_space.get(), file_space.get(), H5P_DEFAULT,
               column.pending.data()) < 0)
    throw Error(fmt::format("trial-log writer: cannot write '{}'", column.path));
  column.written_rows += column.pending_rows;
  column.pending_rows = 0;
  column.pending.clear();
}

void TrialLogWriter::State::flush() {
  check_open("flush");
  // If the process dies inside this loop, datasets may differ by the rows of this flush; readers of an
  // incomplete log use the shortest (see data-schema/trial-log-v1.md).
  for (Column& column : columns) write_pending(column);
  if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) throw Error(fmt::format("cannot flush {}", partial_path.string()));
}

void TrialLogWriter::flush() { state_->flush(); }

std::uint64_t TrialLogWriter::row_count(ColumnId id) const {
  const State::Column& column = state_->columns.at(id.index);
  return column.written_rows + column.pending_rows;
}

fs::path TrialLogWriter::finish(const LoggedOutcome& outcome) {
  State& s = *state_;
  s.check_open("finish");
  s.flush();
  for (State::Column& column : s.columns) column.dataset.reset();
  s.file.reset();
  s.finished = true;
  // SWMR forbids new objects, so the outcome goes into a copy of the closed streaming file; the copy takes the
  // final name only if it is free. A kill before that leaves the `.partial` whole (its events hold the outcome).
  write_new_file_atomically(s.final_path, [&](const fs::path& temp_path) {
    h5::Handle file = copy_compacted(s.partial_path, temp_path);
    write_outcome(file.get(), outcome);
  });
  std::error_code ignored;
  fs::remove(s.partial_path, ignored);
  s.claim.release();
  return s.final_path;
}

bool TrialLogWriter::has_streamed_rows() const {
  return std::any_of(state_->columns.begin(), state_->columns.end(),
                     [](const State::Column& c) { return c.written_rows + c.pending_rows > 0; });
}

void TrialLogWriter::discard() {
  for (State::Column& column : state_->columns) column.dataset.reset();
  state_->file.reset();
  state_->finished = true;
  std::error_code ignored;
  fs::remove(state_->partial_path, ignored);
  state_->claim.release();
}

const fs::path& TrialLogWriter::partial_path() const { return state_->partial_path; }
}  // namespace eti::schema
