// Triangle mesh: validation, pseudo-normals, a median-split AABB tree, and its queries.
#include "eti/geometry/triangle_mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "eti/common/error.hpp"

namespace eti::geometry {
namespace {
constexpr std::int32_t kLeafTriangles = 4;

double triangle_angle(const Eigen::Vector3d& at, const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
  const Eigen::Vector3d u = p - at;
  const Eigen::Vector3d v = q - at;
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

struct DirectedEdge {
  std::int32_t low, high;  // vertex indices, low < high
  std::int32_t triangle;   // owning triangle
  std::int8_t local_edge;  // 0: v0->v1, 1: v1->v2, 2: v2->v0
  bool forward;            // true when the triangle traverses low -> high
};

// Slab test; returns the entry distance (or +inf when the ray misses within [0, max_t]).
double ray_box_entry(const Aabb& box, const Eigen::Vector3d& origin, const Eigen::Vector3d& inverse_direction,
                     double max_t) {
  double t_near = 0.0;
  double t_far = max_t;
  for (int axis = 0; axis < 3; ++axis) {
    double t0 = (box.min[axis] - origin[axis]) * inverse_direction[axis];
    double t1 = (box.max[axis] - origin[axis]) * inverse_direction[axis];
    if (std::isnan(t0) || std::isnan(t1)) {  // origin on a slab plane with a zero direction component
      if (origin[axis] < box.min[axis] || origin[axis] > box.max[axis]) return std::numeric_limits<double>::infinity();
      continue;
    }
    if (t0 > t1) std::swap(t0, t1);
    t_near = std::max(t_near, t0);
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return std::numeric_limits<double>::infinity();
  }
  return t_near;
}
}  // namespace

namespace {
void check_mesh_data(const MeshData& data) {
  const auto vertex_count = static_cast<std::int64_t>(data.vertices.size());
  if (data.triangles.empty()) throw Error("triangle mesh: no triangles");
  if (!data.triangle_labels.empty() && data.triangle_labels.size() != data.triangles.size())
    throw Error("triangle mesh: " + std::to_string(data.triangle_labels.size()) + " labels for " +
                std::to_string(data.triangles.size()) + " triangles");
  for (std::size_t v = 0; v < data.vertices.size(); ++v)
    if (!data.vertices[v].allFinite()) throw Error("triangle mesh: vertex " + std::to_string(v) + " is not finite");
  for (std::size_t t = 0; t < data.triangles.size(); ++t)
    for (int corner = 0; corner < 3; ++corner)
      if (data.triangles[t][corner] < 0 || data.triangles[t][corner] >= vertex_count)
        throw Error("triangle mesh: triangle " + std::to_string(t) + " has vertex index " +
                    std::to_string(data.triangles[t][corner]) + " outside [0, " + std::to_string(vertex_count) + ")");
}

// Face normals; degenerate (zero-area) triangles get a zero normal and are left out of queries. Returns the usable
// triangles.
std::vector<std::int32_t> compute_face_normals(const MeshData& data, std::vector<Eigen::Vector3d>& normals) {
  const std::size_t triangle_count = data.triangles.size();
  normals.resize(triangle_count);
  std::vector<std::int32_t> usable;
  usable.reserve(triangle_count);
  for (std::size_t t = 0; t < triangle_count; ++t) {
    const Eigen::Vector3i& tri = data.triangles[t];
    const Eigen::Vector3d& a = data.vertices[static_cast<std::size_t>(tri[0])];
    const Eigen::Vector3d& b = data.vertices[static_cast<std::size_t>(tri[1])];
    const Eigen::Vector3d& c = data.vertices[static_cast<std::size_t>(tri[2])];
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double length = cross.norm();
    const double scale = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), (c - b).squaredNorm()});
    if (length > 1e-14 * scale && tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2]) {
      normals[t] = cross / length;
      usable.push_back(static_cast<std::int32_t>(t));
    } else {
      normals[t] = Eigen::Vector3d::Zero();
    }
  }
  if (usable.empty()) throw Error("triangle mesh: every triangle is degenerate (zero area)");
  return usable;
}

// Angle-weighted vertex pseudo-normals.
std::vector<Eigen::Vector3d> compute_vertex_pseudo_normals(const MeshData& data,
                                                           const std::vector<Eigen::Vector3d>& face_normals,
                                                           const std::vector<std::int32_t>& usable) {
  std::vector<Eigen::Vector3d> normals(data.vertices.size(), Eigen::Vector3d::Zero());
  for (std::int32_t t : usable) {
    const Eigen::Vector3i& tri = data.triangles[static_cast<std::size_t>(t)];
    for (int corner = 0; corner < 3; ++corner) {
      const auto at = static_cast<std::size_t>(tri[corner]);
      const auto next = static_cast<std::size_t>(tri[(corner + 1) % 3]);
      const auto prev = static_cast<std::size_t>(tri[(corner + 2) % 3]);
      normals[at] += triangle_angle(data.vertices[at], data.vertices[next], data.vertices[prev]) *
                     face_normals[static_cast<std::size_t>(t)];
    }
  }
  for (Eigen::Vector3d& normal : normals)
    if (normal.squaredNorm() > 0.0) normal.normalize();
  return normals;
}

// Every triangle edge, sorted so the two sides of a shared edge are neighbours.
std::vector<DirectedEdge> sorted_edges(const MeshData& data) {
  std::vector<DirectedEdge> edges;
  edges.reserve(3 * data.triangles.size());
  for (std::size_t t = 0; t < data.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = data.triangles[t];
    for (int e = 0; e < 3; ++e) {
      const std::int32_t from = tri[e];
      const std::int32_t to = tri[(e + 1) % 3];
      edges.push_back({std::min(from, to), std::max(from, to), static_cast<std::int32_t>(t),
                       static_cast<std::int8_t>(e), from < to});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const DirectedEdge& x, const DirectedEdge& y) {
    return std::tie(x.low, x.high, x.triangle, x.local_edge) < std::tie(y.low, y.high, y.triangle, y.local_edge);
  });
  return edges;
}

// Edge pseudo-normals (the sum of the two adjacent face normals; a triangle's own normal on an open edge). Returns
// whether the mesh is closed: every edge shared by exactly two triangles running it in opposite directions.
bool compute_edge_pseudo_normals(const MeshData& data, const std::vector<Eigen::Vector3d>& face_normals,
                                 std::vector<std::array<Eigen::Vector3d, 3>>& normals) {
  const std::vector<DirectedEdge> edges = sorted_edges(data);
  normals.resize(data.triangles.size());
  for (std::size_t t = 0; t < data.triangles.size(); ++t) normals[t].fill(face_normals[t]);
  bool closed = true;
  for (std::size_t first = 0; first < edges.size();) {
    std::size_t last = first + 1;
    while (last < edges.size() && edges[last].low == edges[first].low && edges[last].high == edges[first].high) ++last;
    if (last - first != 2 || edges[first].forward == edges[first + 1].forward ||
        edges[first].low == edges[first].high) {
      closed = false;
    } else {
      const DirectedEdge& x = edges[first];
      const DirectedEdge& y = edges[first + 1];
      Eigen::Vector3d sum =
          face_normals[static_cast<std::size_t>(x.triangle)] + face_normals[static_cast<std::size_t>(y.triangle)];
      if (sum.squaredNorm() > 0.0) sum.normalize();
      normals[static_cast<std::size_t>(x.triangle)][static_cast<std::size_t>(x.local_edge)] = sum;
      normals[static_cast<std::size_t>(y.triangle)][static_cast<std::size_t>(y.local_edge)] = sum;
    }
    first = last;
  }
  return closed;
}
}  // namespace

TriangleMesh::TriangleMesh(MeshData data) : data_(std::move(data)) {
  check_mesh_data(data_);
  std::vector<std::int32_t> usable = compute_face_normals(data_, face_normals_);
  vertex_pseudo_normals_ = compute_vertex_pseudo_normals(data_, face_normals_, usable);
  closed_ = compute_edge_pseudo_normals(data_, face_normals_, edge_pseudo_normals_);

  // BVH over the usable triangles.
  triangle_order_ = std::move(usable);
  std::vector<Eigen::Vector3d> centroids(data_.triangles.size(), Eigen::Vector3d::Zero());
  for (std::int32_t t : triangle_order_) {
    const Eigen::Vector3i& tri = data_.triangles[static_cast<std::size_t>(t)];
    centroids[static_cast<std::size_t>(t)] =
        (data_.vertices[static_cast<std::size_t>(tri[0])] + data_.vertices[static_cast<std::size_t>(tri[1])] +
         data_.vertices[static_cast<std::size_t>(tri[2])]) /
        3.0;
  }
  nodes_.reserve(2 * triangle_order_.size() / kLeafTriangles + 2);
  build_node(0, static_cast<std::int32_t>(triangle_order_.size()), centroids);
  bounds_ = nodes_.front().box;
}

std::int32_t TriangleMesh::build_node(std::int32_t first, std::int32_t count, std::vector<Eigen::Vector3d>& centroids) {
  const auto node_index = static_cast<std::int32_t>(nodes_.size());
  nodes_.emplace_back();
  Aabb box;
  Aabb centroid_box;
  for (std::int32_t i = first; i < first + count; ++i) {
    const auto t = static_cast<std::size_t>(triangle_order_[static_cast<std::size_t>(i)]);
    for (int corner = 0; corner < 3; ++corner)
      box.expand(data_.vertices[static_cast<std::size_t>(data_.triangles[t][corner])]);
    centroid_box.expand(centroids[t]);
  }
  nodes_[static_cast<std::size_t>(node_index)].box = box;
  Eigen::Index axis = 0;
  const double spread = centroid_box.extent().maxCoeff(&axis);
  if (count <= kLeafTriangles || !(spread > 0.0)) {
    nodes_[static_cast<std::size_t>(node_index)].first = first;
    nodes_[static_cast<std::size_t>(node_index)].count = count;
    return node_index;
  }
  // Median split along the widest centroid axis (ties broken by index, so the tree is deterministic).
  const std::int32_t half = count / 2;
  auto begin = triangle_order_.begin() + first;
  std::nth_element(begin, begin + half, begin + count, [&](std::int32_t x, std::int32_t y) {
    const double cx = centroids[static_cast<std::size_t>(x)][axis];
    const double cy = centroids[static_cast<std::size_t>(y)][axis];
    return cx < cy || (cx == cy && x < y);
  });
  const std::int32_t left = build_node(first, half, centroids);
  const std::int32_t right = build_node(first + half, count - half, centroids);
  nodes_[static_cast<std::size_t>(node_index)].first = left;
  nodes_[static_cast<std::size_t>(node_index)].right = right;
  nodes_[static_cast<std::size_t>(node_index)].count = 0;
  return node_index;
}

// Closest point on a triangle with the Voronoi region it falls in (Ericson, Real-Time Collision Detection 5.1.5).
MeshClosestPoint TriangleMesh::closest_on_triangle(std::int32_t triangle, const Eigen::Vector3d& p) const {
  const Eigen::Vector3i& tri = data_.triangles[static_cast<std::size_t>(triangle)];
  const Eigen::Vector3d& a = data_.vertices[static_cast<std::size_t>(tri[0])];
  const Eigen::Vector3d& b = data_.vertices[static_cast<std::size_t>(tri[1])];
  const Eigen::Vector3d& c = data_.vertices[static_cast<std::size_t>(tri[2])];
  MeshClosestPoint result;
  result.triangle = triangle;
  const auto finish = [&](const Eigen::Vector3d& q, TriangleFeature feature) {
    result.point = q;
    result.feature = feature;
    result.squared_distance_m2 = (p - q).squaredNorm();
    return result;
  };
  const Eigen::Vector3d ab = b - a;
  const Eigen::Vector3d ac = c - a;
  const Eigen::Vector3d ap = p - a;
  const double d1 = ab.dot(ap);
  const double d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return finish(a, TriangleFeature::vertex0);
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp);
  const double d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return finish(b, TriangleFeature::vertex1);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return finish(a + (d1 / (d1 - d3)) * ab, TriangleFeature::edge01);
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp);
  const double d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return finish(c, TriangleFeature::vertex2);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return finish(a + (d2 / (d2 - d6)) * ac, TriangleFeature::edge20);
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return finish(b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b), TriangleFeature::edge12);
  const double denominator = 1.0 / (va + vb + vc);
  return finish(a + ab * (vb * denominator) + ac * (vc * denominator), TriangleFeature::face);
}

std::optional<MeshClosestPoint> TriangleMesh::closest_point(const Eigen::Vector3d& point, double max_distance_m) const {
  double best_squared = max_distance_m == std::numeric_limits<double>::infinity()
                            ? std::numeric_limits<double>::infinity()
                            : max_distance_m * max_distance_m;
  if (bounds_.squared_distance(point) > best_squared) return std::nullopt;
  std::optional<MeshClosestPoint> best;
  // Depth-first, nearer child first; a fixed-size stack suffices (median split keeps depth ~log2(n)).
  std::array<std::int32_t, 128> stack{};
  std::size_t stack_size = 0;
  stack[stack_size++] = 0;
  while (stack_size > 0) {
    const BvhNode& node = nodes_[static_cast<std::size_t>(stack[--stack_size])];
    if (node.box.squared_distance(point) > best_squared) continue;
    if (node.count > 0) {
      for (std::int32_t i = node.first; i < node.first + node.count; ++i) {
        const MeshClosestPoint candidate = closest_on_triangle(triangle_order_[static_cast<std::size_t>(i)], point);
        if (candidate.squared_distance_m2 <= best_squared &&
            (!best || candidate.squared_distance_m2 < best->squared_distance_m2)) {
          best_squared = candidate.squared_distance_m2;
          best = candidate;
        }
      }
      continue;
    }
    const double left_distance = nodes_[static_cast<std::size_t>(node.first)].box.squared_distance(point);
    const double right_distance = nodes_[static_cast<std::size_t>(node.right)].box.squared_distance(point);
    // Push the farther child first so the nearer one is visited next.
    if (left_distance <= right_distance) {
      if (right_distance <= best_squared) stack[stack_size++] = node.right;
      if (left_distance <= best_squared) stack[stack_size++] = node.first;
    } else {
      if (left_distance <= best_squared) stack[stack_size++] = node.first;
      if (right_distance <= best_squared) stack[stack_size++] = node.right;
    }
  }
  return best;
}

MeshClosestPoint TriangleMesh::closest_point_brute_force(const Eigen::Vector3d& point) const {
  MeshClosestPoint best;
  best.squared_distance_m2 = std::numeric_limits<double>::infinity();
  for (std::int32_t t : triangle_order_) {
    const MeshClosestPoint candidate = closest_on_triangle(t, point);
    if (candidate.squared_distance_m2 < best.squared_distance_m2) best = candidate;
  }
  return best;
}

Eigen::Vector3d TriangleMesh::pseudo_normal(const MeshClosestPoint& closest) const {
  const auto t = static_cast<std::size_t>(closest.triangle);
  const Eigen::Vector3i& tri = data_.triangles[t];
  switch (closest.feature) {
    case TriangleFeature::face:
      return face_normals_[t];
    case TriangleFeature::edge01:
      return edge_pseudo_normals_[t][0];
    case TriangleFeature::edge12:
      return edge_pseudo_normals_[t][1];
    case TriangleFeature::edge20:
      return edge_pseudo_normals_[t][2];
    case TriangleFeature::vertex0:
      return vertex_pseudo_normals_[static_cast<std::size_t>(tri[0])];
    case TriangleFeature::vertex1:
      return vertex_pseudo_normals_[static_cast<std::size_t>(tri[1])];
    case TriangleFeature::vertex2:
      return vertex_pseudo_normals_[static_cast<std::size_t>(tri[2])];
  }
  return face_normals_[t];
}

double TriangleMesh::signed_distance(const Eigen::Vector3d& point) const {
  if (!closed_) throw Error("triangle mesh: signed distance needs a closed, consistently oriented mesh");
  const MeshClosestPoint closest = *closest_point(point);
  const double distance = std::sqrt(closest.squared_distance_m2);
  return (point - closest.point).dot(pseudo_normal(closest)) < 0.0 ? -distance : distance;
}

double TriangleMesh::winding_number(const Eigen::Vector3d& point) const {
  // Sum of signed solid angles (Van Oosterom & Strackee 1983), divided by 4 pi.
  double total = 0.0;
  for (const Eigen::Vector3i& tri : data_.triangles) {
    const Eigen::Vector3d a = data_.vertices[static_cast<std::size_t>(tri[0])] - point;
    const Eigen::Vector3d b = data_.vertices[static_cast<std::size_t>(tri[1])] - point;
    const Eigen::Vector3d c = data_.vertices[static_cast<std::size_t>(tri[2])] - point;
    const double la = a.norm();
    const double lb = b.norm();
    const double lc = c.norm();
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2.0 * std::atan2(numerator, denominator);
  }
  return total / (4.0 * std::numbers::pi);
}

bool TriangleMesh::contains(const Eigen::Vector3d& point) const {
  if (!closed_) return winding_number(point) >= 0.5;
  const MeshClosestPoint closest = *closest_point(point);
  return (point - closest.point).dot(pseudo_normal(closest)) < 0.0;
}

std::optional<MeshRayHit> TriangleMesh::ray_cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                                 double max_t_m) const {
  const Eigen::Vector3d inverse_direction = direction.cwiseInverse();
  std::optional<MeshRayHit> best;
  double best_t = max_t_m;
  std::array<std::int32_t, 128> stack{};
  std::size_t stack_size = 0;
  stack[stack_size++] = 0;
  while (stack_size > 0) {
    const BvhNode& node = nodes_[static_cast<std::size_t>(stack[--stack_size])];
    if (ray_box_entry(node.box, origin, inverse_direction, best_t) == std::numeric_limits<double>::infinity()) continue;
    if (node.count == 0) {
      stack[stack_size++] = node.right;
      stack[stack_size++] = node.first;
      continue;
    }
    for (std::int32_t i = node.first; i < node.first + node.count; ++i) {
      // Moeller-Trumbore, both faces; a relative tolerance on the barycentrics keeps rays through shared edges from
      // slipping between the two triangles.
      const std::int32_t t = triangle_order_[static_cast<std::size_t>(i)];
      const Eigen::Vector3i& tri = data_.triangles[static_cast<std::size_t>(t)];
      const Eigen::Vector3d& a = data_.vertices[static_cast<std::size_t>(tri[0])];
      const Eigen::Vector3d e1 = data_.vertices[static_cast<std::size_t>(tri[1])] - a;
      const Eigen::Vector3d e2 = data_.vertices[static_cast<std::size_t>(tri[2])] - a;
      const Eigen::Vector3d pvec = direction.cross(e2);
      const double determinant = e1.dot(pvec);
      if (std::abs(determinant) < 1e-300) continue;
      const double inverse_determinant = 1.0 / determinant;
      const Eigen::Vector3d tvec = origin - a;
      const double u = tvec.dot(pvec) * inverse_determinant;
      constexpr double kEdgeTolerance = 1e-12;
      if (u < -kEdgeTolerance || u > 1.0 + kEdgeTolerance) continue;
      const Eigen::Vector3d qvec = tvec.cross(e1);
      const double v = direction.dot(qvec) * inverse_determinant;
      if (v < -kEdgeTolerance || u + v > 1.0 + kEdgeTolerance) continue;
      const double hit_t = e2.dot(qvec) * inverse_determinant;
      if (hit_t < 0.0 || hit_t > best_t) continue;
      if (best && hit_t == best_t && t > best->triangle) continue;  // deterministic tie-break
      best_t = hit_t;
      best = MeshRayHit{hit_t, t, origin + hit_t * direction, face_normals_[static_cast<std::size_t>(t)]};
    }
  }
  return best;
}

bool TriangleMesh::contains_by_rays(const Eigen::Vector3d& point) const {
  if (!bounds_.contains(point)) return false;
  // Generic directions (no relation to the axes or to each other), so a grazing hit on one rarely repeats.
  static const std::array<Eigen::Vector3d, 3> directions = {Eigen::Vector3d(0.5773, 0.6120, 0.5403).normalized(),
                                                            Eigen::Vector3d(-0.7071, 0.1234, -0.6963).normalized(),
                                                            Eigen::Vector3d(0.2111, -0.9437, 0.2547).normalized()};
  const double reach = 2.0 * bounds_.extent().norm() + 1.0;
  int inside_votes = 0;
  for (std::size_t r = 0; r < directions.size(); ++r) {
    const std::optional<MeshRayHit> hit = ray_cast(point, directions[r], reach);
    inside_votes += hit && hit->face_normal.dot(directions[r]) > 0.0;  // leaving the solid
    const int outside_votes = static_cast<int>(r + 1) - inside_votes;
    if (inside_votes >= 2) return true;
    if (outside_votes >= 2) return false;
  }
  return inside_votes >= 2;
}
}  // namespace eti::geometry
