#pragma once
// What the trial-log reader's parts share (data-schema/src only): the open file and bounded, validated reads.
#include <fmt/format.h>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::schema {
struct TrialLogReader::File {
  std::filesystem::path path;
  h5::Handle handle;
  hid_t root() const { return handle.get(); }
};

namespace log_file {
/// Runs `read`, giving any eti::Error it throws the one form "PATH: problem".
template <class F>
auto named(const std::filesystem::path& path, F&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const Error& e) {
    const std::string prefix = path.string() + ": ";
    if (std::string_view(e.what()).starts_with(prefix)) throw;
    throw Error(prefix + e.what());
  }
}

/// `path` read as T with `rank` dimensions; `width` > 0 fixes the second dimension. The stored size is checked
/// against the file before anything is allocated (h5::read_dataset).
template <class T>
Rows<T> read_rows(hid_t root, const std::string& path, int rank, std::uint64_t width = 0) {
  if (!h5::is_dataset(root, path)) throw Error(fmt::format("no dataset {}", path));
  std::vector<hsize_t> shape;
  Rows<T> rows;
  rows.values = h5::read_dataset<T>(root, path, &shape);
  if (static_cast<int>(shape.size()) != rank)
    throw Error(fmt::format("{} has {} dimensions, not {}", path, shape.size(), rank));
  rows.rows = shape[0];
  rows.width = rank == 2 ? shape[1] : 1;
  if (width > 0 && rows.width != width)
    throw Error(fmt::format("{} has rows of {} values, not {}", path, rows.width, width));
  return rows;
}

/// A one-dimensional dataset.
template <class T>
std::vector<T> read_column(hid_t root, const std::string& path) {
  return read_rows<T>(root, path, 1).values;
}

template <class T>
std::optional<Rows<T>> read_optional_rows(hid_t root, const std::string& path, int rank, std::uint64_t width = 0) {
  if (!h5::exists(root, path)) return std::nullopt;
  return read_rows<T>(root, path, rank, width);
}
}  // namespace log_file
}  // namespace eti::schema
