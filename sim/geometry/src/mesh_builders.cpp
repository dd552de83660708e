// Procedural closed meshes. Surfaces of revolution and tubes share one assembler: a start pole, rings of equal size
// whose parameter runs counter-clockwise about the local axis, and an end pole; that fixes outward orientation.
#include "eti/geometry/mesh_builders.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <numbers>
#include <string>

#include "eti/common/error.hpp"

namespace eti::geometry {
namespace {
using Vector3 = Eigen::Vector3d;

void require(bool condition, const std::string& message) {
  if (!condition) throw Error(message);
}

// Rings run along the axis from the start pole to the end pole; ring k vertex j is at angle 2 pi j / n about the
// axis, counter-clockwise when seen from the end pole's side (right-handed about the axis direction).
MeshData assemble_rings(const Vector3& start_pole, const std::vector<std::vector<Vector3>>& rings,
                        const Vector3& end_pole) {
  MeshData mesh;
  const auto segments = static_cast<std::int32_t>(rings.front().size());
  mesh.vertices.push_back(start_pole);
  for (const auto& ring : rings) mesh.vertices.insert(mesh.vertices.end(), ring.begin(), ring.end());
  const auto end_index = static_cast<std::int32_t>(mesh.vertices.size());
  mesh.vertices.push_back(end_pole);
  const auto ring_vertex = [&](std::size_t ring, std::int32_t j) {
    return 1 + static_cast<std::int32_t>(ring) * segments + (j % segments);
  };
  for (std::int32_t j = 0; j < segments; ++j) mesh.triangles.emplace_back(0, ring_vertex(0, j + 1), ring_vertex(0, j));
  for (std::size_t k = 0; k + 1 < rings.size(); ++k)
    for (std::int32_t j = 0; j < segments; ++j) {
      mesh.triangles.emplace_back(ring_vertex(k, j), ring_vertex(k, j + 1), ring_vertex(k + 1, j));
      mesh.triangles.emplace_back(ring_vertex(k, j + 1), ring_vertex(k + 1, j + 1), ring_vertex(k + 1, j));
    }
  const std::size_t last = rings.size() - 1;
  for (std::int32_t j = 0; j < segments; ++j)
    mesh.triangles.emplace_back(ring_vertex(last, j), ring_vertex(last, j + 1), end_index);
  return mesh;
}

// Surface of revolution about local x: profile (axial position, radius > 0) between poles at the given positions.
MeshData make_lathe(double start_pole_x, const std::vector<Eigen::Vector2d>& profile, double end_pole_x, int segments) {
  std::vector<std::vector<Vector3>> rings;
  for (const Eigen::Vector2d& point : profile) {
    std::vector<Vector3> ring;
    for (int j = 0; j < segments; ++j) {
      const double angle = 2.0 * std::numbers::pi * j / segments;
      ring.emplace_back(point.x(), point.y() * std::cos(angle), point.y() * std::sin(angle));
    }
    rings.push_back(std::move(ring));
  }
  return assemble_rings(Vector3(start_pole_x, 0, 0), rings, Vector3(end_pole_x, 0, 0));
}
}  // namespace

MeshData make_box_mesh(const Eigen::Vector3d& half_extents_m, int cells_per_edge) {
  require(half_extents_m.allFinite() && (half_extents_m.array() > 0.0).all(), "box mesh: half extents must be > 0");
  require(cells_per_edge >= 1, "box mesh: cells per edge must be >= 1");
  MeshData mesh;
  // Shared edge vertices are welded by exact coordinates: every face computes them with the same expression.
  std::map<std::array<double, 3>, std::int32_t> index_of;
  const auto coordinate = [&](int axis, int i) {
    return i == cells_per_edge ? half_extents_m[axis]
                               : -half_extents_m[axis] + 2.0 * half_extents_m[axis] * i / cells_per_edge;
  };
  const auto vertex = [&](int normal_axis, double side, int i, int j) {
    const int u = (normal_axis + 1) % 3;
    const int v = (normal_axis + 2) % 3;
    Vector3 p;
    p[normal_axis] = side * half_extents_m[normal_axis];
    p[u] = coordinate(u, i);
    p[v] = coordinate(v, j);
    const std::array<double, 3> key{p.x(), p.y(), p.z()};
    const auto [it, inserted] = index_of.try_emplace(key, static_cast<std::int32_t>(mesh.vertices.size()));
    if (inserted) mesh.vertices.push_back(p);
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis)
    for (double side : {-1.0, 1.0})
      for (int i = 0; i < cells_per_edge; ++i)
        for (int j = 0; j < cells_per_edge; ++j) {
          // (u, v, axis) is right-handed, so (i,j) -> (i+1,j) -> (i+1,j+1) is counter-clockwise seen from +axis.
          const std::int32_t a = vertex(axis, side, i, j), b = vertex(axis, side, i + 1, j),
                             c = vertex(axis, side, i + 1, j + 1), d = vertex(axis, side, i, j + 1);
          if (side > 0) {
            mesh.triangles.emplace_back(a, b, c);
            mesh.triangles.emplace_back(a, c, d);
          } else {
            mesh.triangles.emplace_back(a, c, b);
            mesh.triangles.emplace_back(a, d, c);
          }
        }
  return mesh;
}

MeshData make_icosphere(double radius_m, int subdivisions) {
  require(radius_m > 0.0 && std::isfinite(radius_m), "icosphere: radius must be > 0");
  require(subdivisions >= 0 && subdivisions <= 8, "icosphere: subdivisions must be in [0, 8]");
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  MeshData mesh;
  mesh.vertices = {{-1, phi, 0},  {1, phi, 0},  {-1, -phi, 0}, {1, -phi, 0}, {0, -1, phi},  {0, 1, phi},
                   {0, -1, -phi}, {0, 1, -phi}, {phi, 0, -1},  {phi, 0, 1},  {-phi, 0, -1}, {-phi, 0, 1}};
  mesh.triangles = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                    {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                    {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (Vector3& v : mesh.vertices) v.normalize();
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<std::int32_t, std::int32_t>, std::int32_t> midpoint_of;
    const auto midpoint = [&](std::int32_t a, std::int32_t b) {
      const auto key = std::minmax(a, b);
      const auto [it, inserted] = midpoint_of.try_emplace(key, static_cast<std::int32_t>(mesh.vertices.size()));
      if (inserted)
        mesh.vertices.push_back(
            (mesh.vertices[static_cast<std::size_t>(a)] + mesh.vertices[static_cast<std::size_t>(b)]).normalized());
      return it->second;
    };
    std::vector<Eigen::Vector3i> finer;
    finer.reserve(4 * mesh.triangles.size());
    for (const Eigen::Vector3i& t : mesh.triangles) {
      const std::int32_t ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
      finer.emplace_back(t[0], ab, ca);
      finer.emplace_back(t[1], bc, ab);
      finer.emplace_back(t[2], ca, bc);
      finer.emplace_back(ab, bc, ca);
    }
    mesh.triangles = std::move(finer);
  }
  for (Vector3& v : mesh.vertices) v *= radius_m;
  return mesh;
}

MeshData make_uv_sphere(double radius_m, int segments, int rings) {
  require(radius_m > 0.0 && std::isfinite(radius_m), "uv sphere: radius must be > 0");
  require(segments >= 3 && rings >= 2, "uv sphere: needs segments >= 3 and rings >= 2");
  std::vector<Eigen::Vector2d> profile;
  for (int k = 1; k < rings; ++k) {
    const double polar = std::numbers::pi * k / rings;
    profile.emplace_back(-radius_m * std::cos(polar), radius_m * std::sin(polar));
  }
  MeshData mesh = make_lathe(-radius_m, profile, radius_m, segments);
  // Cyclic axis permutation (a rotation, so orientation is kept): the lathe axis x becomes y.
  for (Vector3& v : mesh.vertices) v = Vector3(v.z(), v.x(), v.y());
  return mesh;
}

MeshData make_capsule_mesh(double radius_m, double half_length_m, int segments, int cap_rings) {
  require(radius_m > 0.0 && std::isfinite(radius_m), "capsule mesh: radius must be > 0");
  require(half_length_m >= 0.0 && std::isfinite(half_length_m), "capsule mesh: half length must be >= 0");
  require(segments >= 3 && cap_rings >= 1, "capsule mesh: needs segments >= 3 and cap_rings >= 1");
  std::vector<Eigen::Vector2d> profile;
  for (int k = 1; k <= cap_rings; ++k) {  // left cap, from the pole to the equator
    const double angle = std::numbers::pi - 0.5 * std::numbers::pi * k / cap_rings;
    profile.emplace_back(-half_length_m + radius_m * std::cos(angle), radius_m * std::sin(angle));
  }
  for (int k = half_length_m > 0.0 ? 0 : 1; k < cap_rings; ++k) {  // right cap, from the equator to the pole
    const double angle = 0.5 * std::numbers::pi - 0.5 * std::numbers::pi * k / cap_rings;
    profile.emplace_back(half_length_m + radius_m * std::cos(angle), radius_m * std::sin(angle));
  }
  return make_lathe(-half_length_m - radius_m, profile, half_length_m + radius_m, segments);
}

MeshData make_cylinder_mesh(double radius_m, double half_length_m, int segments) {
  require(radius_m > 0.0 && std::isfinite(radius_m), "cylinder mesh: radius must be > 0");
  require(half_length_m > 0.0 && std::isfinite(half_length_m), "cylinder mesh: half length must be > 0");
  require(segments >= 3, "cylinder mesh: needs segments >= 3");
  return make_lathe(-half_length_m, {{-half_length_m, radius_m}, {half_length_m, radius_m}}, half_length_m, segments);
}

MeshData make_tube_mesh(std::span<const Eigen::Vector3d> polyline_m, double radius_m, int segments) {
  require(polyline_m.size() >= 2, "tube mesh: the polyline needs at least 2 points");
  require(radius_m > 0.0 && std::isfinite(radius_m), "tube mesh: radius must be > 0");
  require(segments >= 3, "tube mesh: needs segments >= 3");
  std::vector<Vector3> tangents;
  for (std::size_t i = 0; i + 1 < polyline_m.size(); ++i) {
    require(polyline_m[i].allFinite() && polyline_m[i + 1].allFinite(), "tube mesh: polyline point is not finite");
    const Vector3 step = polyline_m[i + 1] - polyline_m[i];
    require(step.norm() > 0.0, "tube mesh: polyline segment " + std::to_string(i) + " has zero length");
    tangents.push_back(step.normalized());
    if (i > 0)
      require(tangents[i - 1].dot(tangents[i]) > -0.5,
              "tube mesh: the polyline turns by more than 120 degrees at point " + std::to_string(i));
  }
  // Rotation-minimizing frame: start from any normal, carry it along by the smallest rotation between tangents.
  Vector3 u = tangents.front().unitOrthogonal();
  std::vector<std::vector<Vector3>> rings;
  for (std::size_t i = 0; i < polyline_m.size(); ++i) {
    const Vector3& axis = i == 0 ? tangents.front() : tangents[i - 1];  // the incoming segment's direction
    const Vector3 v = axis.cross(u);
    std::vector<Vector3> ring;
    const bool joint = i > 0 && i + 1 < polyline_m.size();
    const Vector3 mitre = joint ? Vector3((tangents[i - 1] + tangents[i]).normalized()) : axis;
    for (int j = 0; j < segments; ++j) {
      const double angle = 2.0 * std::numbers::pi * j / segments;
      const Vector3 offset = radius_m * (std::cos(angle) * u + std::sin(angle) * v);
      // At a joint, slide the circle along the incoming axis onto the bisecting plane: both cylinders meet there.
      ring.push_back(polyline_m[i] + offset - axis * (offset.dot(mitre) / axis.dot(mitre)));
    }
    rings.push_back(std::move(ring));
    if (joint) u = Eigen::Quaterniond::FromTwoVectors(tangents[i - 1], tangents[i]) * u;
  }
  return assemble_rings(polyline_m.front(), rings, polyline_m.back());
}

void transform_mesh(MeshData& mesh, const Pose& pose) {
  for (Vector3& v : mesh.vertices) v = pose.apply(v);
}

void append_mesh(MeshData& mesh, const MeshData& other) {
  const auto shift = static_cast<std::int32_t>(mesh.vertices.size());
  const bool labelled = !mesh.triangle_labels.empty() || !other.triangle_labels.empty();
  if (labelled) {
    mesh.triangle_labels.resize(mesh.triangles.size(), -1);
    if (other.triangle_labels.empty())
      mesh.triangle_labels.insert(mesh.triangle_labels.end(), other.triangles.size(), -1);
    else
      mesh.triangle_labels.insert(mesh.triangle_labels.end(), other.triangle_labels.begin(),
                                  other.triangle_labels.end());
  }
  mesh.vertices.insert(mesh.vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const Eigen::Vector3i& t : other.triangles) mesh.triangles.push_back(t + Eigen::Vector3i::Constant(shift));
}

void flip_orientation(MeshData& mesh) {
  for (Eigen::Vector3i& t : mesh.triangles) std::swap(t[1], t[2]);
}

std::vector<Eigen::Vector3d> vertex_normals(const MeshData& mesh) {
  std::vector<Vector3> normals(mesh.vertices.size(), Vector3::Zero());
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Vector3& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Vector3 area_normal = (mesh.vertices[static_cast<std::size_t>(t[1])] - a)
                                    .cross(mesh.vertices[static_cast<std::size_t>(t[2])] - a);  // 2 x area
    for (int corner = 0; corner < 3; ++corner) normals[static_cast<std::size_t>(t[corner])] += area_normal;
  }
  for (Vector3& n : normals)
    if (n.squaredNorm() > 0.0) n.normalize();
  return normals;
}
}  // namespace eti::geometry
