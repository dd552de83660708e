#pragma once
// A signed distance field sampled on a regular grid of nodes, with trilinear value and the exact gradient of the
// trilinear interpolant. Values are in metres, negative inside.
#include <Eigen/Core>
#include <limits>
#include <memory>
#include <vector>

#include "eti/geometry/aabb.hpp"

namespace eti::geometry {
class TriangleMesh;

class SignedDistanceGrid {
 public:
  /// `origin_m` is node (0,0,0); node (i,j,k) is at origin + spacing * (i,j,k); `values_m` is x-fastest with
  /// node_counts.prod() entries; every count >= 2. Throws eti::Error on bad sizes or non-finite values.
  SignedDistanceGrid(const Eigen::Vector3d& origin_m, double spacing_m, const Eigen::Vector3i& node_counts,
                     std::vector<double> values_m);

  const Eigen::Vector3d& origin() const { return origin_m_; }
  double spacing() const { return spacing_m_; }
  const Eigen::Vector3i& node_counts() const { return node_counts_; }
  const std::vector<double>& values() const { return values_m_; }
  double node_value(int i, int j, int k) const { return values_m_[index(i, j, k)]; }
  /// Box spanned by the nodes (local frame).
  const Aabb& bounds() const { return bounds_; }

  /// Trilinear value. Outside the grid: value at the clamped point plus the distance to the grid box (a continuous
  /// over-estimate far away that keeps the sign right for shapes that fit inside the grid).
  double value(const Eigen::Vector3d& local_point) const;
  /// Value and the gradient of the same function (exact derivative of the trilinear interpolant inside the grid).
  double value_and_gradient(const Eigen::Vector3d& local_point, Eigen::Vector3d& gradient) const;
  /// A number never above value(local_point), from one read: the least corner of the cell the point (clamped to the
  /// grid) falls in, since a trilinear value is a convex combination of its cell's corners and the distance to the
  /// box is never negative. It lets a caller that only wants points within a distance skip the far ones (most).
  double lower_bound(const Eigen::Vector3d& local_point) const;

 private:
  std::size_t index(int i, int j, int k) const {
    return static_cast<std::size_t>(i) +
           static_cast<std::size_t>(node_counts_.x()) *
               (static_cast<std::size_t>(j) + static_cast<std::size_t>(node_counts_.y()) * static_cast<std::size_t>(k));
  }
  /// The cell (its lowest node) whose corners trilinear() interpolates at a point inside the grid box, and the
  /// point's fractions across it.
  void locate(const Eigen::Vector3d& inside_point, int base[3], double fraction[3]) const;
  double trilinear(const Eigen::Vector3d& inside_point, Eigen::Vector3d* gradient) const;

  Eigen::Vector3d origin_m_;
  double spacing_m_;
  Eigen::Vector3i node_counts_;
  std::vector<double> values_m_;
  /// Per cell (x fastest, (nx-1)(ny-1)(nz-1) entries): its least corner value less a rounding allowance, in float
  /// rounded down (half the bytes of a node per cell, so the skip costs one read in a smaller array).
  std::vector<float> cell_minima_m_;
  Aabb bounds_;
};

struct SdfBuildOptions {
  double spacing_m = 0.0;        // node spacing (> 0)
  double padding_m = -1.0;       // margin around the mesh bounds; negative means 2 spacings
  double inward_offset_m = 0.0;  // move the surface inward by this much (the seed's offset body shape, 5.5)
  unsigned threads = 1;          // node rows are split among threads; results do not depend on this number
  /// Nodes farther than this from the surface hold +-max_distance_m (with the right sign) instead of their distance:
  /// a far node's exact distance is the costly query (many triangles nearly as near). Must exceed two spacings.
  double max_distance_m = std::numeric_limits<double>::infinity();
};

/// Samples the closed mesh's signed distance (BVH + pseudo-normal sign) at every node, plus `inward_offset_m`
/// (so the zero level set is the body shrunk by that amount); exact where the distance is below
/// `max_distance_m`. Throws eti::Error for an open mesh or bad options.
std::shared_ptr<const SignedDistanceGrid> build_signed_distance_grid(const TriangleMesh& mesh,
                                                                     const SdfBuildOptions& options);
}  // namespace eti::geometry
