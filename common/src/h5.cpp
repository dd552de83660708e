#include "eti/common/h5.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <fstream>

#include "eti/common/error.hpp"

namespace eti::h5 {
namespace {
std::string to_string(std::string_view s) { return std::string(s); }

void check(herr_t status, std::string_view what) {
  if (status < 0) throw Error(fmt::format("HDF5: {} failed", what));
}

Handle make_dataspace(const std::vector<hsize_t>& shape, bool extendable) {
  std::vector<hsize_t> max_shape = shape;
  if (extendable && !max_shape.empty()) max_shape[0] = H5S_UNLIMITED;
  hid_t space = shape.empty() ? H5Screate(H5S_SCALAR)
                              : H5Screate_simple(static_cast<int>(shape.size()), shape.data(), max_shape.data());
  if (space < 0) throw Error("HDF5: cannot create dataspace");
  return Handle(space, H5Sclose);
}

Handle string_type() {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  check(H5Tset_size(type.get(), H5T_VARIABLE), "set string size");
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "set string charset");
  return type;
}
}  // namespace

Handle& Handle::operator=(Handle&& other) noexcept {
  if (this != &other) {
    reset();
    id_ = other.id_;
    closer_ = other.closer_;
    other.id_ = H5I_INVALID_HID;
  }
  return *this;
}

void Handle::reset() {
  if (id_ >= 0 && closer_ != nullptr) closer_(id_);
  id_ = H5I_INVALID_HID;
}

void silence_library_errors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

bool looks_like_hdf5(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::array<char, 8> signature{};
  if (!in.read(signature.data(), signature.size())) return false;
  static constexpr std::array<char, 8> kHdf5Signature = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  return signature == kHdf5Signature;
}

Handle create_file(const std::filesystem::path& path) {
  silence_library_errors();
  hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) throw Error(fmt::format("cannot create HDF5 file {}", path.string()));
  return Handle(file, H5Fclose);
}

Handle open_file_write(const std::filesystem::path& path) {
  silence_library_errors();
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  if (file < 0) throw Error(fmt::format("{}: cannot open HDF5 file for writing", path.string()));
  return Handle(file, H5Fclose);
}

void flush(hid_t file) { check(H5Fflush(file, H5F_SCOPE_GLOBAL), "flush"); }

bool exists(hid_t loc, std::string_view path) {
  std::string prefix;
  size_t start = 0;
  while (start <= path.size()) {
    size_t end = path.find('/', start);
    if (end == std::string_view::npos) end = path.size();
    if (end > start) {
      if (!prefix.empty()) prefix += '/';
      prefix += path.substr(start, end - start);
      if (H5Lexists(loc, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
      if (H5Oexists_by_name(loc, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    }
    start = end + 1;
  }
  return true;
}

namespace {
H5O_type_t object_type(hid_t loc, std::string_view path) {
  if (!exists(loc, path)) return H5O_TYPE_UNKNOWN;
  H5O_info_t info;
  if (H5Oget_info_by_name2(loc, to_string(path).c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0)
    return H5O_TYPE_UNKNOWN;
  return info.type;
}
}  // namespace

bool is_group(hid_t loc, std::string_view path) { return object_type(loc, path) == H5O_TYPE_GROUP; }
bool is_dataset(hid_t loc, std::string_view path) { return object_type(loc, path) == H5O_TYPE_DATASET; }

Handle open_group(hid_t loc, std::string_view path) {
  hid_t group = H5Gopen2(loc, to_string(path).c_str(), H5P_DEFAULT);
  if (group < 0) throw Error(fmt::format("missing group '{}'", path));
  return Handle(group, H5Gclose);
}

Handle require_group(hid_t loc, std::string_view path) {
  if (is_group(loc, path)) return open_group(loc, path);
  Handle link_props(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(link_props.get(), 1);
  hid_t group = H5Gcreate2(loc, to_string(path).c_str(), link_props.get(), H5P_DEFAULT, H5P_DEFAULT);
  if (group < 0) throw Error(fmt::format("cannot create group '{}'", path));
  return Handle(group, H5Gclose);
}

Handle open_dataset(hid_t loc, std::string_view path) {
  if (!is_dataset(loc, path)) throw Error(fmt::format("missing dataset '{}'", path));
  hid_t dataset = H5Dopen2(loc, to_string(path).c_str(), H5P_DEFAULT);
  if (dataset < 0) throw Error(fmt::format("cannot open dataset '{}'", path));
  return Handle(dataset, H5Dclose);
}

std::vector<std::string> list_children(hid_t group) {
  std::vector<std::string> names;
  auto collect = [](hid_t, const char* name, const H5L_info_t*, void* out) -> herr_t {
    static_cast<std::vector<std::string>*>(out)->emplace_back(name);
    return 0;
  };
  check(H5Literate(group, H5_INDEX_NAME, H5_ITER_INC, nullptr, collect, &names), "list group");
  return names;
}

std::string dtype_name(hid_t type) {
  const H5T_class_t type_class = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  if (type_class == H5T_FLOAT) return size == 8 ? "f64" : size == 4 ? "f32" : "other";
  if (type_class == H5T_STRING) return "string";
  if (type_class == H5T_INTEGER) {
    const bool is_signed = H5Tget_sign(type) == H5T_SGN_2;
    switch (size) {
      case 1:
        return is_signed ? "i8" : "u8";
      case 2:
        return is_signed ? "i16" : "u16";
      case 4:
        return is_signed ? "i32" : "u32";
      case 8:
        return is_signed ? "i64" : "u64";
      default:
        return "other";
    }
  }
  return "other";
}

std::string dataset_dtype(hid_t loc, std::string_view path) {
  Handle dataset = open_dataset(loc, path);
  Handle type(H5Dget_type(dataset.get()), H5Tclose);
  return dtype_name(type.get());
}

std::vector<hsize_t> dataset_shape(hid_t loc, std::string_view path) {
  Handle dataset = open_dataset(loc, path);
  Handle space(H5Dget_space(dataset.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) throw Error(fmt::format("cannot read shape of '{}'", path));
  std::vector<hsize_t> shape(static_cast<size_t>(rank));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), shape.data(), nullptr);
  return shape;
}

template <>
hid_t native_type<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
hid_t native_type<float>() {
  return H5T_NATIVE_FLOAT;
}
template <>
hid_t native_type<std::int64_t>() {
  return H5T_NATIVE_INT64;
}
template <>
hid_t native_type<std::int32_t>() {
  return H5T_NATIVE_INT32;
}
template <>
hid_t native_type<std::uint64_t>() {
  return H5T_NATIVE_UINT64;
}
template <>
hid_t native_type<std::uint32_t>() {
  return H5T_NATIVE_UINT32;
}
template <>
hid_t native_type<std::uint8_t>() {
  return H5T_NATIVE_UINT8;
}

namespace {
hsize_t element_count(const std::vector<hsize_t>& shape) {
  hsize_t count = 1;
  for (hsize_t d : shape) count *= d;
  return count;
}
}  // namespace

Handle compressed_rows_creation(const std::vector<hsize_t>& row_shape, size_t element_size) {
  // Deflate's window is 32 KiB, so larger chunks pack barely tighter (snapshot bytes: 2.96:1 at 32 KiB, 2.99:1 at
  // 1 MiB), while a streaming writer compresses its partial last chunk again at every flush. Level 4 packs as
  // tight as 9 on these data in 60 % of the time.
  constexpr hsize_t kChunkBytes = hsize_t{32} << 10;
  constexpr unsigned kDeflateLevel = 4;
  hsize_t row_bytes = element_size;
  for (hsize_t d : row_shape) row_bytes *= d;
  std::vector<hsize_t> chunk = {std::max<hsize_t>(1, kChunkBytes / std::max<hsize_t>(1, row_bytes))};
  chunk.insert(chunk.end(), row_shape.begin(), row_shape.end());
  Handle create(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  check(H5Pset_chunk(create.get(), static_cast<int>(chunk.size()), chunk.data()), "set chunk");
  // Shuffle groups the bytes of multi-byte values by significance; on one-byte values it does nothing.
  if (element_size > 1) check(H5Pset_shuffle(create.get()), "set shuffle");
  check(H5Pset_deflate(create.get(), kDeflateLevel), "set deflate");
  return create;
}

namespace {
template <class T>
void write_dataset_with(hid_t loc, std::string_view path, const std::vector<T>& data, const std::vector<hsize_t>& shape,
                        std::string_view units, hid_t create, bool extendable) {
  if (element_count(shape) != data.size())
    throw Error(fmt::format("dataset '{}': {} values do not fill the shape", path, data.size()));
  Handle space = make_dataspace(shape, extendable);
  Handle link_props(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(link_props.get(), 1);
  Handle dataset(
      H5Dcreate2(loc, to_string(path).c_str(), native_type<T>(), space.get(), link_props.get(), create, H5P_DEFAULT),
      H5Dclose);
  if (!dataset.valid()) throw Error(fmt::format("cannot create dataset '{}'", path));
  if (!data.empty())
    check(H5Dwrite(dataset.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()),
          fmt::format("write '{}'", path));
  write_attribute(dataset.get(), "units", units);
}
}  // namespace

template <class T>
void write_dataset(hid_t loc, std::string_view path, const std::vector<T>& data, const std::vector<hsize_t>& shape,
                   std::string_view units, hsize_t chunk_rows) {
  Handle props(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (chunk_rows > 0) {
    std::vector<hsize_t> chunk = shape;
    chunk[0] = chunk_rows;
    check(H5Pset_chunk(props.get(), static_cast<int>(chunk.size()), chunk.data()), "set chunk");
  }
  write_dataset_with(loc, path, data, shape, units, props.get(), chunk_rows > 0);
}

template <class T>
void write_compressed_rows(hid_t loc, std::string_view path, const std::vector<T>& data,
                           const std::vector<hsize_t>& shape, std::string_view units) {
  if (shape.empty()) throw Error(fmt::format("dataset '{}': a scalar has no rows", path));
  Handle props = compressed_rows_creation(std::vector<hsize_t>(shape.begin() + 1, shape.end()), sizeof(T));
  write_dataset_with(loc, path, data, shape, units, props.get(), true);
}

template <class T>
std::vector<T> read_dataset(hid_t loc, std::string_view path, std::vector<hsize_t>* shape) {
  const std::vector<hsize_t> dims = dataset_shape(loc, path);
  Handle dataset = open_dataset(loc, path);
  check_stored_size(dataset.get(), std::string(path));
  std::vector<T> data(element_count(dims));
  if (!data.empty() && H5Dread(dataset.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0)
    throw Error(fmt::format("cannot read dataset '{}'", path));
  if (shape != nullptr) *shape = dims;
  return data;
}

template <class T>
void append_rows(hid_t loc, std::string_view path, const std::vector<T>& data) {
  std::vector<hsize_t> dims = dataset_shape(loc, path);
  if (dims.empty()) throw Error(fmt::format("cannot append to scalar dataset '{}'", path));
  hsize_t row_size = 1;
  for (size_t i = 1; i < dims.size(); ++i) row_size *= dims[i];
  if (row_size == 0 || data.size() % row_size != 0)
    throw Error(fmt::format("append to '{}': {} values are not whole rows", path, data.size()));
  const hsize_t new_rows = data.size() / row_size;
  if (new_rows == 0) return;
  Handle dataset = open_dataset(loc, path);
  std::vector<hsize_t> new_dims = dims;
  new_dims[0] += new_rows;
  check(H5Dset_extent(dataset.get(), new_dims.data()), fmt::format("extend '{}'", path));
  Handle file_space(H5Dget_space(dataset.get()), H5Sclose);
  std::vector<hsize_t> start(dims.size(), 0);
  start[0] = dims[0];
  std::vector<hsize_t> count = dims;
  count[0] = new_rows;
  check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
        "select rows");
  Handle memory_space = make_dataspace(count, false);
  check(H5Dwrite(dataset.get(), native_type<T>(), memory_space.get(), file_space.get(), H5P_DEFAULT, data.data()),
        fmt::format("append '{}'", path));
}

#define ETI_H5_INSTANTIATE(T)                                                                                         \
  template void write_dataset<T>(hid_t, std::string_view, const std::vector<T>&, const std::vector<hsize_t>&,         \
                                 std::string_view, hsize_t);                                                          \
  template void write_compressed_rows<T>(hid_t, std::string_view, const std::vector<T>&, const std::vector<hsize_t>&, \
                                         std::string_view);                                                           \
  template std::vector<T> read_dataset<T>(hid_t, std::string_view, std::vector<hsize_t>*);                            \
  template void append_rows<T>(hid_t, std::string_view, const std::vector<T>&);
ETI_H5_INSTANTIATE(double)
ETI_H5_INSTANTIATE(float)
ETI_H5_INSTANTIATE(std::int64_t)
ETI_H5_INSTANTIATE(std::int32_t)
ETI_H5_INSTANTIATE(std::uint64_t)
ETI_H5_INSTANTIATE(std::uint32_t)
ETI_H5_INSTANTIATE(std::uint8_t)
#undef ETI_H5_INSTANTIATE

void write_string_dataset(hid_t loc, std::string_view path, std::string_view text) {
  write_string_list(loc, path, {std::string(text)});
  Handle dataset = open_dataset(loc, path);
  // A single text is stored as a one-element list; mark it so readers know.
  write_attribute(dataset.get(), "units", "1");
}

std::string read_string_dataset(hid_t loc, std::string_view path) {
  std::vector<std::string> values = read_string_list(loc, path);
  if (values.size() != 1) throw Error(fmt::format("dataset '{}' should hold one string", path));
  return values.front();
}

void write_string_list(hid_t loc, std::string_view path, const std::vector<std::string>& values) {
  Handle type = string_type();
  Handle space = make_dataspace({static_cast<hsize_t>(values.size())}, false);
  Handle link_props(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
  H5Pset_create_intermediate_group(link_props.get(), 1);
  Handle dataset(
      H5Dcreate2(loc, to_string(path).c_str(), type.get(), space.get(), link_props.get(), H5P_DEFAULT, H5P_DEFAULT),
      H5Dclose);
  if (!dataset.valid()) throw Error(fmt::format("cannot create dataset '{}'", path));
  std::vector<const char*> pointers;
  pointers.reserve(values.size());
  for (const std::string& value : values) pointers.push_back(value.c_str());
  if (!values.empty())
    check(H5Dwrite(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()),
          fmt::format("write '{}'", path));
  if (!has_attribute(dataset.get(), "units")) write_attribute(dataset.get(), "units", "1");
}

std::vector<std::string> read_string_list(hid_t loc, std::string_view path) {
  Handle dataset = open_dataset(loc, path);
  Handle file_type(H5Dget_type(dataset.get()), H5Tclose);
  if (H5Tget_class(file_type.get()) != H5T_STRING) throw Error(fmt::format("dataset '{}' is not text", path));
  const std::vector<hsize_t> dims = dataset_shape(loc, path);
  check_stored_size(dataset.get(), std::string(path));
  const size_t count = dims.empty() ? 1 : element_count(dims);
  std::vector<std::string> values;
  values.reserve(count);
  if (H5Tis_variable_str(file_type.get()) > 0) {
    Handle type = string_type();
    std::vector<char*> pointers(count, nullptr);
    if (count > 0 && H5Dread(dataset.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, pointers.data()) < 0)
      throw Error(fmt::format("cannot read dataset '{}'", path));
    for (char* p : pointers) values.emplace_back(p != nullptr ? p : "");
    Handle space(H5Dget_space(dataset.get()), H5Sclose);
    H5Dvlen_reclaim(type.get(), space.get(), H5P_DEFAULT, pointers.data());
  } else {
    const size_t width = H5Tget_size(file_type.get());
    std::vector<char> buffer(width * count);
    if (count > 0 && H5Dread(dataset.get(), file_type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()) < 0)
      throw Error(fmt::format("cannot read dataset '{}'", path));
    for (size_t i = 0; i < count; ++i) {
      const char* begin = buffer.data() + i * width;
      values.emplace_back(begin, strnlen(begin, width));
    }
  }
  return values;
}

bool has_attribute(hid_t object, std::string_view name) { return H5Aexists(object, to_string(name).c_str()) > 0; }

std::string attribute_dtype(hid_t object, std::string_view name) {
  Handle attribute(H5Aopen(object, to_string(name).c_str(), H5P_DEFAULT), H5Aclose);
  if (!attribute.valid()) throw Error(fmt::format("missing attribute '{}'", name));
  Handle type(H5Aget_type(attribute.get()), H5Tclose);
  return dtype_name(type.get());
}

namespace {
template <class T>
void write_scalar_attribute(hid_t object, std::string_view name, hid_t type, const T* value) {
  if (has_attribute(object, name)) H5Adelete(object, to_string(name).c_str());
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attribute(H5Acreate2(object, to_string(name).c_str(), type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attribute.valid()) throw Error(fmt::format("cannot create attribute '{}'", name));
  check(H5Awrite(attribute.get(), type, value), fmt::format("write attribute '{}'", name));
}

Handle open_attribute(hid_t object, std::string_view name) {
  Handle attribute(H5Aopen(object, to_string(name).c_str(), H5P_DEFAULT), H5Aclose);
  if (!attribute.valid()) throw Error(fmt::format("{}: missing attribute '{}'", object_name(object), name));
  return attribute;
}
}  // namespace

void write_attribute(hid_t object, std::string_view name, std::string_view value) {
  Handle type = string_type();
  const std::string text(value);
  const char* pointer = text.c_str();
  write_scalar_attribute(object, name, type.get(), &pointer);
}

void write_attribute(hid_t object, std::string_view name, const char* value) {
  write_attribute(object, name, std::string_view(value));
}

void write_attribute(hid_t object, std::string_view name, double value) {
  write_scalar_attribute(object, name, H5T_NATIVE_DOUBLE, &value);
}

void write_attribute(hid_t object, std::string_view name, std::int64_t value) {
  write_scalar_attribute(object, name, H5T_NATIVE_INT64, &value);
}

std::string read_string_attribute(hid_t object, std::string_view name) {
  Handle attribute = open_attribute(object, name);
  Handle file_type(H5Aget_type(attribute.get()), H5Tclose);
  if (H5Tget_class(file_type.get()) != H5T_STRING)
    throw Error(fmt::format("{}: attribute '{}' is not text", object_name(object), name));
  if (H5Tis_variable_str(file_type.get()) > 0) {
    Handle type = string_type();
    char* pointer = nullptr;
    check(H5Aread(attribute.get(), type.get(), &pointer), fmt::format("read attribute '{}'", name));
    std::string value = pointer != nullptr ? pointer : "";
    H5free_memory(pointer);
    return value;
  }
  const size_t width = H5Tget_size(file_type.get());
  std::vector<char> buffer(width + 1, '\0');
  check(H5Aread(attribute.get(), file_type.get(), buffer.data()), fmt::format("read attribute '{}'", name));
  return std::string(buffer.data(), strnlen(buffer.data(), width));
}

double read_double_attribute(hid_t object, std::string_view name) {
  Handle attribute = open_attribute(object, name);
  double value = 0;
  check(H5Aread(attribute.get(), H5T_NATIVE_DOUBLE, &value), fmt::format("read attribute '{}'", name));
  return value;
}

std::int64_t read_int_attribute(hid_t object, std::string_view name) {
  Handle attribute = open_attribute(object, name);
  std::int64_t value = 0;
  check(H5Aread(attribute.get(), H5T_NATIVE_INT64, &value), fmt::format("read attribute '{}'", name));
  return value;
}

void copy_attributes(hid_t source, hid_t target) {
  auto copy_one = [](hid_t location, const char* name, const H5A_info_t*, void* destination) -> herr_t {
    const hid_t target_object = *static_cast<hid_t*>(destination);
    Handle attribute(H5Aopen(location, name, H5P_DEFAULT), H5Aclose);
    Handle type(H5Aget_type(attribute.get()), H5Tclose);
    Handle space(H5Aget_space(attribute.get()), H5Sclose);
    if (H5Tget_class(type.get()) == H5T_STRING) {
      write_attribute(target_object, name, read_string_attribute(location, name));
      return 0;
    }
    Handle memory_type(H5Tget_native_type(type.get(), H5T_DIR_ASCEND), H5Tclose);
    const hssize_t points = std::max<hssize_t>(1, H5Sget_simple_extent_npoints(space.get()));
    std::vector<unsigned char> buffer(H5Tget_size(memory_type.get()) * static_cast<size_t>(points));
    if (H5Aread(attribute.get(), memory_type.get(), buffer.data()) < 0) return -1;
    Handle copy(H5Acreate2(target_object, name, memory_type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    return H5Awrite(copy.get(), memory_type.get(), buffer.data());
  };
  hsize_t index = 0;
  hid_t destination = target;
  if (H5Aiterate2(source, H5_INDEX_NAME, H5_ITER_INC, &index, copy_one, &destination) < 0)
    throw Error(fmt::format("cannot copy the attributes of '{}'", object_name(source)));
}

std::string object_name(hid_t object) {
  const ssize_t length = H5Iget_name(object, nullptr, 0);
  if (length <= 0) return "?";
  std::string name(static_cast<size_t>(length) + 1, '\0');
  H5Iget_name(object, name.data(), name.size());
  name.resize(static_cast<size_t>(length));
  return name;
}
}  // namespace eti::h5
