#include "spatial_hash.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

#include "parallel.hpp"

namespace eti::sim::detail {
Eigen::Vector3i SpatialHash::cell_at(const Eigen::Vector3d& point, double inverse_cell_size) {
  // Clamped so that a wild (about to fail) position cannot overflow the integer conversion.
  constexpr double limit = 1e9;
  Eigen::Vector3i cell;
  for (int axis = 0; axis < 3; ++axis) {
    const double scaled = std::clamp(std::floor(point[axis] * inverse_cell_size), -limit, limit);
    cell[axis] = std::isfinite(scaled) ? static_cast<int>(scaled) : 0;
  }
  return cell;
}

void SpatialHash::build(const std::vector<std::int32_t>& members, const std::vector<Eigen::Vector3d>& positions,
                        double cell_size_m, const Parallelism& threads) {
  inverse_cell_size_ = 1.0 / cell_size_m;
  member_cells_.resize(members.size());
  parallel_for(static_cast<std::int64_t>(members.size()), threads, [&](std::int64_t k) {
    member_cells_[static_cast<std::size_t>(k)] = cell_of(positions[static_cast<std::size_t>(members[k])]);
  });
  // A dense grid over the members' box when it is small enough (counting sort by cell, stable in member order).
  cell_low_ = Eigen::Vector3i::Constant(1);
  cell_high_ = Eigen::Vector3i::Constant(0);
  if (!members.empty()) {
    Eigen::Vector3i low = member_cells_.front();
    Eigen::Vector3i high = low;
    for (const Eigen::Vector3i& cell : member_cells_) {
      low = low.cwiseMin(cell);
      high = high.cwiseMax(cell);
    }
    cell_low_ = low;
    cell_high_ = high;
    // (in double: a wild particle's cell can be 1e9 away)
    const double cells = (static_cast<double>(high.x()) - low.x() + 1.0) *
                         (static_cast<double>(high.y()) - low.y() + 1.0) *
                         (static_cast<double>(high.z()) - low.z() + 1.0);
    dense_ = cells <= std::max(8.0 * static_cast<double>(members.size()), 4096.0);
    if (dense_) {
      const Eigen::Vector3i size = high - low + Eigen::Vector3i::Ones();
      grid_min_ = low;
      grid_size_ = size;
      const auto cell_count = static_cast<std::size_t>(cells);
      cell_starts_.assign(cell_count + 1, 0);
      member_buckets_.resize(members.size());
      for (std::size_t k = 0; k < members.size(); ++k) {
        const Eigen::Vector3i local = member_cells_[k] - low;
        member_buckets_[k] = static_cast<std::uint32_t>(
            (static_cast<std::size_t>(local.z()) * size.y() + static_cast<std::size_t>(local.y())) * size.x() +
            static_cast<std::size_t>(local.x()));
        ++cell_starts_[member_buckets_[k] + 1];
      }
      for (std::size_t c = 0; c < cell_count; ++c) cell_starts_[c + 1] += cell_starts_[c];
      fill_.assign(cell_starts_.begin(), cell_starts_.end() - 1);
      entries_.resize(members.size());
      entry_positions_.resize(members.size());
      for (std::size_t k = 0; k < members.size(); ++k) {
        const auto slot = static_cast<std::size_t>(fill_[member_buckets_[k]]++);
        entries_[slot] = members[k];
        entry_positions_[slot] = positions[static_cast<std::size_t>(members[k])];
      }
      return;
    }
  }
  dense_ = false;
  const std::size_t bucket_count = std::bit_ceil(std::max<std::size_t>(2 * members.size(), 64));
  bucket_mask_ = static_cast<std::uint32_t>(bucket_count - 1);
  member_buckets_.resize(members.size());
  for (std::size_t k = 0; k < members.size(); ++k) member_buckets_[k] = bucket_of(member_cells_[k]);
  // Counting sort by bucket, stable in member order.
  bucket_starts_.assign(bucket_count + 1, 0);
  for (const std::uint32_t bucket : member_buckets_) ++bucket_starts_[bucket + 1];
  for (std::size_t b = 0; b < bucket_count; ++b) bucket_starts_[b + 1] += bucket_starts_[b];
  fill_.assign(bucket_starts_.begin(), bucket_starts_.end() - 1);
  entries_.resize(members.size());
  entry_cells_.resize(members.size());
  entry_positions_.resize(members.size());
  for (std::size_t k = 0; k < members.size(); ++k) {
    const auto slot = static_cast<std::size_t>(fill_[member_buckets_[k]]++);
    entries_[slot] = members[k];
    entry_cells_[slot] = member_cells_[k];
    entry_positions_[slot] = positions[static_cast<std::size_t>(members[k])];
  }
}

void build_neighbour_lists(const SpatialHash& hash, const std::vector<std::int32_t>& rows,
                           const std::vector<Eigen::Vector3d>& positions, double reach_m, const Parallelism& threads,
                           std::size_t max_kept, NeighbourLists& lists) {
  const double reach_sq = reach_m * reach_m;
  build_neighbour_rows(rows, threads, max_kept, lists, [&](std::int32_t i, RowFill& row) {
    const Eigen::Vector3d& x_i = positions[static_cast<std::size_t>(i)];
    hash.for_each_within(x_i, reach_m, [&](std::int32_t j, const Eigen::Vector3d& x_j) {
      if (!row.examine()) return false;
      return row.keep_if(j, (j != i) & ((x_i - x_j).squaredNorm() < reach_sq));
    });
  });
}
}  // namespace eti::sim::detail
