// Signed distance grid: trilinear sampling with its exact gradient, and construction from a closed mesh.
#include "eti/geometry/sdf_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <thread>

#include "eti/common/error.hpp"
#include "eti/geometry/triangle_mesh.hpp"

namespace eti::geometry {
SignedDistanceGrid::SignedDistanceGrid(const Eigen::Vector3d& origin_m, double spacing_m,
                                       const Eigen::Vector3i& node_counts, std::vector<double> values_m)
    : origin_m_(origin_m), spacing_m_(spacing_m), node_counts_(node_counts), values_m_(std::move(values_m)) {
  if (!origin_m_.allFinite()) throw Error("sdf grid: origin is not finite");
  if (!(spacing_m_ > 0.0) || !std::isfinite(spacing_m_))
    throw Error("sdf grid: spacing must be positive and finite, got " + std::to_string(spacing_m_));
  if ((node_counts_.array() < 2).any())
    throw Error("sdf grid: every node count must be >= 2, got " + std::to_string(node_counts_.x()) + " x " +
                std::to_string(node_counts_.y()) + " x " + std::to_string(node_counts_.z()));
  const std::size_t expected = static_cast<std::size_t>(node_counts_.x()) * static_cast<std::size_t>(node_counts_.y()) *
                               static_cast<std::size_t>(node_counts_.z());
  if (values_m_.size() != expected)
    throw Error("sdf grid: " + std::to_string(values_m_.size()) + " values for " + std::to_string(expected) + " nodes");
  for (std::size_t i = 0; i < values_m_.size(); ++i)
    if (!std::isfinite(values_m_[i])) throw Error("sdf grid: value " + std::to_string(i) + " is not finite");
  bounds_.min = origin_m_;
  bounds_.max = origin_m_ + spacing_m_ * (node_counts_ - Eigen::Vector3i::Ones()).cast<double>();
  const Eigen::Vector3i cells = node_counts_ - Eigen::Vector3i::Ones();
  cell_minima_m_.resize(static_cast<std::size_t>(cells.x()) * static_cast<std::size_t>(cells.y()) *
                        static_cast<std::size_t>(cells.z()));
  std::size_t cell = 0;
  for (int k = 0; k < cells.z(); ++k)
    for (int j = 0; j < cells.y(); ++j)
      for (int i = 0; i < cells.x(); ++i) {
        double least = std::numeric_limits<double>::infinity();
        for (int corner = 0; corner < 8; ++corner)
          least = std::min(least, node_value(i + (corner & 1), j + ((corner >> 1) & 1), k + ((corner >> 2) & 1)));
        // The interpolation's rounding can land a few ulps below its least corner: allow far more than that.
        least -= 1e-12 + 1e-9 * std::abs(least);
        const auto rounded = static_cast<float>(least);
        cell_minima_m_[cell++] = static_cast<double>(rounded) > least
                                     ? std::nextafter(rounded, -std::numeric_limits<float>::infinity())
                                     : rounded;
      }
}

void SignedDistanceGrid::locate(const Eigen::Vector3d& inside_point, int base[3], double fraction[3]) const {
  const Eigen::Vector3d cell = (inside_point - origin_m_) / spacing_m_;
  for (int axis = 0; axis < 3; ++axis) {
    const int last_cell = node_counts_[axis] - 2;
    base[axis] = std::clamp(static_cast<int>(std::floor(cell[axis])), 0, last_cell);
    fraction[axis] = std::clamp(cell[axis] - base[axis], 0.0, 1.0);
  }
}

double SignedDistanceGrid::lower_bound(const Eigen::Vector3d& local_point) const {
  int base[3];
  double fraction[3];
  locate(local_point.cwiseMax(bounds_.min).cwiseMin(bounds_.max), base, fraction);
  const auto cells_x = static_cast<std::size_t>(node_counts_.x() - 1);
  const auto cells_y = static_cast<std::size_t>(node_counts_.y() - 1);
  return cell_minima_m_[static_cast<std::size_t>(base[0]) +
                        cells_x * (static_cast<std::size_t>(base[1]) + cells_y * static_cast<std::size_t>(base[2]))];
}

double SignedDistanceGrid::trilinear(const Eigen::Vector3d& inside_point, Eigen::Vector3d* gradient) const {
  int base[3];
  double fraction[3];
  locate(inside_point, base, fraction);
  double corner[2][2][2];
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) corner[dz][dy][dx] = node_value(base[0] + dx, base[1] + dy, base[2] + dz);
  const double fx = fraction[0];
  const double fy = fraction[1];
  const double fz = fraction[2];
  // Interpolate along x, then y, then z; the gradient is the derivative of the same polynomial.
  double along_x[2][2];
  double along_x_dx[2][2];
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy) {
      along_x[dz][dy] = corner[dz][dy][0] + fx * (corner[dz][dy][1] - corner[dz][dy][0]);
      along_x_dx[dz][dy] = corner[dz][dy][1] - corner[dz][dy][0];
    }
  double along_y[2];
  double along_y_dx[2];
  double along_y_dy[2];
  for (int dz = 0; dz < 2; ++dz) {
    along_y[dz] = along_x[dz][0] + fy * (along_x[dz][1] - along_x[dz][0]);
    along_y_dx[dz] = along_x_dx[dz][0] + fy * (along_x_dx[dz][1] - along_x_dx[dz][0]);
    along_y_dy[dz] = along_x[dz][1] - along_x[dz][0];
  }
  const double value = along_y[0] + fz * (along_y[1] - along_y[0]);
  if (gradient) {
    *gradient = Eigen::Vector3d(along_y_dx[0] + fz * (along_y_dx[1] - along_y_dx[0]),
                                along_y_dy[0] + fz * (along_y_dy[1] - along_y_dy[0]), along_y[1] - along_y[0]) /
                spacing_m_;
  }
  return value;
}

double SignedDistanceGrid::value(const Eigen::Vector3d& local_point) const {
  const Eigen::Vector3d clamped = local_point.cwiseMax(bounds_.min).cwiseMin(bounds_.max);
  return trilinear(clamped, nullptr) + (local_point - clamped).norm();
}

double SignedDistanceGrid::value_and_gradient(const Eigen::Vector3d& local_point, Eigen::Vector3d& gradient) const {
  const Eigen::Vector3d clamped = local_point.cwiseMax(bounds_.min).cwiseMin(bounds_.max);
  const double inside_value = trilinear(clamped, &gradient);
  const Eigen::Vector3d outside = local_point - clamped;
  const double outside_distance = outside.norm();
  if (outside_distance > 0.0) {
    // d/dp of v(clamp(p)) + |p - clamp(p)|: clamped axes take the distance term's derivative, free axes keep v's.
    for (int axis = 0; axis < 3; ++axis)
      if (outside[axis] != 0.0) gradient[axis] = outside[axis] / outside_distance;
  }
  return inside_value + outside_distance;
}

std::shared_ptr<const SignedDistanceGrid> build_signed_distance_grid(const TriangleMesh& mesh,
                                                                     const SdfBuildOptions& options) {
  if (!mesh.is_closed()) throw Error("sdf grid: the mesh is not closed and consistently oriented");
  if (!(options.spacing_m > 0.0) || !std::isfinite(options.spacing_m))
    throw Error("sdf grid: spacing must be positive and finite, got " + std::to_string(options.spacing_m));
  if (!std::isfinite(options.inward_offset_m)) throw Error("sdf grid: inward offset must be finite");
  const double padding = options.padding_m < 0.0 ? 2.0 * options.spacing_m : options.padding_m;
  if (!std::isfinite(padding)) throw Error("sdf grid: padding must be finite");
  const double cap_m = options.max_distance_m;
  if (!(cap_m > 2.0 * options.spacing_m))
    throw Error("sdf grid: the largest exact distance must exceed two spacings, got " + std::to_string(cap_m));
  const Aabb box = mesh.bounds().inflated(padding);
  const Eigen::Vector3d extent = box.extent();
  Eigen::Vector3i counts;
  double total_nodes = 1.0;
  for (int axis = 0; axis < 3; ++axis) {
    const double cells = std::ceil(extent[axis] / options.spacing_m);
    total_nodes *= cells + 1.0;
    if (total_nodes > 2e8) throw Error("sdf grid: more than 2e8 nodes; increase the spacing");
    counts[axis] = std::max(2, static_cast<int>(cells) + 1);
  }
  // Centre the node lattice on the padded box.
  const Eigen::Vector3d span = options.spacing_m * (counts - Eigen::Vector3i::Ones()).cast<double>();
  const Eigen::Vector3d origin = box.center() - 0.5 * span;
  std::vector<double> values(static_cast<std::size_t>(counts.x()) * static_cast<std::size_t>(counts.y()) *
                             static_cast<std::size_t>(counts.z()));
  const int slabs = counts.z();
  // Distance is 1-Lipschitz, so the previous node's distance plus one spacing bounds this node's: the bounded BVH
  // query prunes most of the tree. Each row starts unbounded, so a value never depends on how rows are split.
  // Beyond the cap a node takes the previous node's side: no surface lies between two nodes a spacing apart when
  // the second is farther than that from it.
  const double reach_factor = 1.0 + 1e-9;
  const auto fill_slabs = [&](int first_slab, int end_slab) {
    for (int k = first_slab; k < end_slab; ++k)
      for (int j = 0; j < counts.y(); ++j) {
        double previous_distance = std::numeric_limits<double>::infinity();
        bool previous_inside = false;
        for (int i = 0; i < counts.x(); ++i) {
          const Eigen::Vector3d node = origin + options.spacing_m * Eigen::Vector3d(i, j, k);
          const bool first = i == 0;
          const double bound_m = std::min(previous_distance + options.spacing_m, cap_m) * reach_factor;
          double distance = cap_m;
          bool inside = previous_inside;
          std::optional<MeshClosestPoint> closest = first ? std::nullopt : mesh.closest_point(node, bound_m);
          if (!closest && (first || previous_distance + options.spacing_m <= cap_m))
            closest = mesh.closest_point(node);  // first node of a row, or rounding defeated the bound
          if (closest) {
            distance = std::min(std::sqrt(closest->squared_distance_m2), cap_m);
            inside = (node - closest->point).dot(mesh.pseudo_normal(*closest)) < 0.0;
          }
          previous_distance = distance;
          previous_inside = inside;
          const std::size_t index =
              static_cast<std::size_t>(i) +
              static_cast<std::size_t>(counts.x()) *
                  (static_cast<std::size_t>(j) + static_cast<std::size_t>(counts.y()) * static_cast<std::size_t>(k));
          values[index] = (inside ? -distance : distance) + options.inward_offset_m;
        }
      }
  };
  // Every node is computed independently, so splitting slabs among threads cannot change a value.
  const int thread_count = std::clamp(static_cast<int>(options.threads), 1, slabs);
  if (thread_count == 1) {
    fill_slabs(0, slabs);
  } else {
    std::vector<std::jthread> workers;
    for (int w = 0; w < thread_count; ++w)
      workers.emplace_back(fill_slabs, slabs * w / thread_count, slabs * (w + 1) / thread_count);
  }
  return std::make_shared<const SignedDistanceGrid>(origin, options.spacing_m, counts, std::move(values));
}
}  // namespace eti::geometry
