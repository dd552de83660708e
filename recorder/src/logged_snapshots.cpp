#include "eti/recorder/logged_snapshots.hpp"

#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"

namespace eti::recorder {
LoggedSnapshots read_snapshot_index(hid_t root) {
  LoggedSnapshots snapshots;
  if (!h5::is_group(root, "snapshots")) return snapshots;
  snapshots.ticks = h5::read_dataset<std::int64_t>(root, "snapshots/tick");
  snapshots.offsets_bytes = h5::read_dataset<std::uint64_t>(root, "snapshots/offset_bytes");
  snapshots.sizes_bytes = h5::read_dataset<std::uint64_t>(root, "snapshots/size_bytes");
  if (snapshots.offsets_bytes.size() != snapshots.ticks.size() ||
      snapshots.sizes_bytes.size() != snapshots.ticks.size())
    throw Error("snapshots/tick, offset_bytes and size_bytes differ in length");
  const std::vector<hsize_t> shape = h5::dataset_shape(root, "snapshots/blob");
  snapshots.blob_bytes = shape.empty() ? 0 : shape.front();
  return snapshots;
}

bool snapshot_flushed(const LoggedSnapshots& snapshots, std::size_t s) {
  const std::uint64_t offset = snapshots.offsets_bytes.at(s), size = snapshots.sizes_bytes.at(s);
  return offset <= snapshots.blob_bytes && size <= snapshots.blob_bytes - offset;
}

std::optional<std::size_t> latest_snapshot_at_or_before(const LoggedSnapshots& snapshots, std::int64_t frame) {
  std::optional<std::size_t> latest;
  for (std::size_t s = 0; s < snapshots.ticks.size() && snapshots.ticks[s] <= frame; ++s) {
    if (!snapshot_flushed(snapshots, s)) break;
    latest = s;
  }
  return latest;
}

std::vector<std::uint8_t> read_snapshot_bytes(hid_t root, const LoggedSnapshots& snapshots, std::size_t s) {
  if (!snapshot_flushed(snapshots, s)) throw Error(fmt::format("snapshot {} lies outside snapshots/blob", s));
  const std::uint64_t offset = snapshots.offsets_bytes[s], size = snapshots.sizes_bytes[s];
  std::vector<std::uint8_t> bytes(size);
  if (size == 0) return bytes;
  h5::Handle dataset = h5::open_dataset(root, "snapshots/blob");
  h5::Handle file_space(H5Dget_space(dataset.get()), H5Sclose);
  if (!file_space.valid()) throw Error(fmt::format("snapshot {}: snapshots/blob has no dataspace", s));
  const hsize_t start[1] = {offset}, count[1] = {size};
  if (H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) < 0)
    throw Error(fmt::format("snapshot {}: cannot select its bytes in snapshots/blob", s));
  h5::Handle memory_space(H5Screate_simple(1, count, nullptr), H5Sclose);
  if (H5Dread(dataset.get(), H5T_NATIVE_UINT8, memory_space.get(), file_space.get(), H5P_DEFAULT, bytes.data()) < 0)
    throw Error(fmt::format("snapshot {}: cannot read its bytes from snapshots/blob", s));
  return bytes;
}
}  // namespace eti::recorder
