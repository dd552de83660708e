#include <cmath>

#include "scene_parts.hpp"

namespace eti::airway::detail {
PointGrid::PointGrid(const std::vector<Eigen::Vector3d>& points, double cell_m) : cell_m_(cell_m) {
  for (const Eigen::Vector3d& p : points) cells_[key(cell_of(p))].push_back(p);
}

Eigen::Vector3i PointGrid::cell_of(const Eigen::Vector3d& p) const { return (p / cell_m_).array().floor().cast<int>(); }

std::int64_t PointGrid::key(const Eigen::Vector3i& c) const {
  // Cells of a scene a few decimetres across at millimetre cells fit easily in 20 bits per axis.
  return ((static_cast<std::int64_t>(c.x()) + (1 << 20)) << 42) ^
         ((static_cast<std::int64_t>(c.y()) + (1 << 20)) << 21) ^ (static_cast<std::int64_t>(c.z()) + (1 << 20));
}

bool PointGrid::any_within(const Eigen::Vector3d& p, double radius_m) const {
  const int reach = static_cast<int>(std::ceil(radius_m / cell_m_));
  const Eigen::Vector3i centre = cell_of(p);
  for (int dz = -reach; dz <= reach; ++dz)
    for (int dy = -reach; dy <= reach; ++dy)
      for (int dx = -reach; dx <= reach; ++dx) {
        const auto found = cells_.find(key(centre + Eigen::Vector3i(dx, dy, dz)));
        if (found == cells_.end()) continue;
        for (const Eigen::Vector3d& q : found->second)
          if ((q - p).squaredNorm() <= radius_m * radius_m) return true;
      }
  return false;
}
}  // namespace eti::airway::detail
