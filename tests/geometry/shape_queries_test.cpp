// closest_surface and world_aabb for every shape kind against analytic signed distance functions, at random points
// inside and outside, under random poses.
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
double capsule_sdf(const Vector3& p, double radius, double half_length) {
  return (p - Vector3(std::clamp(p.x(), -half_length, half_length), 0, 0)).norm() - radius;
}

struct CheckResult {
  int checked = 0;
  int inside = 0;
  int non_smooth_skipped = 0;  // finite-difference gradient not unit: the point sits near a medial surface
  double max_distance_error = 0.0;
  double max_normal_error = 0.0;
  double max_on_surface_error = 0.0;  // |f(closest point)|
};

// Compares closest_surface with the analytic SDF f (local frame): distance = f, closest point on f = 0, normal =
// grad f (central differences; rotated to the world).
CheckResult check_against_analytic(const ShapeGeometry& shape, const AnalyticSdf& f, double sample_half_extent,
                                   std::uint64_t seed, int samples = 4000) {
  testing::Random random(seed);
  const Pose pose = random.pose(2.0);
  CheckResult result;
  for (int s = 0; s < samples; ++s) {
    const Vector3 local = random.in_cube(sample_half_extent);
    const Vector3 world = pose.apply(local);
    const std::optional<SurfacePoint> surface = closest_surface(shape, pose, world, 1e9);
    EXPECT_TRUE(surface.has_value());
    if (!surface) continue;
    ++result.checked;
    const double expected = f(local);
    if (expected < 0.0) ++result.inside;
    result.max_distance_error = std::max(result.max_distance_error, std::abs(surface->signed_distance_m - expected));
    result.max_on_surface_error =
        std::max(result.max_on_surface_error, std::abs(f(pose.inverse_apply(surface->point))));
    constexpr double h = 1e-6;
    Vector3 gradient;
    for (int axis = 0; axis < 3; ++axis)
      gradient[axis] = (f(local + h * Vector3::Unit(axis)) - f(local - h * Vector3::Unit(axis))) / (2 * h);
    if (std::abs(gradient.norm() - 1.0) > 1e-6) {
      ++result.non_smooth_skipped;
      continue;
    }
    result.max_normal_error = std::max(result.max_normal_error, (surface->normal - pose.rotate(gradient)).norm());
  }
  return result;
}

void expect_exact(const CheckResult& r, double tolerance, int samples = 4000) {
  EXPECT_EQ(r.checked, samples);
  EXPECT_GT(r.inside, samples / 20) << "too few inside samples to test the inside branch";
  EXPECT_LT(r.inside, samples - samples / 20) << "too few outside samples";
  EXPECT_LT(r.non_smooth_skipped, samples / 100);
  EXPECT_LT(r.max_distance_error, tolerance);
  EXPECT_LT(r.max_on_surface_error, tolerance);
  EXPECT_LT(r.max_normal_error, 1e-5);  // finite-difference accuracy
}

TEST(ClosestSurface, PlaneMatchesAnalytic) {
  const Vector3 normal = Vector3(1, 2, -0.5).normalized();
  const Plane plane{normal, 0.3};
  expect_exact(check_against_analytic(
                   plane, [&](const Vector3& p) { return normal.dot(p) - 0.3; }, 2.0, 1),
               1e-12);
}

TEST(ClosestSurface, SphereMatchesAnalytic) {
  expect_exact(check_against_analytic(
                   Sphere{0.7}, [](const Vector3& p) { return p.norm() - 0.7; }, 1.2, 2),
               1e-12);
}

TEST(ClosestSurface, BoxMatchesAnalytic) {
  const Vector3 half(0.4, 0.7, 0.25);
  expect_exact(check_against_analytic(
                   Box{half}, [&](const Vector3& p) { return box_sdf(p, half); }, 1.0, 3),
               1e-12);
}

TEST(ClosestSurface, CapsuleMatchesAnalytic) {
  expect_exact(check_against_analytic(
                   Capsule{0.3, 0.6}, [](const Vector3& p) { return capsule_sdf(p, 0.3, 0.6); }, 0.8, 4),
               1e-12);
}

TEST(ClosestSurface, ConvexHullOfBoxCornersMatchesBox) {
  const Vector3 half(0.4, 0.7, 0.25);
  std::vector<Vector3> points;
  testing::Random random(5);
  for (int i = 0; i < 200; ++i) points.push_back(random.in_box(-half, half));  // interior points must be discarded
  for (int corner = 0; corner < 8; ++corner)
    points.emplace_back((corner & 1 ? 1 : -1) * half.x(), (corner & 2 ? 1 : -1) * half.y(),
                        (corner & 4 ? 1 : -1) * half.z());
  const ConvexHullShape hull = ConvexHull::build(points);
  EXPECT_EQ(hull->vertices().size(), 8u);
  EXPECT_EQ(hull->triangles().size(), 12u);
  EXPECT_EQ(hull->planes().size(), 6u);
  expect_exact(check_against_analytic(
                   hull, [&](const Vector3& p) { return box_sdf(p, half); }, 1.0, 6),
               1e-12);
}

TEST(ClosestSurface, ConvexHullOfSpherePointsKeepsEveryPointAndContainsThem) {
  testing::Random random(7);
  std::vector<Vector3> points;
  for (int i = 0; i < 300; ++i) points.push_back(0.5 * random.unit_vector());
  const ConvexHullShape hull = ConvexHull::build(points);
  EXPECT_EQ(hull->vertices().size(), 300u);             // every point on a sphere is extreme
  EXPECT_EQ(hull->triangles().size(), 2u * 300u - 4u);  // Euler: F = 2V - 4 for a triangulated sphere
  double worst = -1.0;
  for (const Vector3& p : points) worst = std::max(worst, hull->plane_distance(p));
  EXPECT_LT(worst, 1e-12);
  // Outside points: the hull is inside the sphere, so its distance is >= the sphere's.
  for (int i = 0; i < 500; ++i) {
    const Vector3 p = random.in_cube(1.0);
    const auto surface = closest_surface(hull, Pose{}, p, 1e9);
    ASSERT_TRUE(surface);
    EXPECT_GE(surface->signed_distance_m, p.norm() - 0.5 - 1e-12);
    EXPECT_NEAR((surface->point - p).norm(), std::abs(surface->signed_distance_m), 1e-12);
  }
}

TEST(ClosestSurface, ConvexHullRejectsDegenerateInput) {
  const std::vector<Vector3> coplanar = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {0.5, 0.5, 0}};
  EXPECT_THROW(ConvexHull::build(coplanar), Error);
  const std::vector<Vector3> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_THROW(ConvexHull::build(three), Error);
}

TEST(ClosestSurface, TriangleMeshBoxMatchesAnalyticBox) {
  const Vector3 half(0.4, 0.7, 0.25);
  const TriangleMeshShape mesh = TriangleMesh::build(make_box_mesh(half, 3));
  ASSERT_TRUE(mesh->is_closed());
  expect_exact(check_against_analytic(
                   mesh, [&](const Vector3& p) { return box_sdf(p, half); }, 1.0, 8),
               1e-12);
}

TEST(ClosestSurface, SdfGridOfAnalyticCapsuleIsWithinInterpolationError) {
  // Sample the capsule's exact SDF at the nodes; trilinear interpolation of a distance function errs by at most
  // ~h^2 / (8 r) per axis away from the medial axis, and by at most h * sqrt(3) / 2 anywhere (1-Lipschitz).
  const double spacing = 0.02;
  const Eigen::Vector3i counts(101, 51, 51);
  const Vector3 origin(-1.0, -0.5, -0.5);
  std::vector<double> values;
  for (int k = 0; k < counts.z(); ++k)
    for (int j = 0; j < counts.y(); ++j)
      for (int i = 0; i < counts.x(); ++i) values.push_back(capsule_sdf(origin + spacing * Vector3(i, j, k), 0.3, 0.5));
  const SignedDistanceGridShape grid =
      std::make_shared<const SignedDistanceGrid>(origin, spacing, counts, std::move(values));
  testing::Random random(9);
  double max_value_error = 0.0, max_normal_error = 0.0;
  int samples = 0;
  for (int s = 0; s < 4000; ++s) {
    const Vector3 p = random.in_box(Vector3(-0.95, -0.45, -0.45), Vector3(0.95, 0.45, 0.45));
    const double radial = (p - Vector3(std::clamp(p.x(), -0.5, 0.5), 0, 0)).norm();
    if (radial < 0.1) continue;  // keep away from the medial axis, where the SDF is not smooth
    ++samples;
    const auto surface = closest_surface(grid, Pose{}, p, 1e9);
    ASSERT_TRUE(surface);
    max_value_error = std::max(max_value_error, std::abs(surface->signed_distance_m - capsule_sdf(p, 0.3, 0.5)));
    const Vector3 exact_normal = (p - Vector3(std::clamp(p.x(), -0.5, 0.5), 0, 0)) / radial;
    max_normal_error = std::max(max_normal_error, (surface->normal - exact_normal).norm());
  }
  EXPECT_GT(samples, 3000);
  EXPECT_LT(max_value_error, 3 * spacing * spacing / (8 * 0.1));  // 1.5e-3
  EXPECT_LT(max_normal_error, 2 * spacing / 0.1);                 // first-order gradient: 0.4 at the worst radius
}

TEST(ClosestSurface, FarPointsAreNulloptAndInsidePointsAlwaysAnswered) {
  const TriangleMeshShape mesh = TriangleMesh::build(make_icosphere(0.5, 3));
  const std::vector<ShapeGeometry> shapes = {Plane{Vector3::UnitZ(), 0.5}, Sphere{0.5}, Box{Vector3::Constant(0.5)},
                                             Capsule{0.5, 0.1}, mesh};
  for (const ShapeGeometry& shape : shapes) {
    EXPECT_FALSE(closest_surface(shape, Pose{}, Vector3(0, 0, 2.0), 0.5)) << shape_kind_name(shape);
    const auto near = closest_surface(shape, Pose{}, Vector3(0, 0, 0.55), 0.1);
    ASSERT_TRUE(near) << shape_kind_name(shape);
    EXPECT_GT(near->signed_distance_m, 0.0);
    const auto deep = closest_surface(shape, Pose{}, Vector3(0, 0, 0.01), 0.001);
    ASSERT_TRUE(deep) << shape_kind_name(shape);
    EXPECT_LT(deep->signed_distance_m, -0.3) << shape_kind_name(shape);
  }
  EXPECT_THROW(closest_surface(Sphere{1.0}, Pose{}, Vector3(std::nan(""), 0, 0), 1.0), Error);
}

TEST(ClosestSurface, OpenMeshIsAnUnsignedTwoSidedSheet) {
  MeshData sheet;
  sheet.vertices = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  sheet.triangles = {{0, 1, 2}, {0, 2, 3}};
  const TriangleMeshShape mesh = TriangleMesh::build(sheet);
  EXPECT_FALSE(mesh->is_closed());
  for (double z : {0.3, -0.3}) {
    const auto surface = closest_surface(mesh, Pose{}, Vector3(0.2, 0.1, z), 1.0);
    ASSERT_TRUE(surface);
    EXPECT_NEAR(surface->signed_distance_m, 0.3, 1e-15);
    EXPECT_NEAR(surface->normal.z(), z > 0 ? 1.0 : -1.0, 1e-15);
  }
  EXPECT_THROW(mesh->signed_distance(Vector3::Zero()), Error);
}

TEST(WorldAabb, ContainsSurfacePointsOfEveryPosedShape) {
  testing::Random random(11);
  std::vector<Vector3> hull_points;
  for (int i = 0; i < 50; ++i) hull_points.push_back(random.in_cube(0.3));
  const std::vector<ShapeGeometry> shapes = {Sphere{0.4}, Box{Vector3(0.1, 0.2, 0.3)}, Capsule{0.1, 0.5},
                                             ConvexHull::build(hull_points),
                                             TriangleMesh::build(make_icosphere(0.3, 2))};
  for (const ShapeGeometry& shape : shapes) {
    const Pose pose = random.pose(1.0);
    const Aabb box = world_aabb(shape, pose);
    int on_boundary = 0;
    for (int s = 0; s < 2000; ++s) {
      const auto surface = closest_surface(shape, pose, pose.apply(random.in_cube(1.0)), 1e9);
      ASSERT_TRUE(surface);
      EXPECT_TRUE(box.inflated(1e-12).contains(surface->point)) << shape_kind_name(shape);
      if (!box.inflated(-0.01).contains(surface->point)) ++on_boundary;
    }
    // Exact boxes (all but the mesh, whose box is the conservative box of its rotated local box) touch the shape.
    if (!std::holds_alternative<TriangleMeshShape>(shape)) {
      EXPECT_GT(on_boundary, 0) << shape_kind_name(shape) << ": the box is not tight anywhere";
    }
  }
  // A sphere's box is exact.
  const Aabb sphere_box = world_aabb(Sphere{0.4}, Pose{Vector3(1, 2, 3), random.rotation()});
  EXPECT_NEAR((sphere_box.min - Vector3(0.6, 1.6, 2.6)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((sphere_box.max - Vector3(1.4, 2.4, 3.4)).norm(), 0.0, 1e-15);
  // An axis-aligned plane bounds one side only.
  const Aabb ground =
      world_aabb(Plane{Vector3::UnitY(), 0.0}, Pose{Vector3(0, -0.2, 0), Eigen::Quaterniond::Identity()});
  EXPECT_DOUBLE_EQ(ground.max.y(), -0.2);
  EXPECT_TRUE(std::isinf(ground.min.y()) && std::isinf(ground.max.x()));
}

TEST(ValidateShape, RejectsUnusableShapes) {
  EXPECT_THROW(validate_shape(Sphere{0.0}), Error);
  EXPECT_THROW(validate_shape(Box{Vector3(1, -1, 1)}), Error);
  EXPECT_THROW(validate_shape(Capsule{0.1, -1.0}), Error);
  EXPECT_THROW(validate_shape(Plane{Vector3(0, 2, 0), 0.0}), Error);
  EXPECT_THROW(validate_shape(TriangleMeshShape{}), Error);
  EXPECT_NO_THROW(validate_shape(Capsule{0.1, 0.0}));
  EXPECT_STREQ(shape_kind_name(SignedDistanceGridShape{}), "sdf_grid");
}
}  // namespace
}  // namespace eti::geometry
