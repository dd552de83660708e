// Signed distance grids: trilinear value and gradient against an analytic sphere, exact reproduction of linear
// fields, and grids built from meshes with an inward offset.
#include "eti/geometry/sdf_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "eti/common/error.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "random_points.hpp"

namespace eti::geometry {
namespace {
using Vector3 = Eigen::Vector3d;

std::vector<double> sample(const Vector3& origin, double spacing, const Eigen::Vector3i& counts,
                           const std::function<double(const Vector3&)>& f) {
  std::vector<double> values;
  for (int k = 0; k < counts.z(); ++k)
    for (int j = 0; j < counts.y(); ++j)
      for (int i = 0; i < counts.x(); ++i) values.push_back(f(origin + spacing * Vector3(i, j, k)));
  return values;
}

TEST(SdfGrid, ReproducesAnAffineFieldAndItsGradientExactly) {
  // Trilinear interpolation is exact for affine functions: value and gradient to rounding.
  const Vector3 a(0.3, -1.2, 0.7);
  const auto f = [&](const Vector3& p) { return a.dot(p) + 0.25; };
  const Vector3 origin(-0.5, -0.4, -0.3);
  const Eigen::Vector3i counts(11, 9, 7);
  const SignedDistanceGrid grid(origin, 0.1, counts, sample(origin, 0.1, counts, f));
  testing::Random random(41);
  for (int s = 0; s < 1000; ++s) {
    const Vector3 p = random.in_box(grid.bounds().min, grid.bounds().max);
    Vector3 gradient;
    EXPECT_NEAR(grid.value_and_gradient(p, gradient), f(p), 1e-14);
    EXPECT_NEAR((gradient - a).norm(), 0.0, 1e-12);
    EXPECT_NEAR(grid.value(p), f(p), 1e-14);
  }
}

TEST(SdfGrid, SphereValueAndGradientWithinInterpolationError) {
  const double spacing = 0.02, radius = 0.4;
  const Vector3 origin = Vector3::Constant(-0.6);
  const Eigen::Vector3i counts = Eigen::Vector3i::Constant(61);
  const SignedDistanceGrid grid(origin, spacing, counts,
                                sample(origin, spacing, counts, [&](const Vector3& p) { return p.norm() - radius; }));
  testing::Random random(42);
  double value_error = 0, gradient_error = 0;
  const double r_min = 0.2;
  for (int s = 0; s < 5000; ++s) {
    const Vector3 p = random.in_cube(0.55);
    if (p.norm() < r_min) continue;
    Vector3 gradient;
    value_error = std::max(value_error, std::abs(grid.value_and_gradient(p, gradient) - (p.norm() - radius)));
    gradient_error = std::max(gradient_error, (gradient - p.normalized()).norm());
  }
  // |f''| <= 1 / r away from the centre: value error <= 3 h^2 / (8 r), gradient error <= ~h / r (first order).
  EXPECT_LT(value_error, 3 * spacing * spacing / (8 * r_min));  // 7.5e-4
  EXPECT_LT(gradient_error, spacing / r_min);                   // 0.1
  EXPECT_GT(value_error, 1e-6);                                 // it is an interpolation, not the function
}

TEST(SdfGrid, OutsideTheGridTheValueGrowsWithDistanceToTheBox) {
  const Vector3 origin = Vector3::Constant(-1);
  const Eigen::Vector3i counts = Eigen::Vector3i::Constant(21);
  const SignedDistanceGrid grid(origin, 0.1, counts,
                                sample(origin, 0.1, counts, [](const Vector3& p) { return p.norm() - 0.5; }));
  Vector3 gradient;
  EXPECT_NEAR(grid.value_and_gradient(Vector3(3, 0, 0), gradient), 2.5, 1e-12);
  EXPECT_NEAR(gradient.x(), 1.0, 1e-15);
  // Off to the side: the gradient is the derivative of the extrapolated function (finite differences agree).
  const Vector3 p(1.7, 0.23, -1.4);
  grid.value_and_gradient(p, gradient);
  constexpr double h = 1e-7;
  for (int axis = 0; axis < 3; ++axis)
    EXPECT_NEAR(gradient[axis],
                (grid.value(p + h * Vector3::Unit(axis)) - grid.value(p - h * Vector3::Unit(axis))) / (2 * h), 1e-6);
  // Continuity across the box face.
  EXPECT_NEAR(grid.value(Vector3(1 + 1e-9, 0.3, 0.2)), grid.value(Vector3(1 - 1e-9, 0.3, 0.2)), 1e-8);
}

TEST(SdfGrid, TheLowerBoundIsNeverAboveTheValueAndWithinACellOfIt) {
  // A sphere's distance is 1-Lipschitz, so inside the grid the least corner of a point's cell is at most a cell
  // diagonal (sqrt(3) h) below the interpolated value; outside, the distance to the box comes on top.
  const double spacing = 0.05;
  const Vector3 origin = Vector3::Constant(-0.6);
  const Eigen::Vector3i counts(25, 23, 21);  // unequal: a transposed index would read another cell
  const SignedDistanceGrid grid(origin, spacing, counts,
                                sample(origin, spacing, counts, [](const Vector3& p) { return p.norm() - 0.37; }));
  testing::Random random(44);
  double widest_gap_inside = 0.0;
  int outside = 0;
  for (int s = 0; s < 20000; ++s) {
    const Vector3 p = random.in_cube(1.2);
    const double value = grid.value(p);
    const double bound = grid.lower_bound(p);
    ASSERT_LE(bound, value) << "at " << p.transpose();
    if (grid.bounds().contains(p)) {
      widest_gap_inside = std::max(widest_gap_inside, value - bound);
    } else {
      ++outside;
      const Vector3 clamped = p.cwiseMax(grid.bounds().min).cwiseMin(grid.bounds().max);
      EXPECT_LE(value - bound, std::sqrt(3.0) * spacing + (p - clamped).norm() + 1e-6);
    }
  }
  EXPECT_GT(outside, 5000);
  EXPECT_LE(widest_gap_inside, std::sqrt(3.0) * spacing + 1e-6);
  EXPECT_GT(widest_gap_inside, spacing);  // a bound, not the value
  // At the nodes the value is the node's own (not a float): the float bound is still below it.
  for (int k = 0; k < counts.z(); ++k)
    for (int j = 0; j < counts.y(); ++j)
      for (int i = 0; i < counts.x(); ++i)
        ASSERT_LE(grid.lower_bound(origin + spacing * Vector3(i, j, k)), grid.node_value(i, j, k));
}

TEST(SdfGrid, RejectsBadInput) {
  EXPECT_THROW(SignedDistanceGrid(Vector3::Zero(), 0.1, Eigen::Vector3i(2, 2, 2), std::vector<double>(7)), Error);
  EXPECT_THROW(SignedDistanceGrid(Vector3::Zero(), 0.0, Eigen::Vector3i(2, 2, 2), std::vector<double>(8)), Error);
  EXPECT_THROW(SignedDistanceGrid(Vector3::Zero(), 0.1, Eigen::Vector3i(1, 2, 2), std::vector<double>(4)), Error);
  std::vector<double> with_nan(8, 0.0);
  with_nan[3] = std::nan("");
  EXPECT_THROW(SignedDistanceGrid(Vector3::Zero(), 0.1, Eigen::Vector3i(2, 2, 2), with_nan), Error);
  MeshData open = make_icosphere(0.5, 1);
  open.triangles.pop_back();
  EXPECT_THROW(build_signed_distance_grid(TriangleMesh(open), {.spacing_m = 0.1}), Error);
}

TEST(SdfGrid, BuiltFromAnIcosphereWithInwardOffsetIsTheShrunkSphere) {
  const double radius = 0.5, offset = 0.05, spacing = 0.04;
  const TriangleMesh mesh(make_icosphere(radius, 4));
  const auto grid = build_signed_distance_grid(mesh, {.spacing_m = spacing, .inward_offset_m = offset});
  // Lattice centred on the padded mesh box, two spacings of padding.
  EXPECT_NEAR(grid->bounds().center().norm(), 0.0, 1e-12);
  EXPECT_GE(grid->bounds().max.x(), mesh.bounds().max.x() + 2 * spacing - 1e-12);
  testing::Random random(43);
  double worst = 0.0;
  for (int s = 0; s < 3000; ++s) {
    const Vector3 p = random.in_cube(0.5);
    if (p.norm() < 0.2) continue;
    worst = std::max(worst, std::abs(grid->value(p) - (p.norm() - (radius - offset))));
  }
  // Tessellation gap of the icosphere (< 1e-3 at 5120 triangles) plus trilinear error (3 h^2 / (8 r) = 3e-3 at h =
  // 0.04).
  EXPECT_LT(worst, 1e-3 + 3 * spacing * spacing / (8 * 0.2));
  // Nodes are exactly the mesh distance plus the offset.
  EXPECT_DOUBLE_EQ(grid->node_value(3, 7, 11),
                   mesh.signed_distance(grid->origin() + spacing * Vector3(3, 7, 11)) + offset);
}

TEST(SdfGrid, ACappedGridIsExactWithinTheCapAndKeepsTheSideBeyondIt) {
  // A sphere 0.3 in radius with 0.3 of padding: far nodes inside (within 0.18 of its centre) and outside.
  const TriangleMesh mesh(make_icosphere(0.3, 3));
  const SdfBuildOptions exact{.spacing_m = 0.02, .padding_m = 0.3, .threads = 2};
  SdfBuildOptions capped = exact;
  capped.max_distance_m = 0.12;
  const auto reference = build_signed_distance_grid(mesh, exact);
  const auto grid = build_signed_distance_grid(mesh, capped);
  ASSERT_EQ(reference->node_counts(), grid->node_counts());
  int beyond = 0, within = 0, deep = 0;
  for (std::size_t n = 0; n < reference->values().size(); ++n) {
    const double d = reference->values()[n];
    if (std::abs(d) < capped.max_distance_m) {
      EXPECT_EQ(grid->values()[n], d) << n;  // bit for bit
      ++within;
    } else {
      EXPECT_EQ(grid->values()[n], std::copysign(capped.max_distance_m, d)) << n;
      ++beyond;
      if (d < 0.0) ++deep;
    }
  }
  EXPECT_GT(beyond, within);     // the cap is what the test is about
  EXPECT_GT(deep, 100);          // inside too
  capped.max_distance_m = 0.04;  // two spacings
  EXPECT_THROW(build_signed_distance_grid(mesh, capped), Error);
  capped.max_distance_m = std::nan("");
  EXPECT_THROW(build_signed_distance_grid(mesh, capped), Error);
}

TEST(SdfGrid, ThreadCountDoesNotChangeABit) {
  const TriangleMesh mesh(make_capsule_mesh(0.2, 0.3, 24, 6));
  const auto one = build_signed_distance_grid(mesh, {.spacing_m = 0.04, .threads = 1});
  const auto two = build_signed_distance_grid(mesh, {.spacing_m = 0.04, .threads = 2});
  const auto many = build_signed_distance_grid(mesh, {.spacing_m = 0.04, .threads = 7});
  EXPECT_EQ(one->values(), two->values());
  EXPECT_EQ(one->values(), many->values());
  EXPECT_EQ(one->node_counts(), two->node_counts());
}
}  // namespace
}  // namespace eti::geometry
