#pragma once
// Uniform-grid spatial hash over a subset of particles, rebuilt each substep, and neighbour lists built from it.
// Bucket contents are ordered by particle index and every query scans cells in a fixed order, so neighbour lists
// are the same for any thread count.
#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <vector>

#include "parallel.hpp"

namespace eti::sim::detail {
class SpatialHash {
 public:
  /// Indexes `members` (ascending particle indices) at `positions` with cubic cells of `cell_size_m`.
  void build(const std::vector<std::int32_t>& members, const std::vector<Eigen::Vector3d>& positions,
             double cell_size_m, const Parallelism& threads);

  /// Calls visit(j, position_j) for every member j of the 27 cells around `point`'s cell that can hold a member
  /// closer than `reach_m` (at most one cell size; each member once, in a fixed order) until visit returns false;
  /// returns false when stopped that way. A cell whose box lies farther than the reach from the point is skipped: it
  /// holds no member the caller would accept, so the visited members that pass a distance test are the same as over
  /// all 27 cells, in the same order (about a quarter fewer candidates when the reach is the cell size). With a dense
  /// grid (the usual case: members within a box of at most 8 cells per member) the cells are at most 9 contiguous
  /// runs of the cell-sorted members, whose positions are stored beside them.
  template <class Visit>
  bool for_each_within(const Eigen::Vector3d& point, double reach_m, Visit&& visit) const {
    return for_each_within(point, cell_of(point), reach_m, visit);
  }

  /// The same with `centre` = cell_of(point) already computed (by any hash with the same cell size).
  template <class Visit>
  bool for_each_within(const Eigen::Vector3d& point, const Eigen::Vector3i& centre, double reach_m,
                       Visit&& visit) const {
    return scan<true>(point, centre, reach_m, visit);
  }

  /// Every member of the 27 cells around `centre`, without the culling: for sparse hashes (a few members per cell,
  /// as the particle-contact classes) the culling costs more than it saves (a recorded term-coarse trial's PBD
  /// step 7.62 ms/frame without it, 7.88 with; the fluid's dam break 17.0 ms/step with it, 17.4 without).
  template <class Visit>
  bool for_each_near_cell(const Eigen::Vector3i& centre, Visit&& visit) const {
    return scan<false>(Eigen::Vector3d::Zero(), centre, 0.0, visit);
  }

  Eigen::Vector3i cell_of(const Eigen::Vector3d& point) const { return cell_at(point, inverse_cell_size_); }
  /// The cell of `point` in a grid of cells 1 / inverse_cell_size wide.
  static Eigen::Vector3i cell_at(const Eigen::Vector3d& point, double inverse_cell_size);

 private:
  template <bool Cull, class Visit>
  bool scan(const Eigen::Vector3d& point, const Eigen::Vector3i& centre, double reach_m, Visit&& visit) const {
    // In cell units: the point's distance to the lower and upper neighbour cells along each axis. The slack (1e-7
    // of a cell) covers the rounding of floor(x / cell) so that no cell holding an acceptable member is skipped.
    double reach_sq = 0.0;
    Eigen::Vector3d below = Eigen::Vector3d::Zero();  // squared distance to the cell before, along each axis
    Eigen::Vector3d above = Eigen::Vector3d::Zero();  // and to the cell after
    if constexpr (Cull) {
      const double reach_cells = reach_m * inverse_cell_size_ * (1.0 + 1e-7) + 1e-7;
      reach_sq = reach_cells * reach_cells;
      for (int axis = 0; axis < 3; ++axis) {
        const double offset = std::clamp(point[axis] * inverse_cell_size_ - centre[axis], 0.0, 1.0);
        below[axis] = offset * offset;
        above[axis] = (1.0 - offset) * (1.0 - offset);
      }
    }
    auto axis_distance_sq = [&](int axis, int step) { return step < 0 ? below[axis] : step > 0 ? above[axis] : 0.0; };
    // No member lies beyond the members' cell box: a point more than a cell outside it has nothing near (the rows
    // of a big body against a small one's hash, e.g. the tissue against the tube's, mostly end here).
    if ((centre.array() < cell_low_.array() - 1).any() || (centre.array() > cell_high_.array() + 1).any()) return true;
    if (dense_) {
      const Eigen::Vector3i local = centre - grid_min_;
      for (int dz = -1; dz <= 1; ++dz) {
        const int z = local.z() + dz;
        if (z < 0 || z >= grid_size_.z()) continue;
        const double z_sq = axis_distance_sq(2, dz);
        if (Cull && z_sq > reach_sq) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          const int y = local.y() + dy;
          if (y < 0 || y >= grid_size_.y()) continue;
          const double yz_sq = z_sq + axis_distance_sq(1, dy);
          if (Cull && yz_sq > reach_sq) continue;
          const int x0 = std::max(local.x() - (!Cull || yz_sq + below.x() <= reach_sq ? 1 : 0), 0);
          const int x1 = std::min(local.x() + (!Cull || yz_sq + above.x() <= reach_sq ? 1 : 0), grid_size_.x() - 1);
          if (x0 > x1) continue;
          const std::size_t row = (static_cast<std::size_t>(z) * grid_size_.y() + y) * grid_size_.x();
          const std::int32_t end = cell_starts_[row + static_cast<std::size_t>(x1) + 1];
          for (std::int32_t k = cell_starts_[row + static_cast<std::size_t>(x0)]; k < end; ++k)
            if (!visit(entries_[static_cast<std::size_t>(k)], entry_positions_[static_cast<std::size_t>(k)]))
              return false;
        }
      }
      return true;
    }
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (Cull && axis_distance_sq(0, dx) + axis_distance_sq(1, dy) + axis_distance_sq(2, dz) > reach_sq) continue;
          const Eigen::Vector3i cell = centre + Eigen::Vector3i(dx, dy, dz);
          if ((cell.array() < cell_low_.array()).any() || (cell.array() > cell_high_.array()).any()) continue;
          const std::uint32_t bucket = bucket_of(cell);
          for (std::int32_t k = bucket_starts_[bucket]; k < bucket_starts_[bucket + 1]; ++k)
            if (entry_cells_[static_cast<std::size_t>(k)] == cell &&
                !visit(entries_[static_cast<std::size_t>(k)], entry_positions_[static_cast<std::size_t>(k)]))
              return false;
        }
    return true;
  }

  std::uint32_t bucket_of(const Eigen::Vector3i& cell) const {
    const auto x = static_cast<std::uint32_t>(cell.x()) * 73856093u;
    const auto y = static_cast<std::uint32_t>(cell.y()) * 19349663u;
    const auto z = static_cast<std::uint32_t>(cell.z()) * 83492791u;
    return (x ^ y ^ z) & bucket_mask_;
  }

  double inverse_cell_size_ = 1.0;
  bool dense_ = false;
  // The members' cells lie in [cell_low_, cell_high_] (empty: low above high).
  Eigen::Vector3i cell_low_ = Eigen::Vector3i::Constant(1);
  Eigen::Vector3i cell_high_ = Eigen::Vector3i::Constant(0);
  Eigen::Vector3i grid_min_ = Eigen::Vector3i::Zero();
  Eigen::Vector3i grid_size_ = Eigen::Vector3i::Zero();
  std::vector<std::int32_t> cell_starts_;  // dense grid: members of cell c are entries [starts[c], starts[c+1])
  std::vector<Eigen::Vector3d> entry_positions_;
  std::uint32_t bucket_mask_ = 0;
  std::vector<std::int32_t> bucket_starts_;
  std::vector<std::int32_t> entries_;
  std::vector<Eigen::Vector3i> entry_cells_;
  std::vector<Eigen::Vector3i> member_cells_;
  std::vector<std::uint32_t> member_buckets_;
  std::vector<std::int32_t> fill_;
};

/// Compressed neighbour rows: row r is indices[offsets[r] .. offsets[r+1]).
struct NeighbourLists {
  std::vector<std::int32_t> offsets;
  std::vector<std::int32_t> indices;
  std::vector<std::vector<std::int32_t>> chunk_buffers;  // per chunk of rows, concatenated in row order
  std::vector<std::int32_t> chunk_totals;
  std::vector<std::int64_t> chunk_capped;
  std::int64_t capped_rows = 0;  // rows of the last build that hit the cap
};

/// One row being filled, with its cap: keep(j) adds j and returns false once the row is full; examine() counts a
/// candidate and returns false once 8 x max_kept have been looked at. Either way the row is marked capped. The row
/// writes into `slots` (room for max_kept entries) without a branch on the candidate: keep_if(j, near) stores j and
/// counts it only when `near` (a mispredicted branch per candidate was most of the neighbour search's time).
struct RowFill {
  std::int32_t* slots = nullptr;
  std::size_t max_kept = 0;
  std::size_t kept = 0;
  std::size_t examined = 0;
  bool capped = false;
  bool examine() {
    if (++examined <= 8 * max_kept) return true;
    capped = true;
    return false;
  }
  bool keep_if(std::int32_t j, bool near) {
    slots[kept] = j;
    kept += near ? 1 : 0;
    if (kept < max_kept) return true;
    capped = true;
    return false;
  }
  bool keep(std::int32_t j) { return keep_if(j, true); }
};

/// The general form: row r holds the j that query(rows[r], RowFill&) keeps, in that order, at most `max_kept`.
/// Each thread fills a contiguous range of rows into its own buffer; buffers are joined in thread order, which gives
/// the serial result for any thread count.
template <class Query>
void build_neighbour_rows(const std::vector<std::int32_t>& rows, const Parallelism& threads, std::size_t max_kept,
                          NeighbourLists& lists, Query&& query);

/// Fills `lists` with one row per entry of `rows` (particle indices): the members j != rows[r] closer than `reach_m`,
/// at most `max_kept` per row.
void build_neighbour_lists(const SpatialHash& hash, const std::vector<std::int32_t>& rows,
                           const std::vector<Eigen::Vector3d>& positions, double reach_m, const Parallelism& threads,
                           std::size_t max_kept, NeighbourLists& lists);
}  // namespace eti::sim::detail

#include "spatial_hash_impl.hpp"
