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

// A grid of field samples over the padded bounds and the surface mesh being extracted from it.
class TetMesher {
 public:
  TetMesher(const eti::geometry::Aabb& bounds, double cell_m)
      : cell_m_(cell_m),
        origin_(bounds.min - Eigen::Vector3d::Constant(2.0 * cell_m)),
        cells_(((bounds.extent() + Eigen::Vector3d::Constant(4.0 * cell_m)) / cell_m).array().ceil().cast<int>()),
        nodes_(cells_ + Eigen::Vector3i::Ones()) {}

  // The field at every node. The border must be outside so the surface closes; exact zeros are nudged outside (no
  // degenerate triangles).
  void sample(const Field& field) {
    values_.resize(static_cast<std::size_t>(nodes_.prod()));
    bool any_inside = false;
    for (std::int64_t n = 0; n < static_cast<std::int64_t>(values_.size()); ++n) {
      double v = field(node_position(n));
      const std::int64_t i = n % nodes_.x(), j = (n / nodes_.x()) % nodes_.y(),
                         k = n / (static_cast<std::int64_t>(nodes_.x()) * nodes_.y());
      if (i == 0 || j == 0 || k == 0 || i == nodes_.x() - 1 || j == nodes_.y() - 1 || k == nodes_.z() - 1)
        v = std::max(v, cell_m_);
      if (v == 0.0) v = 1e-12;
      if (!std::isfinite(v)) throw Error("marching tetrahedra: the field is not finite");
      any_inside = any_inside || v < 0.0;
      values_[static_cast<std::size_t>(n)] = v;
    }
    if (!any_inside) throw Error("marching tetrahedra: the solid is empty");
  }

  // Every cell the surface crosses, split into the six tetrahedra of kTets.
  eti::geometry::MeshData extract(std::int32_t label) {
    for (int k = 0; k < cells_.z(); ++k)
      for (int j = 0; j < cells_.y(); ++j)
        for (int i = 0; i < cells_.x(); ++i) {
          std::array<std::int64_t, 8> corner{};
          int inside_count = 0;
          for (int c = 0; c < 8; ++c) {
            corner[static_cast<std::size_t>(c)] = node_index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
            inside_count += inside(corner[static_cast<std::size_t>(c)]) ? 1 : 0;
          }
          if (inside_count == 0 || inside_count == 8) continue;
          for (const auto& tet : kTets) polygonise(corner, tet);
        }
    mesh_.triangle_labels.assign(mesh_.triangles.size(), label);
    return std::move(mesh_);
  }

 private:
  bool inside(std::int64_t node) const { return values_[static_cast<std::size_t>(node)] < 0.0; }
  std::int64_t node_index(int i, int j, int k) const {
    return static_cast<std::int64_t>(i) +
           static_cast<std::int64_t>(nodes_.x()) * (j + static_cast<std::int64_t>(nodes_.y()) * k);
  }
  Eigen::Vector3d node_position(std::int64_t n) const {
    const std::int64_t i = n % nodes_.x();
    const std::int64_t j = (n / nodes_.x()) % nodes_.y();
    const std::int64_t k = n / (static_cast<std::int64_t>(nodes_.x()) * nodes_.y());
    return Eigen::Vector3d(
        origin_ + cell_m_ * Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)));
  }

  // The vertex where the surface crosses edge a-b (one per edge, shared by the cells around it).
  std::int32_t edge_vertex(std::int64_t a, std::int64_t b) {
    if (a > b) std::swap(a, b);
    const std::uint64_t key =
        static_cast<std::uint64_t>(a) * static_cast<std::uint64_t>(values_.size()) + static_cast<std::uint64_t>(b);
    const auto found = edge_vertices_.find(key);
    if (found != edge_vertices_.end()) return found->second;
    const double fa = values_[static_cast<std::size_t>(a)];
    const double fb = values_[static_cast<std::size_t>(b)];
    const double t = std::clamp(fa / (fa - fb), 1e-3, 1.0 - 1e-3);
    const auto id = static_cast<std::int32_t>(mesh_.vertices.size());
    mesh_.vertices.push_back((1.0 - t) * node_position(a) + t * node_position(b));
    edge_vertices_.emplace(key, id);
    return id;
  }

  void emit(std::int32_t a, std::int32_t b, std::int32_t c, const Eigen::Vector3d& outward) {
    const auto& v = mesh_.vertices;
    const Eigen::Vector3d n = (v[static_cast<std::size_t>(b)] - v[static_cast<std::size_t>(a)])
                                  .cross(v[static_cast<std::size_t>(c)] - v[static_cast<std::size_t>(a)]);
    if (n.dot(outward) < 0.0) std::swap(b, c);
    mesh_.triangles.emplace_back(a, b, c);
  }

  // One tetrahedron of a cell: a triangle when one corner is alone on its side, else a quad, facing outward.
  void polygonise(const std::array<std::int64_t, 8>& corner, const std::array<int, 4>& tet) {
    std::array<std::int64_t, 4> in{}, out{};
    int n_in = 0, n_out = 0;
    for (int c = 0; c < 4; ++c) {
      const std::int64_t node = corner[static_cast<std::size_t>(tet[static_cast<std::size_t>(c)])];
      if (inside(node))
        in[static_cast<std::size_t>(n_in++)] = node;
      else
        out[static_cast<std::size_t>(n_out++)] = node;
    }
    if (n_in == 0 || n_out == 0) return;
    Eigen::Vector3d in_centre = Eigen::Vector3d::Zero(), out_centre = Eigen::Vector3d::Zero();
    for (int c = 0; c < n_in; ++c) in_centre += node_position(in[static_cast<std::size_t>(c)]) / n_in;
    for (int c = 0; c < n_out; ++c) out_centre += node_position(out[static_cast<std::size_t>(c)]) / n_out;
    const Eigen::Vector3d outward = out_centre - in_centre;
    if (n_in == 1 || n_out == 1) {
      const bool lone_inside = n_in == 1;
      const std::int64_t lone = lone_inside ? in[0] : out[0];
      const auto& others = lone_inside ? out : in;
      emit(edge_vertex(lone, others[0]), edge_vertex(lone, others[1]), edge_vertex(lone, others[2]), outward);
      return;
    }
    // Two in, two out: the quad in[0]-out[0], in[0]-out[1], in[1]-out[1], in[1]-out[0] (a cycle).
    const std::int32_t q0 = edge_vertex(in[0], out[0]);
    const std::int32_t q1 = edge_vertex(in[0], out[1]);
    const std::int32_t q2 = edge_vertex(in[1], out[1]);
    const std::int32_t q3 = edge_vertex(in[1], out[0]);
    emit(q0, q1, q2, outward);
    emit(q0, q2, q3, outward);
  }

  double cell_m_;
  Eigen::Vector3d origin_;
  Eigen::Vector3i cells_, nodes_;
  std::vector<double> values_;
  eti::geometry::MeshData mesh_;
  std::unordered_map<std::uint64_t, std::int32_t> edge_vertices_;
};
}  // namespace

eti::geometry::MeshData marching_tetrahedra(const Field& field, const eti::geometry::Aabb& bounds, double cell_m,
                                            std::int32_t label) {
  if (!(cell_m > 0.0) || bounds.is_empty()) throw Error("marching tetrahedra: bad cell size or empty bounds");
  TetMesher mesher(bounds, cell_m);
  mesher.sample(field);
  return mesher.extract(label);
}
}  // namespace eti::airway::implicit
