// Edge-incidence check of a triangle mesh (boundary, non-manifold, misoriented edges) with volume and area.
#include "eti/geometry/mesh_check.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <string>
#include <tuple>

#include "eti/common/error.hpp"

namespace eti::geometry {
MeshCheck check_mesh(const MeshData& mesh) {
  MeshCheck check;
  const auto vertex_count = static_cast<std::int64_t>(mesh.vertices.size());
  struct Edge {
    std::int32_t low, high;
    bool forward;
  };
  std::vector<Edge> edges;
  edges.reserve(3 * mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    for (int corner = 0; corner < 3; ++corner)
      if (tri[corner] < 0 || tri[corner] >= vertex_count)
        throw Error("mesh check: triangle " + std::to_string(t) + " has vertex index " + std::to_string(tri[corner]) +
                    " outside [0, " + std::to_string(vertex_count) + ")");
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(tri[0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(tri[1])];
    const Eigen::Vector3d& c = mesh.vertices[static_cast<std::size_t>(tri[2])];
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    check.area_m2 += 0.5 * cross.norm();
    check.volume_m3 += a.dot(b.cross(c)) / 6.0;
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || cross.squaredNorm() == 0.0)
      ++check.degenerate_triangles;
    for (int e = 0; e < 3; ++e) {
      const std::int32_t from = tri[e];
      const std::int32_t to = tri[(e + 1) % 3];
      edges.push_back({std::min(from, to), std::max(from, to), from < to});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) {
    return std::tie(x.low, x.high, x.forward) < std::tie(y.low, y.high, y.forward);
  });
  for (std::size_t first = 0; first < edges.size();) {
    std::size_t last = first + 1;
    while (last < edges.size() && edges[last].low == edges[first].low && edges[last].high == edges[first].high) ++last;
    const std::size_t uses = last - first;
    if (uses == 1)
      ++check.boundary_edges;
    else if (uses > 2)
      ++check.non_manifold_edges;
    else if (edges[first].forward == edges[first + 1].forward)
      ++check.misoriented_edges;
    first = last;
  }
  return check;
}
}  // namespace eti::geometry
