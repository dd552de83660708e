// Ray casts against every shape kind: the reported t is the first sign change of the analytic SDF along the ray
// (found independently by fine marching and bisection), the point is on the surface, the normal is outward.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "analytic_sdf.hpp"
#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/geometry/query.hpp"
#include "random_points.hpp"

namespace eti::geometry {
namespace {
using Vector3 = Eigen::Vector3d;
using AnalyticSdf = std::function<double(const Vector3&)>;

using testing::box_sdf;

// First t in [0, max_t] where f changes sign along o + t d, by marching in steps of 1e-3 and bisecting.
std::optional<double> first_crossing(const AnalyticSdf& f, const Vector3& o, const Vector3& d, double max_t) {
  const bool start_inside = f(o) < 0;
  double previous = 0.0;
  for (double t = 1e-3; t <= max_t + 1e-3; t += 1e-3) {
    const double clipped = std::min(t, max_t);
    if ((f(o + clipped * d) < 0) != start_inside) {
      double low = previous, high = clipped;
      for (int i = 0; i < 80; ++i) {
        const double mid = 0.5 * (low + high);
        ((f(o + mid * d) < 0) == start_inside ? low : high) = mid;
      }
      return high;
    }
    previous = clipped;
  }
  return std::nullopt;
}

struct RayStats {
  int hits = 0, misses = 0, from_inside = 0;
  double max_t_error = 0.0, max_normal_error = 0.0;
};

RayStats check_rays(const ShapeGeometry& shape, const AnalyticSdf& f, double scale, std::uint64_t seed) {
  testing::Random random(seed);
  const Pose pose = random.pose(1.0);
  RayStats stats;
  for (int r = 0; r < 400; ++r) {
    // Half the rays aim at the shape's middle (mostly hits), half go anywhere; some start inside.
    const Vector3 local_origin = random.in_cube(scale);
    const Vector3 local_direction =
        r % 2 == 0 ? Vector3((random.in_cube(0.1 * scale) - local_origin).normalized()) : random.unit_vector();
    const double max_t = 3.0 * scale;
    const auto expected = first_crossing(f, local_origin, local_direction, max_t);
    const auto hit = ray_cast(shape, pose, pose.apply(local_origin), 2.5 * pose.rotate(local_direction), max_t);
    EXPECT_EQ(hit.has_value(), expected.has_value()) << shape_kind_name(shape) << " ray " << r;
    if (!hit || !expected) {
      stats.misses += !expected;
      continue;
    }
    ++stats.hits;
    if (f(local_origin) < 0) ++stats.from_inside;
    stats.max_t_error = std::max(stats.max_t_error, std::abs(hit->t_m - *expected));
    EXPECT_NEAR((hit->point - pose.apply(local_origin)).norm(), hit->t_m, 1e-12);
    // Outward normal = analytic gradient at the hit point.
    const Vector3 q = pose.inverse_apply(hit->point);
    constexpr double h = 1e-7;
    Vector3 gradient;
    for (int axis = 0; axis < 3; ++axis)
      gradient[axis] = (f(q + h * Vector3::Unit(axis)) - f(q - h * Vector3::Unit(axis))) / (2 * h);
    if (std::abs(gradient.norm() - 1.0) < 1e-4)
      stats.max_normal_error = std::max(stats.max_normal_error, (pose.inverse_rotate(hit->normal) - gradient).norm());
  }
  return stats;
}

void expect_rays(const RayStats& stats, double t_tolerance, double normal_tolerance) {
  EXPECT_GT(stats.hits, 100);
  EXPECT_GT(stats.misses, 10);
  EXPECT_GT(stats.from_inside, 5);
  EXPECT_LT(stats.max_t_error, t_tolerance);
  EXPECT_LT(stats.max_normal_error, normal_tolerance);
}

TEST(RayCast, Plane) {
  const Vector3 n = Vector3(0.3, 1, 0.2).normalized();
  expect_rays(check_rays(
                  Plane{n, 0.1}, [&](const Vector3& p) { return n.dot(p) - 0.1; }, 1.0, 31),
              1e-9, 1e-6);
}

TEST(RayCast, Sphere) {
  expect_rays(check_rays(
                  Sphere{0.5}, [](const Vector3& p) { return p.norm() - 0.5; }, 1.0, 32),
              1e-9, 1e-6);
}

TEST(RayCast, Box) {
  const Vector3 half(0.5, 0.3, 0.4);
  expect_rays(check_rays(
                  Box{half}, [&](const Vector3& p) { return box_sdf(p, half); }, 1.0, 33),
              1e-9, 1e-6);
}

TEST(RayCast, Capsule) {
  const auto f = [](const Vector3& p) { return (p - Vector3(std::clamp(p.x(), -0.4, 0.4), 0, 0)).norm() - 0.3; };
  expect_rays(check_rays(Capsule{0.3, 0.4}, f, 1.0, 34), 1e-9, 1e-6);
}

TEST(RayCast, ConvexHullAndMeshOfABox) {
  const Vector3 half(0.5, 0.3, 0.4);
  const auto f = [&](const Vector3& p) { return box_sdf(p, half); };
  const MeshData box = make_box_mesh(half, 2);
  expect_rays(check_rays(ConvexHull::build(box.vertices), f, 1.0, 35), 1e-9, 1e-6);
  expect_rays(check_rays(TriangleMesh::build(box), f, 1.0, 36), 1e-9, 1e-6);
}

TEST(RayCast, SdfGridOfASphere) {
  // Exact sphere SDF at the nodes. The march must find the first zero crossing of the grid's own interpolant (so
  // that is the reference for t), and that zero set is within 3 h^2 / (8 r) of the sphere.
  const double spacing = 0.025, radius = 0.5;
  const Eigen::Vector3i counts = Eigen::Vector3i::Constant(49);
  const Vector3 origin = Vector3::Constant(-0.6);
  std::vector<double> values;
  for (int k = 0; k < 49; ++k)
    for (int j = 0; j < 49; ++j)
      for (int i = 0; i < 49; ++i) values.push_back((origin + spacing * Vector3(i, j, k)).norm() - radius);
  const SignedDistanceGridShape grid = std::make_shared<const SignedDistanceGrid>(origin, spacing, counts, values);
  const RayStats stats = check_rays(
      grid, [&](const Vector3& p) { return grid->value(p); }, 1.0, 37);
  EXPECT_GT(stats.hits, 100);
  EXPECT_GT(stats.misses, 10);
  EXPECT_GT(stats.from_inside, 5);
  EXPECT_LT(stats.max_t_error, 1e-9);
  testing::Random random(38);
  double worst_on_sphere = 0.0, worst_normal = 0.0;
  for (int r = 0; r < 300; ++r) {
    const Vector3 o = 1.5 * random.unit_vector();
    const auto hit = ray_cast(grid, Pose{}, o, random.in_cube(0.3) - o, 3.0);
    ASSERT_TRUE(hit);
    worst_on_sphere = std::max(worst_on_sphere, std::abs(hit->point.norm() - radius));
    worst_normal = std::max(worst_normal, (hit->normal - hit->point.normalized()).norm());
  }
  EXPECT_LT(worst_on_sphere, 3 * spacing * spacing / (8 * radius));
  EXPECT_LT(worst_normal, spacing / radius);
}

TEST(RayCast, MeshHitNamesTheLabelOfTheFirstTriangle) {
  // Two labelled boxes on the x axis: the sight line from the left names the nearer one, from the right the other.
  MeshData scene = make_box_mesh(Vector3::Constant(0.1), 1);
  scene.triangle_labels.assign(scene.triangles.size(), 7);
  MeshData second = make_box_mesh(Vector3::Constant(0.1), 1);
  transform_mesh(second, Pose{Vector3(0.5, 0, 0), Eigen::Quaterniond::Identity()});
  second.triangle_labels.assign(second.triangles.size(), 9);
  append_mesh(scene, second);
  const TriangleMeshShape mesh = TriangleMesh::build(scene);
  const auto from_left = ray_cast(mesh, Pose{}, Vector3(-1, 0.01, 0.02), Vector3::UnitX(), 10.0);
  ASSERT_TRUE(from_left);
  EXPECT_EQ(from_left->label, 7);
  EXPECT_NEAR(from_left->t_m, 0.9, 1e-12);
  EXPECT_NEAR(from_left->normal.x(), -1.0, 1e-12);
  EXPECT_EQ(mesh->label(from_left->triangle), 7);
  const auto from_right = ray_cast(mesh, Pose{}, Vector3(1, 0.01, 0.02), -Vector3::UnitX(), 10.0);
  ASSERT_TRUE(from_right);
  EXPECT_EQ(from_right->label, 9);
  EXPECT_NEAR(from_right->t_m, 0.4, 1e-12);
  EXPECT_FALSE(ray_cast(mesh, Pose{}, Vector3(1, 0.01, 0.02), -Vector3::UnitX(), 0.3));
  // Through a shared edge and a shared vertex of the box: still a hit.
  EXPECT_TRUE(ray_cast(mesh, Pose{}, Vector3(-1, 0.0, 0.1), Vector3::UnitX(), 10.0));
  EXPECT_TRUE(ray_cast(mesh, Pose{}, Vector3(-1, -1, -1), Vector3(1, 1, 1), 10.0));
}

TEST(RayCast, RejectsBadRays) {
  EXPECT_THROW(ray_cast(Sphere{1.0}, Pose{}, Vector3::Zero(), Vector3::Zero(), 1.0), Error);
  EXPECT_THROW(ray_cast(Sphere{1.0}, Pose{}, Vector3::Zero(), Vector3::UnitX(), -1.0), Error);
  EXPECT_THROW(ray_cast(Sphere{1.0}, Pose{}, Vector3(std::nan(""), 0, 0), Vector3::UnitX(), 1.0), Error);
}
}  // namespace
}  // namespace eti::geometry
