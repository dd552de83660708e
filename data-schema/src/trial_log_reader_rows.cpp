// The trial-log reader's multi-column groups: sensors, instruments, haptic rows and snapshots.
#include <algorithm>

#include "eti/schema/trial_log_reader.hpp"
#include "trial_log_file.hpp"

namespace eti::schema {
using log_file::named;
using log_file::read_column;
using log_file::read_optional_rows;
using log_file::read_rows;

namespace {
std::vector<std::string> children(hid_t root, const std::string& group) {
  if (!h5::is_group(root, group)) return {};
  h5::Handle handle = h5::open_group(root, group);
  return h5::list_children(handle.get());
}

// A child name that stays inside its group (the caller builds a path from it).
void check_child_name(const std::string& group, const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..")
    throw Error(fmt::format("'{}' is no member name of {}", name, group));
}

std::vector<std::string> split_names(const std::string& names) {
  std::vector<std::string> out;
  for (std::size_t start = 0; start <= names.size() && !names.empty();) {
    const std::size_t comma = std::min(names.find(',', start), names.size());
    out.push_back(names.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}

SensorRows read_sensor(hid_t root, const std::string& id) {
  check_child_name("inputs", id);
  const std::string base = "inputs/" + id;
  if (!h5::is_group(root, base)) throw Error(fmt::format("no group {}", base));
  h5::Handle group = h5::open_group(root, base);
  for (const char* required : {"kind", "rate_hz"})
    if (!h5::has_attribute(group.get(), required)) throw Error(fmt::format("{} has no attribute '{}'", base, required));
  SensorRows sensor;
  sensor.id = id;
  sensor.kind = h5::read_string_attribute(group.get(), "kind");
  sensor.rate_hz = h5::read_double_attribute(group.get(), "rate_hz");
  sensor.device_time_s = read_column<double>(root, base + "/device_time_s");
  sensor.receive_time_s = read_column<double>(root, base + "/receive_time_s");
  sensor.sim_tick = read_column<std::int64_t>(root, base + "/sim_tick");
  sensor.position_m = read_rows<double>(root, base + "/position_m", 2, 3);
  sensor.orientation_wxyz = read_rows<double>(root, base + "/orientation_wxyz", 2, 4);
  sensor.activation.width = 0;
  if (auto activation = read_optional_rows<double>(root, base + "/activation", 2)) {
    sensor.activation = std::move(*activation);
    if (h5::has_attribute(group.get(), "activation_names"))
      sensor.activation_names = split_names(h5::read_string_attribute(group.get(), "activation_names"));
    sensor.activation_names.resize(sensor.activation.width, "activation");
  }
  if (auto matrix = read_optional_rows<double>(root, base + "/world_from_device", 2, 4)) {
    if (matrix->rows != 4) throw Error(fmt::format("{}/world_from_device is not 4x4", base));
    sensor.world_from_device = std::move(matrix->values);
  }
  return sensor;
}

InstrumentRows read_instrument(hid_t root, const std::string& name) {
  check_child_name("frames/instruments", name);
  const std::string base = "frames/instruments/" + name;
  if (!h5::is_group(root, base)) throw Error(fmt::format("no group {}", base));
  InstrumentRows instrument;
  instrument.name = name;
  instrument.kinematic_position_m = read_rows<double>(root, base + "/kinematic_position_m", 2, 3);
  instrument.kinematic_orientation_wxyz = read_rows<double>(root, base + "/kinematic_orientation_wxyz", 2, 4);
  instrument.proxy_position_m = read_optional_rows<double>(root, base + "/proxy_position_m", 2, 3);
  instrument.proxy_orientation_wxyz = read_optional_rows<double>(root, base + "/proxy_orientation_wxyz", 2, 4);
  return instrument;
}

SnapshotIndex read_snapshot_index(hid_t root) {
  SnapshotIndex index;
  if (!h5::is_group(root, "snapshots")) return index;
  h5::Handle group = h5::open_group(root, "snapshots");
  if (h5::has_attribute(group.get(), "format")) index.format = h5::read_string_attribute(group.get(), "format");
  index.ticks = read_column<std::int64_t>(root, "snapshots/tick");
  index.offsets_bytes = read_column<std::uint64_t>(root, "snapshots/offset_bytes");
  index.sizes_bytes = read_column<std::uint64_t>(root, "snapshots/size_bytes");
  index.state_hashes = read_column<std::uint64_t>(root, "snapshots/state_hash");
  const std::size_t count = index.ticks.size();
  if (index.offsets_bytes.size() != count || index.sizes_bytes.size() != count || index.state_hashes.size() != count)
    throw Error("snapshots/tick, offset_bytes, size_bytes and state_hash differ in length");
  for (std::size_t s = 1; s < count; ++s)
    if (index.ticks[s] < index.ticks[s - 1]) throw Error(fmt::format("snapshots/tick decreases at snapshot {}", s));
  if (!h5::is_dataset(root, "snapshots/blob")) throw Error("no dataset snapshots/blob");
  const std::vector<hsize_t> shape = h5::dataset_shape(root, "snapshots/blob");
  if (shape.size() != 1) throw Error(fmt::format("snapshots/blob has {} dimensions, not 1", shape.size()));
  index.blob_bytes = shape[0];
  return index;
}

std::vector<std::uint8_t> read_blob_slice(hid_t root, std::uint64_t offset, std::uint64_t size) {
  std::vector<std::uint8_t> bytes(size);
  if (size == 0) return bytes;
  h5::Handle dataset = h5::open_dataset(root, "snapshots/blob");
  h5::Handle file_space(H5Dget_space(dataset.get()), H5Sclose);
  if (!file_space.valid()) throw Error("snapshots/blob has no dataspace");
  const hsize_t start[1] = {offset}, count[1] = {size};
  if (H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0)
    throw Error("cannot select a snapshot's bytes in snapshots/blob");
  h5::Handle memory_space(H5Screate_simple(1, count, nullptr), H5Sclose);
  if (H5Dread(dataset.get(), H5T_NATIVE_UINT8, memory_space.get(), file_space.get(), H5P_DEFAULT, bytes.data()) < 0)
    throw Error("cannot read a snapshot's bytes from snapshots/blob");
  return bytes;
}
}  // namespace

bool snapshot_flushed(const SnapshotIndex& index, std::size_t s) {
  if (s >= index.ticks.size()) return false;
  const std::uint64_t offset = index.offsets_bytes[s], size = index.sizes_bytes[s];
  return offset <= index.blob_bytes && size <= index.blob_bytes - offset;
}

std::optional<std::size_t> latest_snapshot_at_or_before(const SnapshotIndex& index, std::int64_t frame) {
  std::optional<std::size_t> latest;
  for (std::size_t s = 0; s < index.ticks.size() && index.ticks[s] <= frame; ++s) {
    if (!snapshot_flushed(index, s)) break;
    latest = s;
  }
  return latest;
}

std::vector<std::string> TrialLogReader::sensor_ids() const {
  return named(path(), [&] { return children(file_->root(), "inputs"); });
}

SensorRows TrialLogReader::sensor(const std::string& id) const {
  return named(path(), [&] { return read_sensor(file_->root(), id); });
}

std::vector<std::string> TrialLogReader::instrument_names() const {
  return named(path(), [&] { return children(file_->root(), "frames/instruments"); });
}

InstrumentRows TrialLogReader::instrument(const std::string& name) const {
  return named(path(), [&] { return read_instrument(file_->root(), name); });
}

std::optional<HapticRows> TrialLogReader::haptic() const {
  return named(path(), [&]() -> std::optional<HapticRows> {
    const hid_t root = file_->root();
    if (!h5::is_group(root, "haptic")) return std::nullopt;
    HapticRows haptic;
    haptic.time_s = read_column<double>(root, "haptic/time_s");
    haptic.force_N = read_rows<double>(root, "haptic/force_N", 2, 3);
    haptic.force_rigid_N = read_optional_rows<double>(root, "haptic/force_rigid_N", 2, 3);
    haptic.force_soft_N = read_optional_rows<double>(root, "haptic/force_soft_N", 2, 3);
    return haptic;
  });
}

SnapshotIndex TrialLogReader::snapshot_index() const {
  return named(path(), [&] { return read_snapshot_index(file_->root()); });
}

std::vector<std::uint8_t> TrialLogReader::snapshot_bytes(const SnapshotIndex& index, std::size_t s) const {
  return named(path(), [&] {
    if (s >= index.ticks.size()) throw Error(fmt::format("no snapshot {} (the log has {})", s, index.ticks.size()));
    if (!snapshot_flushed(index, s)) throw Error(fmt::format("snapshot {} lies outside snapshots/blob", s));
    return read_blob_slice(file_->root(), index.offsets_bytes[s], index.sizes_bytes[s]);
  });
}
}  // namespace eti::schema
