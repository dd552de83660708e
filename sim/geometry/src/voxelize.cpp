// Lattice sampling of a closed mesh's interior. Each lattice point's sign comes from the pseudo-normal of its closest
// surface point; because the distance is 1-Lipschitz, the |d| / spacing points that follow on the same row share its
// classification and are filled without another query.
#include "eti/geometry/voxelize.hpp"

#include <cmath>
#include <string>

#include "eti/common/error.hpp"

namespace eti::geometry {
std::vector<Eigen::Vector3d> voxelize_interior(const TriangleMesh& mesh, const VoxelizeOptions& options) {
  const double spacing = options.spacing_m;
  const double inset = options.surface_inset_m;
  if (!(spacing > 0.0) || !std::isfinite(spacing))
    throw Error("voxelize: spacing must be positive and finite, got " + std::to_string(spacing));
  if (!(inset >= 0.0) || !std::isfinite(inset))
    throw Error("voxelize: surface inset must be finite and >= 0, got " + std::to_string(inset));
  const Aabb& bounds = mesh.bounds();
  Eigen::Vector3i counts;
  double total = 1.0;
  for (int axis = 0; axis < 3; ++axis) {
    const double cells = std::floor(bounds.extent()[axis] / spacing);
    total *= cells + 1.0;
    if (total > 5e7) throw Error("voxelize: more than 5e7 lattice points; increase the spacing");
    counts[axis] = static_cast<int>(cells) + 1;
  }
  const Eigen::Vector3d origin = bounds.center() - 0.5 * spacing * (counts - Eigen::Vector3i::Ones()).cast<double>();
  // Signed distance minus the inset: a point is kept when this is < 0.
  const auto keep_margin = [&](const Eigen::Vector3d& p) {
    if (!mesh.is_closed()) return mesh.winding_number(p) >= 0.5 ? -1.0 : 1.0;  // no distance bound: no skipping
    return mesh.signed_distance(p) + inset;
  };
  std::vector<Eigen::Vector3d> particles;
  for (int k = 0; k < counts.z(); ++k)
    for (int j = 0; j < counts.y(); ++j)
      for (int i = 0; i < counts.x();) {
        const Eigen::Vector3d p = origin + spacing * Eigen::Vector3d(i, j, k);
        const double margin = keep_margin(p);
        // Points i + s with s * spacing < |margin| cannot change side (for closed meshes).
        int run = 1;
        if (mesh.is_closed()) run = std::max(1, static_cast<int>(std::ceil(std::abs(margin) / spacing)));
        const int end = std::min(counts.x(), i + run);
        for (int s = i; s < end; ++s)
          if (margin < 0.0) particles.push_back(origin + spacing * Eigen::Vector3d(s, j, k));
        i = end;
      }
  return particles;
}
}  // namespace eti::geometry
