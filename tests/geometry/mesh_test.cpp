// Procedural meshes (watertight, outward, analytic volumes), the mesh check, BVH closest points against brute force,
// and mesh signed distance / winding number against the analytic sphere.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/geometry/mesh_check.hpp"
#include "random_points.hpp"

namespace eti::geometry {
namespace {
using Vector3 = Eigen::Vector3d;
constexpr double pi = std::numbers::pi;

// Area of a regular n-gon inscribed in a circle of radius r.
double polygon_area(double r, int n) { return 0.5 * n * r * r * std::sin(2 * pi / n); }

void expect_watertight(const MeshData& mesh, double expected_volume, double relative_tolerance) {
  const MeshCheck check = check_mesh(mesh);
  EXPECT_EQ(check.boundary_edges, 0u);
  EXPECT_EQ(check.non_manifold_edges, 0u);
  EXPECT_EQ(check.misoriented_edges, 0u);
  EXPECT_EQ(check.degenerate_triangles, 0u);
  EXPECT_TRUE(check.watertight());
  EXPECT_NEAR(check.volume_m3, expected_volume, relative_tolerance * expected_volume);
  EXPECT_TRUE(TriangleMesh(mesh).is_closed());
}

TEST(MeshBuilders, BoxIsWatertightWithExactVolume) {
  const Vector3 half(0.3, 0.5, 0.7);
  for (int cells : {1, 4}) {
    const MeshData mesh = make_box_mesh(half, cells);
    EXPECT_EQ(mesh.triangles.size(), static_cast<std::size_t>(12 * cells * cells));
    EXPECT_EQ(mesh.vertices.size(), static_cast<std::size_t>(6 * cells * cells + 2));  // Euler: V = F/2 + 2
    expect_watertight(mesh, 8 * half.prod(), 1e-14);
    EXPECT_NEAR(check_mesh(mesh).area_m2, 8 * (half.x() * half.y() + half.y() * half.z() + half.z() * half.x()), 1e-14);
  }
}

TEST(MeshBuilders, CylinderIsAnExactPrism) {
  const MeshData mesh = make_cylinder_mesh(0.2, 0.5, 24);
  expect_watertight(mesh, polygon_area(0.2, 24) * 1.0, 1e-13);
}

TEST(MeshBuilders, SpheresConvergeToTheAnalyticVolume) {
  const double sphere = 4.0 / 3.0 * pi * 0.125;
  // Inscribed polyhedra: the volume deficit shrinks with the square of the edge length.
  expect_watertight(make_icosphere(0.5, 3), sphere, 1.2e-2);
  expect_watertight(make_icosphere(0.5, 5), sphere, 8e-4);
  expect_watertight(make_uv_sphere(0.5, 64, 32), sphere, 5e-3);
  EXPECT_EQ(make_icosphere(0.5, 2).triangles.size(), 320u);
  EXPECT_LT(check_mesh(make_icosphere(0.5, 5)).volume_m3, sphere);
}

TEST(MeshBuilders, CapsuleVolumeApproachesCylinderPlusSphere) {
  const double r = 0.1, half = 0.4;
  const double exact = pi * r * r * 2 * half + 4.0 / 3.0 * pi * r * r * r;
  expect_watertight(make_capsule_mesh(r, half, 64, 16), exact, 4e-3);
  expect_watertight(make_capsule_mesh(r, 0.0, 32, 8), 4.0 / 3.0 * pi * r * r * r, 2.5e-2);  // a sphere
}

TEST(MeshBuilders, TubeVolumeIsPolygonAreaTimesCenterlineLength) {
  // Mitred joints cut each piece through its axis, so the volume is exactly A * L (no self-intersection here).
  const std::vector<Vector3> straight = {{0, 0, 0}, {0.3, 0, 0}, {0.7, 0, 0}};
  expect_watertight(make_tube_mesh(straight, 0.05, 16), polygon_area(0.05, 16) * 0.7, 1e-12);
  std::vector<Vector3> bent;
  double length = 0.0;
  for (int i = 0; i <= 20; ++i) {  // quarter circle of radius 0.5 (the ETT's curve), tube radius 0.02
    const double angle = 0.5 * pi * i / 20;
    bent.emplace_back(0.5 * std::sin(angle), 0.5 * (1 - std::cos(angle)), 0.1 * i / 20.0);
    if (i > 0) length += (bent[static_cast<std::size_t>(i)] - bent[static_cast<std::size_t>(i - 1)]).norm();
  }
  expect_watertight(make_tube_mesh(bent, 0.02, 12), polygon_area(0.02, 12) * length, 1e-10);
  EXPECT_THROW(make_tube_mesh(std::vector<Vector3>{{0, 0, 0}, {1, 0, 0}, {0, 0, 0}}, 0.1, 8), Error);
}

TEST(MeshCheck, FindsHolesFlipsAndNonManifoldEdges) {
  MeshData mesh = make_box_mesh(Vector3::Constant(0.5), 2);
  MeshData holed = mesh;
  holed.triangles.pop_back();
  EXPECT_EQ(check_mesh(holed).boundary_edges, 3u);
  EXPECT_FALSE(TriangleMesh(holed).is_closed());
  MeshData flipped_one = mesh;
  std::swap(flipped_one.triangles[0][1], flipped_one.triangles[0][2]);
  EXPECT_EQ(check_mesh(flipped_one).misoriented_edges, 3u);
  MeshData inverted = mesh;
  flip_orientation(inverted);
  EXPECT_NEAR(check_mesh(inverted).volume_m3, -1.0, 1e-14);
  EXPECT_FALSE(check_mesh(inverted).watertight());
  MeshData doubled = mesh;
  doubled.triangles.push_back(mesh.triangles[0]);
  EXPECT_EQ(check_mesh(doubled).non_manifold_edges, 3u);
  MeshData bad = mesh;
  bad.triangles[0][0] = 1000;
  EXPECT_THROW(check_mesh(bad), Error);
  EXPECT_THROW(TriangleMesh{bad}, Error);
}

TEST(TriangleMeshBvh, ClosestPointEqualsBruteForce) {
  std::vector<Vector3> curve;
  for (int i = 0; i <= 40; ++i) curve.emplace_back(0.02 * i, 0.3 * std::sin(0.15 * i), 0.1 * std::cos(0.1 * i));
  MeshData meshes[] = {make_icosphere(0.5, 4), make_tube_mesh(curve, 0.03, 16), make_box_mesh(Vector3(1, 2, 3), 5)};
  testing::Random random(21);
  for (MeshData& data : meshes) {
    const TriangleMesh mesh(std::move(data));
    EXPECT_GT(mesh.bvh_node_count(), mesh.triangle_count() / 4);
    const Aabb box = mesh.bounds().inflated(0.5);
    double worst = 0.0;
    for (int q = 0; q < 1500; ++q) {
      const Vector3 p = random.in_box(box.min, box.max);
      const auto fast = mesh.closest_point(p);
      const MeshClosestPoint slow = mesh.closest_point_brute_force(p);
      ASSERT_TRUE(fast);
      worst = std::max(worst, std::abs(std::sqrt(fast->squared_distance_m2) - std::sqrt(slow.squared_distance_m2)));
      // A bound just above the true distance still finds it; just below finds nothing.
      const double d = std::sqrt(slow.squared_distance_m2);
      EXPECT_TRUE(mesh.closest_point(p, d * (1 + 1e-9) + 1e-15));
      if (d > 1e-9) {
        EXPECT_FALSE(mesh.closest_point(p, d * (1 - 1e-9)));
      }
    }
    EXPECT_LT(worst, 1e-15);
  }
}

TEST(TriangleMeshDistance, IcosphereSignedDistanceMatchesSphereWithinTessellationError) {
  const double radius = 0.5;
  const TriangleMesh mesh(make_icosphere(radius, 4));
  // The surface lies between the inscribed sphere (nearest face plane) and the circumscribed one (the vertices), so
  // both distance functions differ by at most the gap.
  double inradius = radius;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t)
    inradius = std::min(inradius, mesh.face_normal(static_cast<std::int32_t>(t))
                                      .dot(mesh.vertices()[static_cast<std::size_t>(mesh.triangles()[t][0])]));
  const double gap = radius - inradius;
  EXPECT_LT(gap, 1e-3);  // 0.2 % of the radius at 5120 triangles
  testing::Random random(23);
  double worst = 0.0;
  int inside = 0;
  for (int q = 0; q < 3000; ++q) {
    const Vector3 p = random.in_cube(0.8);
    const double d = mesh.signed_distance(p);
    worst = std::max(worst, std::abs(d - (p.norm() - radius)));
    if (p.norm() < inradius) {
      ++inside;
      EXPECT_LT(d, 0.0);
      EXPECT_TRUE(mesh.contains(p));
    } else if (p.norm() > radius) {
      EXPECT_GT(d, 0.0);
      EXPECT_FALSE(mesh.contains(p));
    }
  }
  EXPECT_GT(inside, 300);  // ~13 % of the cube
  EXPECT_LE(worst, gap + 1e-12);
}

TEST(TriangleMeshDistance, PseudoNormalSignAgreesWithWindingNumberNearVerticesAndEdges) {
  // Points a hair off every vertex and edge midpoint of a bent tube (concave and convex edges, saddle vertices at
  // the mitres), in random directions: the pseudo-normal sign and the winding number, two independent inside tests,
  // must agree. These are exactly the places where a face-normal sign or a ray-parity test goes wrong.
  const std::vector<Vector3> path = {{0, 0, 0}, {0.4, 0, 0}, {0.4, 0.4, 0}, {0.0, 0.5, 0.2}};
  const TriangleMesh mesh(make_tube_mesh(path, 0.08, 10));
  ASSERT_TRUE(mesh.is_closed());
  testing::Random random(25);
  int checked = 0, inside = 0;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles()[t];
    for (int corner = 0; corner < 3; ++corner) {
      const Vector3& a = mesh.vertices()[static_cast<std::size_t>(tri[corner])];
      const Vector3& b = mesh.vertices()[static_cast<std::size_t>(tri[(corner + 1) % 3])];
      for (const Vector3& site : {a, Vector3(0.5 * (a + b))})
        for (double offset : {1e-4, 1e-7}) {
          const Vector3 p = site + offset * random.unit_vector();
          const bool by_sign = mesh.signed_distance(p) < 0;
          EXPECT_EQ(by_sign, mesh.winding_number(p) > 0.5) << "at " << p.transpose();
          inside += by_sign;
          ++checked;
        }
    }
  }
  EXPECT_EQ(checked, static_cast<int>(mesh.triangle_count()) * 12);
  EXPECT_GT(inside, checked / 4);
  EXPECT_LT(inside, 3 * checked / 4);
}

TEST(TriangleMeshDistance, SignIsRightAroundTheTipOfANeedle) {
  // A thin tetrahedron: around its apex the face normals are nearly opposite, so the sign from the normal of
  // whichever face holds the closest point is wrong for many points; the angle-weighted pseudo-normal is not.
  MeshData needle;
  for (int i = 0; i < 3; ++i) {
    const double angle = 2 * pi * i / 3;
    needle.vertices.emplace_back(0.05 * std::cos(angle), 0.05 * std::sin(angle), 0.0);
  }
  needle.vertices.emplace_back(0.0, 0.0, 1.0);
  needle.triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}};
  ASSERT_TRUE(check_mesh(needle).watertight());
  const TriangleMesh mesh(needle);
  // Exact inside test of a convex polytope: below every face plane.
  const auto inside_exactly = [&](const Vector3& p) {
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t)
      if (mesh.face_normal(static_cast<std::int32_t>(t))
              .dot(p - mesh.vertices()[static_cast<std::size_t>(mesh.triangles()[t][0])]) > 0)
        return false;
    return true;
  };
  testing::Random random(27);
  int inside = 0, at_apex = 0;
  for (int q = 0; q < 4000; ++q) {
    const Vector3 p = Vector3(0, 0, 1) + random.uniform(1e-6, 0.05) * random.unit_vector();
    const bool expected = inside_exactly(p);
    EXPECT_EQ(mesh.signed_distance(p) < 0, expected) << p.transpose();
    EXPECT_EQ(mesh.contains(p), expected);
    inside += expected;
    at_apex += mesh.closest_point(p)->feature == TriangleFeature::vertex2 ||
               mesh.closest_point(p)->feature == TriangleFeature::vertex1 ||
               mesh.closest_point(p)->feature == TriangleFeature::vertex0;
  }
  EXPECT_GT(inside, 0);
  EXPECT_GT(at_apex, 1000);
}

TEST(TriangleMeshDistance, RayVoteAgreesWithTheRobustInsideTest) {
  std::vector<Vector3> path;
  for (int i = 0; i <= 30; ++i) path.emplace_back(0.03 * i, 0.05 * std::sin(0.2 * i), 0.02 * std::cos(0.3 * i));
  MeshData meshes[] = {make_icosphere(0.5, 3), make_tube_mesh(path, 0.04, 12),
                       make_box_mesh(Vector3(0.2, 0.3, 0.1), 3)};
  testing::Random random(29);
  for (MeshData& data : meshes) {
    const TriangleMesh mesh(std::move(data));
    int inside = 0;
    const Aabb box = mesh.bounds().inflated(0.05);
    for (int q = 0; q < 3000; ++q) {
      const Vector3 p = random.in_box(box.min, box.max);
      const bool robust = mesh.contains(p);
      EXPECT_EQ(mesh.contains_by_rays(p), robust) << p.transpose();
      inside += robust;
    }
    EXPECT_GT(inside, 100);
  }
}

TEST(TriangleMeshDistance, WindingNumberIsOneInsideZeroOutsideEvenWithAHole) {
  const TriangleMesh closed(make_icosphere(0.5, 3));
  EXPECT_NEAR(closed.winding_number(Vector3(0.1, 0.2, -0.1)), 1.0, 1e-12);
  EXPECT_NEAR(closed.winding_number(Vector3(0.9, 0.2, -0.1)), 0.0, 1e-12);
  MeshData holed = make_icosphere(0.5, 3);
  holed.triangles.resize(holed.triangles.size() - 3);
  const TriangleMesh open(holed);
  ASSERT_FALSE(open.is_closed());
  EXPECT_TRUE(open.contains(Vector3(0.0, 0.0, 0.0)));
  EXPECT_FALSE(open.contains(Vector3(0.0, 0.7, 0.0)));
}
}  // namespace
}  // namespace eti::geometry
