#include "spatial_hash.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

#include "parallel.hpp"

namespace eti::sim::detail {
Eigen::Vector3i SpatialHash::cell_of(const Eigen::Vector3d& point) const {
  // Clamped so that a wild (about to fail) position cannot overflow the integer conversion.
  constexpr double limit = 1e9;
  Eigen::Vector3i cell;
  for (int axis = 0; axis < 3; ++axis) {
    const double scaled = std::clamp(std::floor(point[axis] * inverse_cell_size_), -limit, limit);
    cell[axis] = std::isfinite(scaled) ? static_cast<int>(scaled) : 0;
  }
  return cell;
}

void SpatialHash::build(const std::vector<std::int32_t>& members, const std::vector<Eigen::Vector3d>& positions,
                        double cell_size_m, const Parallelism& threads) {
  inverse_cell_size_ = 1.0 / cell_size_m;
  const std::size_t bucket_count = std::bit_ceil(std::max<std::size_t>(2 * members.size(), 64));
  bucket_mask_ = static_cast<std::uint32_t>(bucket_count - 1);
  member_cells_.resize(members.size());
  member_buckets_.resize(members.size());
  parallel_for(static_cast<std::int64_t>(members.size()), threads, [&](std::int64_t k) {
    const auto index = static_cast<std::size_t>(k);
    member_cells_[index] = cell_of(positions[static_cast<std::size_t>(members[index])]);
    member_buckets_[index] = bucket_of(member_cells_[index]);
  });
  // Counting sort by bucket, stable in member order.
  bucket_starts_.assign(bucket_count + 1, 0);
  for (const std::uint32_t bucket : member_buckets_) ++bucket_starts_[bucket + 1];
  for (std::size_t b = 0; b < bucket_count; ++b) bucket_starts_[b + 1] += bucket_starts_[b];
  fill_.assign(bucket_starts_.begin(), bucket_starts_.end() - 1);
  entries_.resize(members.size());
  entry_cells_.resize(members.size());
  for (std::size_t k = 0; k < members.size(); ++k) {
    const auto slot = static_cast<std::size_t>(fill_[member_buckets_[k]]++);
    entries_[slot] = members[k];
    entry_cells_[slot] = member_cells_[k];
  }
}
}  // namespace eti::sim::detail
