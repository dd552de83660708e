// The guarded open of outside HDF5 files: a cheap look at the superblock, then a complete read of the file in a
// child process with a time limit (HDF5 1.10 can crash or loop forever on a malformed file), then the real open.
#include <fmt/format.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <fstream>
#include <map>
#include <mutex>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/common/isolated_run.hpp"

namespace eti::h5 {
namespace fs = std::filesystem;
namespace {
// No lossless filter HDF5 ships packs data tighter than this (deflate's limit is about 1,032:1).
constexpr double kMaxCompressionRatio = 1100.0;
constexpr hsize_t kSlabBytes = hsize_t{16} << 20;
constexpr hsize_t kSlackBytes = hsize_t{1} << 20;
constexpr unsigned kSwmrReadAttempts = 2;

std::uint64_t little_endian(const unsigned char* bytes, int size) {
  std::uint64_t value = 0;
  for (int i = size - 1; i >= 0; --i) value = (value << 8) | bytes[i];
  return value;
}

// The superblock's end-of-file address, when its version and field sizes are ones HDF5 writes.
struct Superblock {
  int version = 0;
  int offset_bytes = 8;
  std::uint64_t end_of_file = 0;
  bool open_for_writing = false;
};

Superblock read_superblock(const fs::path& path) {
  std::array<unsigned char, 96> bytes{};
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(bytes.data()), bytes.size());
  const auto got = static_cast<std::size_t>(in.gcount());
  Superblock sb;
  sb.version = bytes[8];
  const bool modern = sb.version >= 2;
  sb.offset_bytes = bytes[modern ? 9 : 13];
  const int length_bytes = bytes[modern ? 10 : 14];
  auto valid_size = [](int size) { return size == 2 || size == 4 || size == 8; };
  if (sb.version > 3 || !valid_size(sb.offset_bytes) || !valid_size(length_bytes))
    throw Error(fmt::format("{}: unreadable HDF5 (superblock version {} with {}-byte addresses)", path.string(),
                            sb.version, sb.offset_bytes));
  // Addresses: base, extension (v2+) or free space (v0/1), then the end-of-file address.
  const std::size_t addresses = modern ? 12 : (sb.version == 1 ? 28 : 24);
  const std::size_t eof_at = addresses + 2 * static_cast<std::size_t>(sb.offset_bytes);
  if (got < eof_at + static_cast<std::size_t>(sb.offset_bytes))
    throw Error(fmt::format("{}: unreadable HDF5 (the file ends inside its superblock)", path.string()));
  sb.end_of_file = little_endian(bytes.data() + eof_at, sb.offset_bytes);
  sb.open_for_writing = modern ? bytes[11] != 0 : little_endian(bytes.data() + 20, 4) != 0;
  return sb;
}

// A file cut short (a copy that did not finish) ends before the end its superblock names. A file still marked
// open for writing may legitimately lag its superblock (a killed streaming recording), so it is left to HDF5.
void check_superblock(const fs::path& path) {
  const Superblock sb = read_superblock(path);
  const auto size = static_cast<std::uint64_t>(fs::file_size(path));
  if (!sb.open_for_writing && sb.end_of_file > size)
    throw Error(fmt::format("{}: unreadable HDF5 (the file is {} bytes but its superblock says {}: cut short?)",
                            path.string(), size, sb.end_of_file));
}

hid_t open_read_only(const fs::path& path) {
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  // A recording killed while streaming in SWMR mode keeps its "open for writing" mark; SWMR-read mode opens it
  // anyway and sees everything flushed before the kill.
  // HDF5 retries a metadata read whose checksum fails up to 100 times in this mode, sleeping between tries, in
  // case a live writer is mid-flush; a killed recording has no writer, so a bad checksum is corruption.
  if (file < 0) {
    Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    H5Pset_metadata_read_attempts(access.get(), kSwmrReadAttempts);
    file = H5Fopen(path.c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, access.get());
  }
  return file;
}

bool holds_variable_length(hid_t type) { return H5Tis_variable_str(type) > 0 || H5Tdetect_class(type, H5T_VLEN) > 0; }

// Reads `points` elements of `space` (a selection of the dataset's or attribute's extent) and frees them.
template <class Read>
void read_and_discard(hid_t memory_type, hid_t memory_space, hsize_t points, const Read& read) {
  const std::size_t element = H5Tget_size(memory_type);
  std::vector<unsigned char> buffer(std::max<std::size_t>(1, element * static_cast<std::size_t>(points)));
  if (read(buffer.data()) < 0) throw Error("cannot read");
  if (holds_variable_length(memory_type)) H5Dvlen_reclaim(memory_type, memory_space, H5P_DEFAULT, buffer.data());
}

Handle native_type_of(hid_t object_type, const std::string& what) {
  Handle native(H5Tget_native_type(object_type, H5T_DIR_DEFAULT), H5Tclose);
  if (!native.valid()) throw Error(fmt::format("{} has a type this library cannot read", what));
  return native;
}

void read_attribute(hid_t object, const char* name, hsize_t file_bytes, const std::string& where) {
  const std::string what = fmt::format("attribute '{}' of '{}'", name, where);
  Handle attribute(H5Aopen(object, name, H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attribute.get()), H5Tclose);
  Handle space(H5Aget_space(attribute.get()), H5Sclose);
  if (!attribute.valid() || !type.valid() || !space.valid()) throw Error(fmt::format("cannot open {}", what));
  const hssize_t points = H5Sget_simple_extent_npoints(space.get());
  if (points < 0 || static_cast<double>(points) * H5Tget_size(type.get()) > static_cast<double>(file_bytes))
    throw Error(fmt::format("{} declares more data than the file holds", what));
  Handle native = native_type_of(type.get(), what);
  read_and_discard(native.get(), space.get(), static_cast<hsize_t>(points),
                   [&](void* buffer) { return H5Aread(attribute.get(), native.get(), buffer); });
}

void read_attributes(hid_t object, hsize_t file_bytes, const std::string& where) {
  struct Context {
    hsize_t file_bytes;
    const std::string* where;
    std::string error;
  } context{file_bytes, &where, {}};
  auto visit = [](hid_t location, const char* name, const H5A_info_t*, void* data) -> herr_t {
    auto& c = *static_cast<Context*>(data);
    try {
      read_attribute(location, name, c.file_bytes, *c.where);
      return 0;
    } catch (const std::exception& e) {
      c.error = e.what();
      return -1;
    }
  };
  hsize_t index = 0;
  if (H5Aiterate2(object, H5_INDEX_NAME, H5_ITER_INC, &index, visit, &context) < 0)
    throw Error(context.error.empty() ? fmt::format("cannot list the attributes of '{}'", where) : context.error);
}

// Every row of the dataset, a slab at a time, so that memory stays bounded whatever its size.
void read_dataset_rows(hid_t dataset, const std::string& where) {
  Handle type(H5Dget_type(dataset), H5Tclose);
  Handle space(H5Dget_space(dataset), H5Sclose);
  if (!type.valid() || !space.valid()) throw Error(fmt::format("cannot open dataset '{}'", where));
  Handle native = native_type_of(type.get(), fmt::format("dataset '{}'", where));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw Error(fmt::format("cannot read the shape of '{}'", where));
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  check_stored_size(dataset, where);
  if (rank == 0) {
    read_and_discard(native.get(), space.get(), 1, [&](void* buffer) {
      return H5Dread(dataset, native.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer);
    });
    return;
  }
  hsize_t row_points = 1;
  for (std::size_t axis = 1; axis < dims.size(); ++axis) row_points *= dims[axis];
  const hsize_t row_bytes = std::max<hsize_t>(1, row_points * H5Tget_size(native.get()));
  const hsize_t rows_per_slab = std::max<hsize_t>(1, kSlabBytes / row_bytes);
  for (hsize_t first = 0; first < dims[0] && row_points > 0; first += rows_per_slab) {
    std::vector<hsize_t> start(dims.size(), 0);
    std::vector<hsize_t> count = dims;
    start[0] = first;
    count[0] = std::min(rows_per_slab, dims[0] - first);
    Handle file_space(H5Dget_space(dataset), H5Sclose);
    if (H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr) < 0)
      throw Error(fmt::format("cannot select rows of '{}'", where));
    Handle memory_space(H5Screate_simple(rank, count.data(), nullptr), H5Sclose);
    read_and_discard(native.get(), memory_space.get(), count[0] * row_points, [&](void* buffer) {
      return H5Dread(dataset, native.get(), memory_space.get(), file_space.get(), H5P_DEFAULT, buffer);
    });
  }
}

// Opens every object by its name (the lookups readers make), then reads its attributes and, for a dataset, its data.
void read_every_object(hid_t file) {
  const hsize_t file_bytes = [&] {
    hsize_t size = 0;
    H5Fget_filesize(file, &size);
    return size;
  }();
  struct Context {
    hid_t file;
    hsize_t file_bytes;
    std::string error;
  } context{file, file_bytes, {}};
  auto visit = [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
    auto& c = *static_cast<Context*>(data);
    try {
      Handle object(H5Oopen(c.file, name, H5P_DEFAULT), H5Oclose);
      if (!object.valid()) throw Error(fmt::format("cannot open object '{}'", name));
      read_attributes(object.get(), c.file_bytes, name);
      if (info->type == H5O_TYPE_DATASET) read_dataset_rows(object.get(), name);
      return 0;
    } catch (const std::exception& e) {
      c.error = e.what();
      return -1;
    }
  };
  if (H5Ovisit2(file, H5_INDEX_NAME, H5_ITER_INC, visit, &context, H5O_INFO_BASIC) < 0)
    throw Error(context.error.empty() ? "cannot walk its objects" : context.error);
}

std::chrono::milliseconds read_time_limit(std::uintmax_t file_bytes) {
  // Generous: a sound file reads at hundreds of MB/s; a malformed one that loops never ends.
  return std::chrono::milliseconds(20'000 + static_cast<long long>(file_bytes / (16 << 20)) * 1'000);
}

std::string describe(const IsolatedRun& run, std::chrono::milliseconds limit) {
  switch (run.status) {
    case IsolatedRun::Status::failed:
      return run.output;
    case IsolatedRun::Status::crashed:
      return fmt::format("the HDF5 library crashed reading it: {}", signal_name(run.signal));
    case IsolatedRun::Status::timed_out:
      return fmt::format("the HDF5 library did not finish reading it in {} s", limit.count() / 1000);
    case IsolatedRun::Status::ok:
      break;
  }
  return "";
}

// Files already read whole by a child, by path, size and modification time: each is checked once per process.
struct CheckedFiles {
  std::mutex mutex;
  std::map<std::string, std::pair<std::uintmax_t, std::int64_t>> files;
};
CheckedFiles& checked_files() {
  static CheckedFiles checked;
  return checked;
}

// Reads the file named by the request whole; serves every guarded open of this process.
std::string read_whole_file(const std::string& path) {
  silence_library_errors();
  const hid_t opened = open_read_only(path);
  if (opened < 0) throw Error("the library cannot open it");
  Handle file(opened, H5Fclose);
  read_every_object(file.get());
  return std::string();
}

IsolatedWorker& reader_process() {
  static IsolatedWorker worker(read_whole_file);
  return worker;
}

std::pair<std::uintmax_t, std::int64_t> identity(const fs::path& path) {
  struct stat info {};
  if (::stat(path.c_str(), &info) != 0) return {0, 0};
  return {static_cast<std::uintmax_t>(info.st_size), info.st_mtim.tv_sec * 1'000'000'000LL + info.st_mtim.tv_nsec};
}
}  // namespace

void check_stored_size(hid_t dataset, const std::string& where) {
  Handle type(H5Dget_type(dataset), H5Tclose);
  Handle space(H5Dget_space(dataset), H5Sclose);
  Handle create(H5Dget_create_plist(dataset), H5Pclose);
  Handle file(H5Iget_file_id(dataset), H5Fclose);
  const hssize_t points = H5Sget_simple_extent_npoints(space.get());
  hsize_t file_bytes = 0;
  if (!type.valid() || !create.valid() || points < 0 || H5Fget_filesize(file.get(), &file_bytes) < 0)
    throw Error(fmt::format("cannot read the shape of '{}'", where));
  // Rows a killed writer declared but did not store read as fill values, so the bound is the file's size (times
  // what a filter can pack into it), not the dataset's own storage.
  const double declared = static_cast<double>(points) * static_cast<double>(H5Tget_size(type.get()));
  const double ratio = H5Pget_nfilters(create.get()) > 0 ? kMaxCompressionRatio : 2.0;
  if (declared > static_cast<double>(file_bytes) * ratio + static_cast<double>(kSlackBytes))
    throw Error(
        fmt::format("dataset '{}' declares {:.0f} bytes of data in a file of {} bytes", where, declared, file_bytes));
}

void check_readable(const fs::path& path, std::optional<std::chrono::milliseconds> time_limit) {
  const auto id = identity(path);
  CheckedFiles& checked = checked_files();
  const std::string key = fs::absolute(path).lexically_normal().string();
  {
    const std::lock_guard lock(checked.mutex);
    const auto known = checked.files.find(key);
    if (known != checked.files.end() && known->second == id) return;
  }
  check_superblock(path);
  const auto limit = time_limit.value_or(read_time_limit(id.first));
  const IsolatedRun run = [&] {
    const std::lock_guard lock(checked.mutex);  // one request at a time on the reader process
    return reader_process().call(key, limit);
  }();
  if (run.status != IsolatedRun::Status::ok)
    throw Error(fmt::format("{}: unreadable HDF5 ({})", path.string(), describe(run, limit)));
  const std::lock_guard lock(checked.mutex);
  checked.files[key] = id;
}

void forget_checked_files() {
  CheckedFiles& checked = checked_files();
  const std::lock_guard lock(checked.mutex);
  checked.files.clear();
}

Handle open_file_read(const fs::path& path) {
  silence_library_errors();
  if (!fs::exists(path)) throw Error(fmt::format("{}: no such file", path.string()));
  if (!looks_like_hdf5(path)) throw Error(fmt::format("{}: not an HDF5 file", path.string()));
  check_readable(path);
  const hid_t file = open_read_only(path);
  if (file < 0) throw Error(fmt::format("{}: cannot open HDF5 file (truncated or corrupt)", path.string()));
  return Handle(file, H5Fclose);
}
}  // namespace eti::h5
