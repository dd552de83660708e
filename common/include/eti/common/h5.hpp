#pragma once
// Thin RAII layer over the HDF5 C API: every hid_t is owned by a Handle that closes it with the right function.
// Errors become eti::Error with the file/object path in the message; HDF5's own stack printing is silenced.
#include <hdf5.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace eti::h5 {

/// Owns one HDF5 identifier; move-only.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept : id_(other.id_), closer_(other.closer_) { other.id_ = H5I_INVALID_HID; }
  Handle& operator=(Handle&& other) noexcept;
  ~Handle() { reset(); }
  void reset();
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

/// Stops HDF5 from printing its error stack to stderr (we report our own one-line errors). Idempotent.
void silence_library_errors();

/// True when the file starts with the HDF5 signature (a quick "is this HDF5 at all" test).
bool looks_like_hdf5(const std::filesystem::path& path);

Handle create_file(const std::filesystem::path& path);  // truncates
/// Opens an outside file for reading, guarded: the superblock is looked at first, then the whole file is read once
/// in a child process with a time limit (check_readable), so that a file on which the library crashes or hangs
/// ends in "PATH: unreadable HDF5 (...)" instead of taking the command down.
Handle open_file_read(const std::filesystem::path& path);
/// Reads every object, attribute and data row of the file in a child process; throws eti::Error naming the file
/// when the library fails, crashes or does not finish. Remembered per file (path, size, modification time).
/// `limit` replaces the default time limit (20 s + 1 s per 16 MiB).
void check_readable(const std::filesystem::path& path, std::optional<std::chrono::milliseconds> limit = std::nullopt);
/// Whether the superblock still carries the "open for writing" mark of a writer that never closed the file (a
/// writer killed outside SWMR streaming); the library refuses to open such a file.
bool marked_open_for_writing(const std::filesystem::path& path);
/// Clears that mark in place, as `h5clear -s` does (use it on a copy: recordings are never modified). Throws when
/// the superblock's checksum is wrong before the change.
void clear_open_for_writing_mark(const std::filesystem::path& path);
/// Forgets which files check_readable has read (benchmarks measure the check itself).
void forget_checked_files();
/// Refuses a dataset that declares more data than the file can hold (checked before anything is allocated).
void check_stored_size(hid_t dataset, const std::string& where);
Handle open_file_write(const std::filesystem::path& path);
void flush(hid_t file);

/// Whether `path` (relative to loc, '/'-separated) exists, checking each component so that missing parents are
/// not an error.
bool exists(hid_t loc, std::string_view path);
bool is_group(hid_t loc, std::string_view path);
bool is_dataset(hid_t loc, std::string_view path);
Handle open_group(hid_t loc, std::string_view path);
/// Creates the group and any missing parents; returns the group.
Handle require_group(hid_t loc, std::string_view path);
Handle open_dataset(hid_t loc, std::string_view path);
/// Names of the direct children of a group, in name order.
std::vector<std::string> list_children(hid_t group);

/// The element type of a dataset or attribute, as the schema names it: f64, f32, i64, i32, u64, u32, u8,
/// string; "other" for anything else.
std::string dtype_name(hid_t type);
std::string dataset_dtype(hid_t loc, std::string_view path);
std::vector<hsize_t> dataset_shape(hid_t loc, std::string_view path);

template <class T>
hid_t native_type();

/// Creation properties of an appendable dataset whose rows have `row_shape` (the dimensions after the first) of
/// `element_size`-byte values: chunks of about 32 KiB of whole rows, shuffled (values of more than one byte) and
/// deflated. Only filters every HDF5 build ships, so h5py and MATLAB read such datasets without plugins.
Handle compressed_rows_creation(const std::vector<hsize_t>& row_shape, size_t element_size);

/// Writes a dataset with the given shape (row-major); `units` becomes its "units" attribute (SI, or "1").
/// `chunk_rows` > 0 makes the first dimension unlimited and chunked so the dataset can be appended to.
template <class T>
void write_dataset(hid_t loc, std::string_view path, const std::vector<T>& data, const std::vector<hsize_t>& shape,
                   std::string_view units, hsize_t chunk_rows = 0);
/// Writes rows into an extendible dataset made by compressed_rows_creation (`shape` has at least one dimension).
template <class T>
void write_compressed_rows(hid_t loc, std::string_view path, const std::vector<T>& data,
                           const std::vector<hsize_t>& shape, std::string_view units);
template <class T>
std::vector<T> read_dataset(hid_t loc, std::string_view path, std::vector<hsize_t>* shape = nullptr);
/// Appends rows to a chunked dataset created with chunk_rows > 0; `data` holds whole rows.
template <class T>
void append_rows(hid_t loc, std::string_view path, const std::vector<T>& data);

void write_string_dataset(hid_t loc, std::string_view path, std::string_view text);
std::string read_string_dataset(hid_t loc, std::string_view path);
void write_string_list(hid_t loc, std::string_view path, const std::vector<std::string>& values);
std::vector<std::string> read_string_list(hid_t loc, std::string_view path);

bool has_attribute(hid_t object, std::string_view name);
std::string attribute_dtype(hid_t object, std::string_view name);
void write_attribute(hid_t object, std::string_view name, std::string_view value);
void write_attribute(hid_t object, std::string_view name, const char* value);
void write_attribute(hid_t object, std::string_view name, double value);
void write_attribute(hid_t object, std::string_view name, std::int64_t value);
std::string read_string_attribute(hid_t object, std::string_view name);
double read_double_attribute(hid_t object, std::string_view name);
std::int64_t read_int_attribute(hid_t object, std::string_view name);

/// Copies every attribute of `source` onto `target` (numbers of any native type and text).
void copy_attributes(hid_t source, hid_t target);

/// Name of an object for messages ("/probes/gum_force_N").
std::string object_name(hid_t object);
}  // namespace eti::h5
