#pragma once
// Internal: a dense uniform grid over a point set (counting sort into cells) for fixed-radius neighbour queries.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "eti/geometry/aabb.hpp"

namespace eti::geometry::detail {
class PointGrid {
 public:
  /// Cells are at least `radius` wide (wider when the box would need more than ~16 million cells), so a query of
  /// that radius only looks at the 27 cells around the query point.
  PointGrid(std::span<const Eigen::Vector3d> points, double radius) : points_(points) {
    for (const Eigen::Vector3d& p : points) bounds_.expand(p);
    const Eigen::Vector3d extent = bounds_.extent();
    cell_ = radius;
    const double volume_per_cell = (extent.array() + radius).prod() / 16.0e6;
    cell_ = std::max(cell_, std::cbrt(volume_per_cell));
    for (int axis = 0; axis < 3; ++axis) dims_[axis] = static_cast<int>(std::floor(extent[axis] / cell_)) + 1;
    const std::size_t cell_count = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
    starts_.assign(cell_count + 1, 0);
    std::vector<std::size_t> cell_of(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      cell_of[i] = cell_index(coordinates(points[i]));
      ++starts_[cell_of[i] + 1];
    }
    for (std::size_t c = 0; c < cell_count; ++c) starts_[c + 1] += starts_[c];
    entries_.resize(points.size());
    std::vector<std::uint32_t> fill(starts_.begin(), starts_.end() - 1);
    for (std::size_t i = 0; i < points.size(); ++i) entries_[fill[cell_of[i]]++] = static_cast<std::int32_t>(i);
  }

  /// Calls visit(index, squared_distance) for every point within `radius` (<= the construction radius) of `center`,
  /// in ascending cell order and ascending index within a cell.
  template <class Visit>
  void for_each_within(const Eigen::Vector3d& center, double radius, Visit&& visit) const {
    const double radius_squared = radius * radius;
    const Eigen::Vector3i low = coordinates(center - Eigen::Vector3d::Constant(radius));
    const Eigen::Vector3i high = coordinates(center + Eigen::Vector3d::Constant(radius));
    for (int z = low.z(); z <= high.z(); ++z)
      for (int y = low.y(); y <= high.y(); ++y)
        for (int x = low.x(); x <= high.x(); ++x) {
          const std::size_t cell = cell_index({x, y, z});
          for (std::uint32_t e = starts_[cell]; e < starts_[cell + 1]; ++e) {
            const std::int32_t index = entries_[e];
            const double squared = (points_[static_cast<std::size_t>(index)] - center).squaredNorm();
            if (squared <= radius_squared) visit(index, squared);
          }
        }
  }

 private:
  Eigen::Vector3i coordinates(const Eigen::Vector3d& p) const {
    Eigen::Vector3i c;
    for (int axis = 0; axis < 3; ++axis)
      c[axis] = std::clamp(static_cast<int>(std::floor((p[axis] - bounds_.min[axis]) / cell_)), 0, dims_[axis] - 1);
    return c;
  }
  std::size_t cell_index(const Eigen::Vector3i& c) const {
    return static_cast<std::size_t>(c.x()) +
           static_cast<std::size_t>(dims_[0]) *
               (static_cast<std::size_t>(c.y()) + static_cast<std::size_t>(dims_[1]) * static_cast<std::size_t>(c.z()));
  }

  std::span<const Eigen::Vector3d> points_;
  Aabb bounds_;
  double cell_ = 1.0;
  int dims_[3] = {1, 1, 1};
  std::vector<std::uint32_t> starts_;
  std::vector<std::int32_t> entries_;
};
}  // namespace eti::geometry::detail
