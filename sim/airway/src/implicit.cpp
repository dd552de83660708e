#include "implicit.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "eti/common/error.hpp"

namespace eti::airway::implicit {

double swept_sphere(const std::vector<Eigen::Vector3d>& polyline_m, double radius_m, const Eigen::Vector3d& point) {
  double best = std::numeric_limits<double>::infinity();
  if (polyline_m.size() == 1) return (point - polyline_m[0]).norm() - radius_m;
  for (std::size_t i = 0; i + 1 < polyline_m.size(); ++i) {
    const Eigen::Vector3d& a = polyline_m[i];
    const Eigen::Vector3d ab = polyline_m[i + 1] - a;
    const double t = std::clamp((point - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (point - (a + t * ab)).squaredNorm());
  }
  return std::sqrt(best) - radius_m;
}

double ellipsoid(const Eigen::Vector3d& center_m, const Eigen::Matrix3d& axes, const Eigen::Vector3d& semi_axes_m,
                 const Eigen::Vector3d& point) {
  const Eigen::Vector3d local = axes.transpose() * (point - center_m);
  const Eigen::Vector3d scaled = local.cwiseQuotient(semi_axes_m);
  const double k0 = scaled.norm();
  if (k0 == 0.0) return -semi_axes_m.minCoeff();
  const double k1 = local.cwiseQuotient(semi_axes_m.cwiseProduct(semi_axes_m)).norm();
  return k0 * (k0 - 1.0) / k1;  // Quilez's bound: exact on the surface, good near it
}

namespace {
// Kuhn (Freudenthal) split of a cube into six tetrahedra along the 0-7 diagonal; corners are numbered by bits
// (x = 1, y = 2, z = 4). Neighbouring cubes split their shared faces the same way, so the surface closes.
constexpr std::array<std::array<int, 4>, 6> kTets = {
    {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}}};
}  // namespace

eti::geometry::MeshData marching_tetrahedra(const Field& field, const eti::geometry::Aabb& bounds, double cell_m,
                                            std::int32_t label) {
  if (!(cell_m > 0.0) || bounds.is_empty()) throw Error("marching tetrahedra: bad cell size or empty bounds");
  const Eigen::Vector3d origin = bounds.min - Eigen::Vector3d::Constant(2.0 * cell_m);
  const Eigen::Vector3d extent = bounds.extent() + Eigen::Vector3d::Constant(4.0 * cell_m);
  const Eigen::Vector3i cells = (extent / cell_m).array().ceil().cast<int>();
  const Eigen::Vector3i nodes = cells + Eigen::Vector3i::Ones();
  const auto node_index = [&](int i, int j, int k) {
    return static_cast<std::int64_t>(i) +
           static_cast<std::int64_t>(nodes.x()) * (j + static_cast<std::int64_t>(nodes.y()) * k);
  };
  const auto node_position = [&](std::int64_t n) {
    const std::int64_t i = n % nodes.x();
    const std::int64_t j = (n / nodes.x()) % nodes.y();
    const std::int64_t k = n / (static_cast<std::int64_t>(nodes.x()) * nodes.y());
    return Eigen::Vector3d(
        origin + cell_m * Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)));
  };
  std::vector<double> values(static_cast<std::size_t>(nodes.prod()));
  bool any_inside = false;
  for (std::int64_t n = 0; n < static_cast<std::int64_t>(values.size()); ++n) {
    double v = field(node_position(n));
    // The border must be outside so the surface closes; exact zeros are nudged outside (no degenerate triangles).
    const std::int64_t i = n % nodes.x(), j = (n / nodes.x()) % nodes.y(),
                       k = n / (static_cast<std::int64_t>(nodes.x()) * nodes.y());
    if (i == 0 || j == 0 || k == 0 || i == nodes.x() - 1 || j == nodes.y() - 1 || k == nodes.z() - 1)
      v = std::max(v, cell_m);
    if (v == 0.0) v = 1e-12;
    if (!std::isfinite(v)) throw Error("marching tetrahedra: the field is not finite");
    any_inside = any_inside || v < 0.0;
    values[static_cast<std::size_t>(n)] = v;
  }
  if (!any_inside) throw Error("marching tetrahedra: the solid is empty");

  eti::geometry::MeshData mesh;
  std::unordered_map<std::uint64_t, std::int32_t> edge_vertices;
  const auto edge_vertex = [&](std::int64_t a, std::int64_t b) {
    if (a > b) std::swap(a, b);
    const std::uint64_t key =
        static_cast<std::uint64_t>(a) * static_cast<std::uint64_t>(values.size()) + static_cast<std::uint64_t>(b);
    const auto found = edge_vertices.find(key);
    if (found != edge_vertices.end()) return found->second;
    const double fa = values[static_cast<std::size_t>(a)];
    const double fb = values[static_cast<std::size_t>(b)];
    const double t = std::clamp(fa / (fa - fb), 1e-3, 1.0 - 1e-3);
    const auto id = static_cast<std::int32_t>(mesh.vertices.size());
    mesh.vertices.push_back((1.0 - t) * node_position(a) + t * node_position(b));
    edge_vertices.emplace(key, id);
    return id;
  };
  const auto emit = [&](std::int32_t a, std::int32_t b, std::int32_t c, const Eigen::Vector3d& outward) {
    const Eigen::Vector3d n =
        (mesh.vertices[static_cast<std::size_t>(b)] - mesh.vertices[static_cast<std::size_t>(a)])
            .cross(mesh.vertices[static_cast<std::size_t>(c)] - mesh.vertices[static_cast<std::size_t>(a)]);
    if (n.dot(outward) < 0.0) std::swap(b, c);
    mesh.triangles.emplace_back(a, b, c);
  };

  for (int k = 0; k < cells.z(); ++k)
    for (int j = 0; j < cells.y(); ++j)
      for (int i = 0; i < cells.x(); ++i) {
        std::array<std::int64_t, 8> corner{};
        int inside_count = 0;
        for (int c = 0; c < 8; ++c) {
          corner[static_cast<std::size_t>(c)] = node_index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          inside_count += values[static_cast<std::size_t>(corner[static_cast<std::size_t>(c)])] < 0.0 ? 1 : 0;
        }
        if (inside_count == 0 || inside_count == 8) continue;
        for (const auto& tet : kTets) {
          std::array<std::int64_t, 4> v{};
          std::array<std::int64_t, 4> in{}, out{};
          int n_in = 0, n_out = 0;
          for (int c = 0; c < 4; ++c) {
            v[static_cast<std::size_t>(c)] = corner[static_cast<std::size_t>(tet[static_cast<std::size_t>(c)])];
            if (values[static_cast<std::size_t>(v[static_cast<std::size_t>(c)])] < 0.0)
              in[static_cast<std::size_t>(n_in++)] = v[static_cast<std::size_t>(c)];
            else
              out[static_cast<std::size_t>(n_out++)] = v[static_cast<std::size_t>(c)];
          }
          if (n_in == 0 || n_out == 0) continue;
          Eigen::Vector3d in_centre = Eigen::Vector3d::Zero(), out_centre = Eigen::Vector3d::Zero();
          for (int c = 0; c < n_in; ++c) in_centre += node_position(in[static_cast<std::size_t>(c)]) / n_in;
          for (int c = 0; c < n_out; ++c) out_centre += node_position(out[static_cast<std::size_t>(c)]) / n_out;
          const Eigen::Vector3d outward = out_centre - in_centre;
          if (n_in == 1 || n_out == 1) {
            const bool lone_inside = n_in == 1;
            const std::int64_t lone = lone_inside ? in[0] : out[0];
            const auto& others = lone_inside ? out : in;
            emit(edge_vertex(lone, others[0]), edge_vertex(lone, others[1]), edge_vertex(lone, others[2]), outward);
          } else {
            // Two in, two out: the quad in[0]-out[0], in[0]-out[1], in[1]-out[1], in[1]-out[0] (a cycle).
            const std::int32_t q0 = edge_vertex(in[0], out[0]);
            const std::int32_t q1 = edge_vertex(in[0], out[1]);
            const std::int32_t q2 = edge_vertex(in[1], out[1]);
            const std::int32_t q3 = edge_vertex(in[1], out[0]);
            emit(q0, q1, q2, outward);
            emit(q0, q2, q3, outward);
          }
        }
      }
  mesh.triangle_labels.assign(mesh.triangles.size(), label);
  return mesh;
}
}  // namespace eti::airway::implicit
