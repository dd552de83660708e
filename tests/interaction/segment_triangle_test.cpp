#include "eti/interaction/segment_triangle.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <random>

#include "eti/geometry/mesh_builders.hpp"
#include "eti/interaction/rigid_layer.hpp"
#include "instrument_fixture.hpp"

namespace ei = eti::interaction;
using Eigen::Vector3d;

namespace {
// An independent point-triangle distance: the plane projection when it falls inside (barycentric coordinates from
// areas), otherwise the nearest of the three edges.
double point_segment_distance(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d ab = b - a;
  const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}
double reference_point_triangle(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d n = (b - a).cross(c - a);
  const double area = n.norm();
  double best =
      std::min({point_segment_distance(p, a, b), point_segment_distance(p, b, c), point_segment_distance(p, c, a)});
  if (area > 0) {
    const Vector3d unit = n / area;
    const Vector3d q = p - unit * unit.dot(p - a);
    const double u = (c - b).cross(q - b).dot(unit) / area, v = (a - c).cross(q - c).dot(unit) / area;
    if (u >= 0 && v >= 0 && u + v <= 1) best = std::min(best, std::abs(unit.dot(p - a)));
  }
  return best;
}
// The segment's distance to the triangle is a convex function of the segment parameter: golden-section search.
double reference_segment_triangle(const Vector3d& p0, const Vector3d& p1, const Vector3d& a, const Vector3d& b,
                                  const Vector3d& c) {
  auto f = [&](double s) { return reference_point_triangle(p0 + s * (p1 - p0), a, b, c); };
  const double ratio = (std::sqrt(5.0) - 1) / 2;
  double lo = 0, hi = 1;
  for (int i = 0; i < 80; ++i) {  // 0.618^80 ~ 2e-17 of the interval
    const double x1 = hi - ratio * (hi - lo), x2 = lo + ratio * (hi - lo);
    (f(x1) < f(x2) ? hi : lo) = f(x1) < f(x2) ? x2 : x1;
  }
  return std::min({f(0), f(1), f(0.5 * (lo + hi))});
}
// Barycentric membership of a point that should lie on the triangle (in its plane, within its edges).
bool on_triangle(const Vector3d& q, const Vector3d& a, const Vector3d& b, const Vector3d& c, double tolerance) {
  return reference_point_triangle(q, a, b, c) < tolerance;
}
bool on_segment(const Vector3d& q, const Vector3d& p0, const Vector3d& p1, double tolerance) {
  return point_segment_distance(q, p0, p1) < tolerance;
}
}  // namespace

TEST(SegmentTriangle, MatchesAnIndependentReferenceOnRandomConfigurations) {
  std::mt19937 random(20261213);
  std::uniform_real_distribution<double> coordinate(-0.02, 0.02);
  auto point = [&] { return Vector3d(coordinate(random), coordinate(random), coordinate(random)); };
  int pierced = 0;
  double worst = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const Vector3d a = point(), b = point(), c = point(), p0 = point();
    // A quarter of the segments lie in the triangle's plane or are points, the hard cases of the region logic.
    Vector3d p1 = point();
    if (trial % 8 == 1) {
      const Vector3d n = (b - a).cross(c - a).normalized();
      p1 = p0 + (p1 - p0) - n * n.dot(p1 - p0);
    } else if (trial % 8 == 2) {
      p1 = p0;
    }
    const ei::SegmentTriangleClosest got = ei::closest_segment_triangle(p0, p1, a, b, c);
    const double expected = reference_segment_triangle(p0, p1, a, b, c);
    worst = std::max(worst, std::abs(got.distance_m - expected));
    ASSERT_NEAR(got.distance_m, expected, 1e-9) << "trial " << trial;
    ASSERT_NEAR((got.on_segment - got.on_triangle).norm(), got.distance_m, 1e-12);
    ASSERT_TRUE(on_segment(got.on_segment, p0, p1, 1e-12)) << "trial " << trial;
    ASSERT_TRUE(on_triangle(got.on_triangle, a, b, c, 1e-12)) << "trial " << trial;
    if (got.crosses) ++pierced;
  }
  EXPECT_GT(pierced, 100);  // the piercing branch was exercised
  EXPECT_LT(worst, 1e-9);
}

TEST(SegmentTriangle, PiercingParallelAndDegenerateCases) {
  const Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  // Pierces the face at (0.2, 0.3, 0).
  auto hit = ei::closest_segment_triangle({0.2, 0.3, -1}, {0.2, 0.3, 3}, a, b, c);
  EXPECT_TRUE(hit.crosses);
  EXPECT_EQ(hit.distance_m, 0.0);
  EXPECT_NEAR((hit.on_triangle - Vector3d(0.2, 0.3, 0)).norm(), 0.0, 1e-15);
  // Parallel above the face: distance 0.5 at any point over it.
  hit = ei::closest_segment_triangle({0.1, 0.1, 0.5}, {0.3, 0.1, 0.5}, a, b, c);
  EXPECT_FALSE(hit.crosses);
  EXPECT_NEAR(hit.distance_m, 0.5, 1e-15);
  // Past the hypotenuse, parallel to it: distance to the edge x + y = 1.
  hit = ei::closest_segment_triangle({1, 1, 0}, {2, 0, 0}, a, b, c);
  EXPECT_NEAR(hit.distance_m, std::sqrt(0.5), 1e-15);
  // Crossing an edge's line beside the triangle: the edge-edge pair, 1 from the edge x = 0 segment.
  hit = ei::closest_segment_triangle({-1, 0.5, -1}, {-1, 0.5, 1}, a, b, c);
  EXPECT_NEAR(hit.distance_m, 1.0, 1e-15);
  EXPECT_NEAR((hit.on_triangle - Vector3d(0, 0.5, 0)).norm(), 0.0, 1e-15);
  // A zero-area triangle (collinear) is its edges; a point segment is a point.
  hit = ei::closest_segment_triangle({0.5, 1, 0}, {0.5, 1, 0}, a, b, Vector3d(2, 0, 0));
  EXPECT_NEAR(hit.distance_m, 1.0, 1e-15);
  EXPECT_NEAR(ei::closest_point_on_triangle({3, 1, 0}, a, b, Vector3d(2, 0, 0)).x(), 2.0, 1e-15);
}

// The rigid layer's capsule contacts on a sensing sphere (a pair query: every triangle within the report distance
// is returned, no manifold selection), against the exact distances: the closed form finds exactly the triangles
// within reach, at their exact distances; Bullet's GJK (the old path) only ever reports more than the exact
// distance (it stops early at this millimetre scale) and no triangle the closed form misses.
TEST(SegmentTriangle, RigidLayerContactsAreExactWhereBulletsGjkOverestimates) {
  const eti::geometry::MeshData sphere = eti::geometry::make_icosphere(0.03, 3);
  const double radius_m = 0.004, half_length_m = 0.02;
  const double report_m = ei::RigidLayerSettings{}.contact_report_distance_m;
  std::mt19937 random(7);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  int compared = 0;
  double gjk_worst_excess_m = 0;
  for (int trial = 0; trial < 40; ++trial) {
    // The capsule pressed 0.1-2.1 mm into the sphere from a random direction, its axis tangent at a random roll.
    const Vector3d direction = Eigen::AngleAxisd(angle(random), Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.5 * angle(random), Vector3d::UnitZ()) * Vector3d::UnitX();
    const double press_m = 0.00013 + 0.002 * (trial % 5) / 4.0;  // off round values: no triangle at the boundary
    ei::Pose pose;
    pose.orientation = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitY(), direction) *
                       Eigen::Quaterniond(Eigen::AngleAxisd(angle(random), Vector3d::UnitY()));
    pose.position = direction * (0.03 + radius_m - press_m);
    const Vector3d end0 = pose.apply(Vector3d(-half_length_m, 0, 0)), end1 = pose.apply(Vector3d(half_length_m, 0, 0));
    auto exact_distance = [&](std::int32_t triangle) {
      const Eigen::Vector3i& t = sphere.triangles[static_cast<std::size_t>(triangle)];
      return reference_segment_triangle(end0, end1, sphere.vertices[t[0]], sphere.vertices[t[1]],
                                        sphere.vertices[t[2]]) -
             radius_m;
    };
    // Triangles surely within the report distance, and those that may be (within float rounding of its edge).
    std::vector<std::int32_t> within, maybe_within;
    for (std::size_t t = 0; t < sphere.triangles.size(); ++t) {
      // Vertices 3 cm from the capsule's core: certainly out of reach (the triangles are ~5 mm across).
      const Eigen::Vector3i& corners = sphere.triangles[t];
      if (point_segment_distance(sphere.vertices[corners[0]], end0, end1) > 0.03) continue;
      const double d = exact_distance(static_cast<std::int32_t>(t));
      if (d <= report_m - 2e-6) within.push_back(static_cast<std::int32_t>(t));
      if (d <= report_m + 2e-6) maybe_within.push_back(static_cast<std::int32_t>(t));
    }
    std::vector<ei::RigidContact> found[2];
    for (int closed_form = 0; closed_form < 2; ++closed_form) {
      ei::RigidLayerSettings settings;
      settings.closed_form_capsule_contacts = closed_form == 1;
      ei::RigidLayer layer({{ei::Pose::identity(), radius_m, half_length_m}}, settings, pose);
      layer.add_static_mesh(sphere, ei::MeshRole::sensing, "sphere");
      layer.reset_proxy(pose);  // gathers the contacts at this pose
      found[closed_form] = layer.contacts();
    }
    std::vector<std::int32_t> closed_triangles;
    for (const ei::RigidContact& contact : found[1]) {
      closed_triangles.push_back(contact.triangle);
      EXPECT_NEAR(contact.distance_m, exact_distance(contact.triangle), 2e-6) << "trial " << trial;
      EXPECT_NEAR(contact.normal.norm(), 1.0, 1e-6);
      // The normal is the direction from the point on the mesh to the capsule's core.
      EXPECT_NEAR((contact.point_on_proxy_m - contact.point_on_mesh_m).dot(contact.normal), contact.distance_m, 2e-6);
      ++compared;
    }
    EXPECT_TRUE(std::includes(closed_triangles.begin(), closed_triangles.end(), within.begin(), within.end()))
        << "trial " << trial;
    EXPECT_TRUE(
        std::includes(maybe_within.begin(), maybe_within.end(), closed_triangles.begin(), closed_triangles.end()))
        << "trial " << trial;
    for (const ei::RigidContact& contact : found[0]) {
      EXPECT_TRUE(std::binary_search(maybe_within.begin(), maybe_within.end(), contact.triangle)) << "trial " << trial;
      const double excess_m = contact.distance_m - exact_distance(contact.triangle);
      EXPECT_GT(excess_m, -2e-6) << "trial " << trial;
      gjk_worst_excess_m = std::max(gjk_worst_excess_m, excess_m);
    }
  }
  EXPECT_GT(compared, 100);
  std::printf("Bullet's GJK overestimates capsule-triangle distances by up to %.3g mm here\n",
              1e3 * gjk_worst_excess_m);
}
