// Convex hull of a point cloud by incremental insertion with horizon edges (the core of Quickhull without conflict
// lists: O(points x faces), ample for collision hulls of a few thousand points).
// Why not Bullet's btConvexHullComputer: it would be the better-kept exact-arithmetic choice, but eti_geometry links
// only eti_common + Eigen, and Bullet's hull returns an edge structure that would still need faces, planes and a
// closed mesh built from it; this small, tested implementation gives all three directly.
#include "eti/geometry/convex_hull.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "eti/common/error.hpp"

namespace eti::geometry {
namespace {
struct HullFace {
  std::array<std::int32_t, 3> v;
  Eigen::Vector3d normal;
  double offset;
  bool alive = true;
};

HullFace make_face(const std::vector<Eigen::Vector3d>& points, std::int32_t a, std::int32_t b, std::int32_t c) {
  const Eigen::Vector3d& pa = points[static_cast<std::size_t>(a)];
  Eigen::Vector3d normal = (points[static_cast<std::size_t>(b)] - pa).cross(points[static_cast<std::size_t>(c)] - pa);
  const double length = normal.norm();
  if (length > 0.0) normal /= length;
  return {{a, b, c}, normal, normal.dot(pa), true};
}
}  // namespace

ConvexHull::ConvexHull(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles,
                       std::vector<FacePlane> planes)
    : vertices_(std::move(vertices)), triangles_(std::move(triangles)), planes_(std::move(planes)) {
  if (planes_.empty()) throw Error("convex hull: no face planes");
  surface_ = TriangleMesh::build(MeshData{vertices_, triangles_, {}});
  if (!surface_->is_closed()) throw Error("convex hull: the hull surface is not closed");
}

double ConvexHull::plane_distance(const Eigen::Vector3d& point, std::size_t* plane_index) const {
  double best = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < planes_.size(); ++i) {
    const double distance = planes_[i].normal.dot(point) - planes_[i].offset_m;
    if (distance > best) {
      best = distance;
      if (plane_index) *plane_index = i;
    }
  }
  return best;
}

namespace {
// The points, checked finite, and the hull's tolerance (1e-9 of their extent unless given).
double checked_tolerance(std::span<const Eigen::Vector3d> points, double tolerance_m) {
  if (points.size() < 4) throw Error("convex hull: needs at least 4 points, got " + std::to_string(points.size()));
  Aabb box;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) throw Error("convex hull: point " + std::to_string(i) + " is not finite");
    box.expand(points[i]);
  }
  const double size = box.extent().maxCoeff();
  const double tolerance = tolerance_m >= 0.0 ? tolerance_m : 1e-9 * size;
  if (!(size > tolerance)) throw Error("convex hull: all points coincide");
  return tolerance;
}

// The point farthest by `distance` (the first of equals) and that distance.
template <typename Distance>
std::pair<std::size_t, double> farthest(const std::vector<Eigen::Vector3d>& points, std::size_t fallback,
                                        Distance distance) {
  std::size_t best_index = fallback;
  double best = -1.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double d = distance(points[i]);
    if (d > best) {
      best = d;
      best_index = i;
    }
  }
  return {best_index, best};
}

// The initial tetrahedron: the farthest pair among the axis extremes, then the farthest from their line, then the
// farthest from their plane; its four faces outward.
std::pair<std::array<std::size_t, 4>, std::vector<HullFace>> initial_tetrahedron(
    const std::vector<Eigen::Vector3d>& points, double tolerance) {
  std::array<std::size_t, 6> extremes{};
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int axis = 0; axis < 3; ++axis) {
      if (points[i][axis] < points[extremes[2 * axis]][axis]) extremes[2 * axis] = i;
      if (points[i][axis] > points[extremes[2 * axis + 1]][axis]) extremes[2 * axis + 1] = i;
    }
  std::size_t i0 = extremes[0], i1 = extremes[1];
  for (std::size_t a = 0; a < 6; ++a)
    for (std::size_t b = a + 1; b < 6; ++b)
      if ((points[extremes[a]] - points[extremes[b]]).squaredNorm() > (points[i0] - points[i1]).squaredNorm()) {
        i0 = extremes[a];
        i1 = extremes[b];
      }
  const Eigen::Vector3d axis_direction = (points[i1] - points[i0]).normalized();
  const auto [i2, line_gap] =
      farthest(points, i0, [&](const Eigen::Vector3d& q) { return (q - points[i0]).cross(axis_direction).norm(); });
  if (line_gap <= tolerance) throw Error("convex hull: all points are collinear");
  const Eigen::Vector3d base_normal = (points[i1] - points[i0]).cross(points[i2] - points[i0]).normalized();
  const auto [i3, plane_gap] =
      farthest(points, i0, [&](const Eigen::Vector3d& q) { return std::abs(base_normal.dot(q - points[i0])); });
  if (plane_gap <= tolerance) throw Error("convex hull: all points are coplanar");

  const auto a = static_cast<std::int32_t>(i0), b = static_cast<std::int32_t>(i1), c = static_cast<std::int32_t>(i2),
             d = static_cast<std::int32_t>(i3);
  std::vector<HullFace> faces;
  if (base_normal.dot(points[i3] - points[i0]) < 0.0) {  // d below abc: abc faces outward
    faces = {make_face(points, a, b, c), make_face(points, a, d, b), make_face(points, b, d, c),
             make_face(points, c, d, a)};
  } else {
    faces = {make_face(points, a, c, b), make_face(points, a, b, d), make_face(points, b, c, d),
             make_face(points, c, a, d)};
  }
  return {{i0, i1, i2, i3}, std::move(faces)};
}

// Adds point p: the faces it sees go, and the horizon (directed edges of visible faces whose reverse is not on a
// visible face) is joined to it.
void add_to_hull(const std::vector<Eigen::Vector3d>& points, std::size_t p, double tolerance,
                 std::vector<HullFace>& faces) {
  std::vector<std::size_t> visible;
  for (std::size_t f = 0; f < faces.size(); ++f)
    if (faces[f].alive && faces[f].normal.dot(points[p]) - faces[f].offset > tolerance) visible.push_back(f);
  if (visible.empty()) return;  // inside or on the current hull
  std::map<std::pair<std::int32_t, std::int32_t>, int> visible_edges;
  for (std::size_t f : visible)
    for (int e = 0; e < 3; ++e) ++visible_edges[{faces[f].v[e], faces[f].v[(e + 1) % 3]}];
  std::vector<std::pair<std::int32_t, std::int32_t>> horizon;
  for (std::size_t f : visible) {
    faces[f].alive = false;
    for (int e = 0; e < 3; ++e) {
      const std::int32_t from = faces[f].v[e];
      const std::int32_t to = faces[f].v[(e + 1) % 3];
      if (!visible_edges.contains({to, from})) horizon.emplace_back(from, to);
    }
  }
  for (const auto& [from, to] : horizon) faces.push_back(make_face(points, from, to, static_cast<std::int32_t>(p)));
  std::erase_if(faces, [](const HullFace& face) { return !face.alive; });
}
}  // namespace

std::shared_ptr<const ConvexHull> ConvexHull::build(std::span<const Eigen::Vector3d> input, double tolerance_m) {
  const double tolerance = checked_tolerance(input, tolerance_m);
  const std::vector<Eigen::Vector3d> points(input.begin(), input.end());
  auto [corners, faces] = initial_tetrahedron(points, tolerance);
  for (std::size_t p = 0; p < points.size(); ++p)
    if (std::find(corners.begin(), corners.end(), p) == corners.end()) add_to_hull(points, p, tolerance, faces);

  // Compact the vertex set and deduplicate coplanar face planes.
  std::vector<std::int32_t> remap(points.size(), -1);
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<FacePlane> planes;
  for (const HullFace& face : faces) {
    Eigen::Vector3i triangle;
    for (int corner = 0; corner < 3; ++corner) {
      const auto original = static_cast<std::size_t>(face.v[static_cast<std::size_t>(corner)]);
      if (remap[original] < 0) {
        remap[original] = static_cast<std::int32_t>(vertices.size());
        vertices.push_back(points[original]);
      }
      triangle[corner] = remap[original];
    }
    triangles.push_back(triangle);
    const bool duplicate = std::any_of(planes.begin(), planes.end(), [&](const FacePlane& plane) {
      return plane.normal.dot(face.normal) > 1.0 - 1e-12 && std::abs(plane.offset_m - face.offset) <= tolerance;
    });
    if (!duplicate && face.normal.squaredNorm() > 0.5) planes.push_back({face.normal, face.offset});
  }
  return std::make_shared<const ConvexHull>(std::move(vertices), std::move(triangles), std::move(planes));
}
}  // namespace eti::geometry
