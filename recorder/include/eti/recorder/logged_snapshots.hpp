#pragma once
// The snapshots of a trial log (the /snapshots index and one snapshot's bytes read on demand), for starting a
// re-simulation at the nearest snapshot instead of the first frame.
#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace eti::recorder {
struct LoggedSnapshots {
  std::vector<std::int64_t> ticks;  // the frame whose end each snapshot holds, ascending
  std::vector<std::uint64_t> offsets_bytes, sizes_bytes;
  std::uint64_t blob_bytes = 0;  // bytes of snapshots/blob on disk (a snapshot past them was never flushed)
};

/// Reads the /snapshots index of an open trial log; empty when the log has none. Throws eti::Error when its columns
/// disagree in length.
LoggedSnapshots read_snapshot_index(hid_t root);
/// Whether snapshot `s`'s bytes lie inside the blob (one written after the last flush does not).
bool snapshot_flushed(const LoggedSnapshots& snapshots, std::size_t s);
/// The latest snapshot whose bytes are in the blob and whose tick is at most `frame`.
std::optional<std::size_t> latest_snapshot_at_or_before(const LoggedSnapshots& snapshots, std::int64_t frame);
/// Snapshot `s`'s bytes (a hyperslab of the blob: the rest is not read).
std::vector<std::uint8_t> read_snapshot_bytes(hid_t root, const LoggedSnapshots& snapshots, std::size_t s);
}  // namespace eti::recorder
