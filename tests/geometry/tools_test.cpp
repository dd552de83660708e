// Voxelization, greedy clusters and linear-blend skinning.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "eti/common/error.hpp"
#include "eti/geometry/clusters.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/geometry/mesh_check.hpp"
#include "eti/geometry/skinning.hpp"
#include "eti/geometry/voxelize.hpp"
#include "random_points.hpp"

namespace eti::geometry {
namespace {
using Vector3 = Eigen::Vector3d;
constexpr double pi = std::numbers::pi;

TEST(Voxelize, BoxGivesTheExactLattice) {
  // Half extent 0.52 at spacing 0.1: 11 lattice points per axis at -0.5 ... 0.5, all strictly inside.
  const TriangleMesh box(make_box_mesh(Vector3::Constant(0.52), 2));
  const auto particles = voxelize_interior(box, {.spacing_m = 0.1});
  ASSERT_EQ(particles.size(), 1331u);
  EXPECT_NEAR((particles.front() - Vector3::Constant(-0.5)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((particles.back() - Vector3::Constant(0.5)).norm(), 0.0, 1e-12);
  // An inset of 0.03 drops the outer layer (0.02 deep).
  EXPECT_EQ(voxelize_interior(box, {.spacing_m = 0.1, .surface_inset_m = 0.03}).size(), 729u);
}

TEST(Voxelize, SphereVolumeMatchesFourThirdsPiRCubed) {
  const double radius = 1.0, spacing = 0.05;
  const TriangleMesh mesh(make_icosphere(radius, 5));
  const auto particles = voxelize_interior(mesh, {.spacing_m = spacing});
  const double volume = static_cast<double>(particles.size()) * spacing * spacing * spacing;
  const double exact = 4.0 / 3.0 * pi * radius * radius * radius;
  // Lattice-point counting is exact only in the limit: at R/h = 10 the count is off by ~1.2 %, at R/h = 20 by
  // ~0.3 % (boundary effect ~ (h/R)^1.5; the tessellation deficit is 0.08 %). Stated tolerance: 0.6 %.
  EXPECT_NEAR(volume, exact, 0.006 * exact);
  for (const Vector3& p : particles) EXPECT_LT(p.norm(), radius);
  // Every lattice point well inside the tessellated sphere is present: compare with the analytic count.
  std::size_t deep = 0;
  for (const Vector3& p : particles) deep += p.norm() < radius - 2e-3;
  std::size_t analytic_deep = 0;
  const int n = static_cast<int>(std::floor(mesh.bounds().extent().x() / spacing)) + 1;
  const Vector3 origin = mesh.bounds().center() - 0.5 * spacing * (n - 1) * Vector3::Ones();
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) analytic_deep += (origin + spacing * Vector3(i, j, k)).norm() < radius - 2e-3;
  EXPECT_EQ(deep, analytic_deep);
}

TEST(Voxelize, BentTubeVolumeMatchesItsMeshVolume) {
  // Non-convex: a U-shaped tube. Particle volume vs the mesh's exact polyhedral volume.
  std::vector<Vector3> path;
  for (int i = 0; i <= 24; ++i) {
    const double angle = pi * i / 24;
    path.emplace_back(0.3 * std::cos(angle), 0.3 * std::sin(angle), 0.0);
  }
  const MeshData tube = make_tube_mesh(path, 0.1, 24);
  const double mesh_volume = check_mesh(tube).volume_m3;
  const double spacing = 0.01;
  const auto particles = voxelize_interior(TriangleMesh(tube), {.spacing_m = spacing});
  EXPECT_NEAR(static_cast<double>(particles.size()) * std::pow(spacing, 3), mesh_volume, 0.01 * mesh_volume);
}

TEST(Voxelize, RejectsBadOptions) {
  const TriangleMesh box(make_box_mesh(Vector3::Constant(0.5), 1));
  EXPECT_THROW(voxelize_interior(box, {.spacing_m = 0.0}), Error);
  EXPECT_THROW(voxelize_interior(box, {.spacing_m = 0.1, .surface_inset_m = -1}), Error);
  EXPECT_THROW(voxelize_interior(box, {.spacing_m = 1e-5}), Error);  // 1e15 lattice points
}

std::vector<Vector3> block_particles() {
  return voxelize_interior(TriangleMesh(make_box_mesh(Vector3(0.41, 0.21, 0.16), 1)), {.spacing_m = 0.05});
}

TEST(Clusters, EveryParticleCoveredAndEveryMemberWithinTheRadius) {
  const std::vector<Vector3> particles = block_particles();
  ASSERT_EQ(particles.size(), 17u * 9u * 7u);
  const ClusterOptions options{.seed_spacing_m = 0.12, .member_radius_m = 0.18};
  const std::vector<Cluster> clusters = generate_clusters(particles, options);
  EXPECT_GT(clusters.size(), 10u);
  EXPECT_LT(clusters.size(), particles.size() / 10);
  const auto membership = clusters_of_particles(clusters, particles.size());
  std::size_t overlapped = 0;
  for (const auto& of_particle : membership) {
    EXPECT_GE(of_particle.size(), 1u);
    overlapped += of_particle.size() > 1;
  }
  EXPECT_GT(overlapped, particles.size() / 2);  // clusters overlap (radius > spacing)
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    const Cluster& cluster = clusters[c];
    const Vector3& seed = particles[static_cast<std::size_t>(cluster.seed_particle)];
    // Members are exactly the particles within the radius (brute force).
    std::vector<std::int32_t> expected;
    for (std::size_t i = 0; i < particles.size(); ++i)
      if ((particles[i] - seed).norm() <= options.member_radius_m) expected.push_back(static_cast<std::int32_t>(i));
    EXPECT_EQ(cluster.members, expected);
    Vector3 mean = Vector3::Zero();
    for (std::int32_t m : cluster.members) mean += particles[static_cast<std::size_t>(m)];
    EXPECT_NEAR((cluster.rest_center - mean / cluster.members.size()).norm(), 0.0, 1e-14);
    // Greedy: no later seed lies within the seed spacing of an earlier one.
    for (std::size_t earlier = 0; earlier < c; ++earlier)
      EXPECT_GT((particles[static_cast<std::size_t>(clusters[earlier].seed_particle)] - seed).norm(),
                options.seed_spacing_m);
  }
}

TEST(Clusters, ShuffledSeedsAreReproducible) {
  const std::vector<Vector3> particles = block_particles();
  ClusterOptions options{.seed_spacing_m = 0.1, .member_radius_m = 0.15, .shuffle_seed = 5};
  const auto a = generate_clusters(particles, options);
  const auto b = generate_clusters(particles, options);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t c = 0; c < a.size(); ++c) EXPECT_EQ(a[c].members, b[c].members);
  options.shuffle_seed = 6;
  const auto other = generate_clusters(particles, options);
  EXPECT_NE(other.front().seed_particle, a.front().seed_particle);
  EXPECT_THROW(generate_clusters(particles, {.seed_spacing_m = 0.2, .member_radius_m = 0.1}), Error);
}

TEST(Skinning, WeightsAreInverseSquaredDistanceAndSumToOne) {
  const std::vector<Vector3> centers = {{0, 0, 0}, {1, 0, 0}, {5, 5, 5}};
  const std::vector<Vector3> vertices = {{0.25, 0, 0}, {9, 9, 9}};
  const SkinningWeights w = compute_skinning_weights(vertices, centers, {.radius_m = 1.0});
  ASSERT_EQ(w.vertex_count(), 2u);
  ASSERT_EQ(w.offsets[1], 2u);  // clusters 0 and 1 are within 1 m of the first vertex
  // 1/0.25^2 : 1/0.75^2 = 9 : 1.
  EXPECT_EQ(w.clusters[0], 0);
  EXPECT_NEAR(w.weights[0], 0.9, 1e-15);
  EXPECT_NEAR(w.weights[1], 0.1, 1e-15);
  // Nothing within the radius of (9, 9, 9): the nearest cluster alone.
  ASSERT_EQ(w.offsets[2] - w.offsets[1], 1u);
  EXPECT_EQ(w.clusters[2], 2);
  EXPECT_EQ(w.weights[2], 1.0);
}

TEST(Skinning, RigidlyMovedClustersMoveTheMeshRigidly) {
  const std::vector<Vector3> particles = block_particles();
  const auto clusters = generate_clusters(particles, {.seed_spacing_m = 0.1, .member_radius_m = 0.15});
  std::vector<Vector3> centers;
  for (const Cluster& c : clusters) centers.push_back(c.rest_center);
  MeshData skin = make_box_mesh(Vector3(0.42, 0.22, 0.17), 8);
  const SkinningWeights w = compute_skinning_weights(skin.vertices, centers, {.radius_m = 0.2, .max_influences = 6});
  for (std::size_t v = 0; v < w.vertex_count(); ++v) {
    double total = 0.0;
    EXPECT_LE(w.offsets[v + 1] - w.offsets[v], 6u);
    for (std::uint32_t e = w.offsets[v]; e < w.offsets[v + 1]; ++e) {
      EXPECT_GT(w.weights[e], 0.0);
      total += w.weights[e];
    }
    EXPECT_NEAR(total, 1.0, 1e-14);
  }
  testing::Random random(51);
  const Pose motion = random.pose(1.0);
  std::vector<Pose> frames;
  for (const Vector3& c : centers) frames.push_back(Pose{motion.apply(c), motion.orientation});
  std::vector<Vector3> moved(skin.vertices.size());
  apply_skinning(w, skin.vertices, centers, frames, moved);
  double worst = 0.0;
  for (std::size_t v = 0; v < moved.size(); ++v)
    worst = std::max(worst, (moved[v] - motion.apply(skin.vertices[v])).norm());
  EXPECT_LT(worst, 1e-12);
  const std::vector<Vector3> normals = vertex_normals(skin);
  std::vector<Vector3> moved_normals(normals.size());
  apply_skinning_to_normals(w, normals, frames, moved_normals);
  double worst_normal = 0.0;
  for (std::size_t v = 0; v < normals.size(); ++v)
    worst_normal = std::max(worst_normal, (moved_normals[v] - motion.rotate(normals[v])).norm());
  EXPECT_LT(worst_normal, 1e-12);
  // A single cluster moved alone drags only the vertices it influences.
  std::vector<Pose> one_moved;
  for (const Vector3& c : centers) one_moved.push_back(Pose{c, Eigen::Quaterniond::Identity()});
  one_moved[0].position += Vector3(0, 0, 0.01);
  apply_skinning(w, skin.vertices, centers, one_moved, moved);
  std::size_t displaced = 0;
  for (std::size_t v = 0; v < moved.size(); ++v) displaced += (moved[v] - skin.vertices[v]).norm() > 1e-15;
  EXPECT_GT(displaced, 0u);
  EXPECT_LT(displaced, moved.size() / 4);
  EXPECT_THROW(apply_skinning(w, skin.vertices, centers, std::span<const Pose>(frames).first(3), moved), Error);
}
}  // namespace
}  // namespace eti::geometry
