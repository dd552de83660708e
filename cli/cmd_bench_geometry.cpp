// eti bench geometry: throughput of the collision-geometry queries (BVH closest point, closest_surface per shape,
// mesh ray casts) and the cost of the build-time tools (SDF grid, voxelization, clusters, skinning), with the
// accuracy figure beside each so a faster version cannot silently be a worse one.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>
#include <random>

#include "eti/common/error.hpp"
#include "eti/geometry/clusters.hpp"
#include "eti/geometry/mesh_builders.hpp"
#include "eti/geometry/query.hpp"
#include "eti/geometry/skinning.hpp"
#include "eti/geometry/voxelize.hpp"
#include "registry.hpp"

namespace {
using namespace eti::geometry;
using Clock = std::chrono::steady_clock;
using Vector3 = Eigen::Vector3d;

struct BenchOptions {
  int queries = 200000;
  int subdivisions = 6;  // icosphere level of the big mesh (20 * 4^6 = 81,920 triangles)
};

template <class F>
double seconds_for(F&& work) {
  const auto start = Clock::now();
  work();
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::vector<Vector3> random_points(std::size_t count, double half, std::uint64_t seed) {
  std::mt19937_64 generator(seed);
  std::uniform_real_distribution<double> uniform(-half, half);
  std::vector<Vector3> points(count);
  for (Vector3& p : points) p = Vector3(uniform(generator), uniform(generator), uniform(generator));
  return points;
}

void line(const std::string& what, double seconds, std::size_t count, const std::string& unit,
          const std::string& note) {
  std::cout << fmt::format("  {:<44} {:10.3f} us/{:<6} {:12.0f} {}/s   {}\n", what, 1e6 * seconds / count, unit,
                           count / seconds, unit, note);
}

constexpr double kRadius = 0.05;  // a neonatal-head-sized sphere, metres

// The rigid motion the shape queries and the skinning check apply.
Pose bench_pose() {
  return Pose{Vector3(0.1, 0.2, 0.3), Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Vector3(1, 2, 3).normalized()))};
}

// BVH closest point, unbounded and within a collision margin, against brute force.
void bench_closest_point(const TriangleMeshShape& mesh, const std::vector<Vector3>& points, double& checksum) {
  const std::size_t queries = points.size();
  const double unbounded = seconds_for([&] {
    for (const Vector3& p : points) checksum += mesh->closest_point(p)->squared_distance_m2;
  });
  const std::size_t brute_count = std::max<std::size_t>(200, queries / 2000);
  double worst = 0.0;
  const double brute = seconds_for([&] {
    for (std::size_t i = 0; i < brute_count; ++i) {
      const double slow = mesh->closest_point_brute_force(points[i]).squared_distance_m2;
      worst =
          std::max(worst, std::abs(std::sqrt(slow) - std::sqrt(mesh->closest_point(points[i])->squared_distance_m2)));
    }
  });
  line("BVH closest point (unbounded)", unbounded, queries, "query", "");
  line("brute-force closest point (reference)", brute, brute_count, "query",
       fmt::format("max |BVH - brute| = {:.1e} m", worst));
  // Collision-style: 2 mm margin, most points far away.
  std::size_t near = 0;
  const double bounded = seconds_for([&] {
    for (const Vector3& p : points) near += mesh->closest_point(p, 0.002).has_value();
  });
  line("BVH closest point within 2 mm", bounded, queries, "query", fmt::format("{} of them near", near));
}

// closest_surface per shape, points near the surface; then the SDF grid's error against the exact mesh distance.
void bench_closest_surface(const TriangleMeshShape& mesh, const std::vector<Vector3>& points, double& checksum) {
  std::vector<Vector3> shell;
  for (const Vector3& p : points)
    shell.push_back(p.normalized() * kRadius * (0.95 + 0.1 * std::abs(p.x()) / (1.5 * kRadius)));
  std::vector<Vector3> hull_points = random_points(200, kRadius, 2);
  for (Vector3& p : hull_points) p = p.normalized() * kRadius;
  const auto grid = build_signed_distance_grid(*mesh, {.spacing_m = kRadius / 32, .threads = 2});
  const std::vector<std::pair<std::string, ShapeGeometry>> shapes = {
      {"sphere", Sphere{kRadius}},
      {"box", Box{Vector3::Constant(kRadius)}},
      {"capsule", Capsule{kRadius, kRadius}},
      {"convex hull (200 points)", ConvexHull::build(hull_points)},
      {fmt::format("triangle mesh ({} tris)", mesh->triangle_count()), mesh},
      {fmt::format("sdf grid ({}^3 nodes)", grid->node_counts().x()), grid}};
  const Pose pose = bench_pose();
  for (const auto& [name, shape] : shapes) {
    double sum = 0.0;
    const double seconds = seconds_for([&] {
      for (const Vector3& p : shell)
        if (const auto s = closest_surface(shape, pose, pose.apply(p), 0.01)) sum += s->signed_distance_m;
    });
    line("closest_surface: " + name, seconds, shell.size(), "query", "");
    checksum += sum;
  }
  double grid_error = 0.0;
  for (std::size_t i = 0; i < 10000; ++i)
    grid_error = std::max(grid_error, std::abs(grid->value(shell[i]) - mesh->signed_distance(shell[i])));
  std::cout << fmt::format(
      "  (sdf grid vs exact mesh distance near the surface: max error {:.2e} m = {:.3f} spacings)\n", grid_error,
      grid_error / grid->spacing());
}

void bench_ray_casts(const TriangleMeshShape& mesh, const std::vector<Vector3>& points) {
  const std::size_t queries = points.size();
  std::size_t hits = 0;
  const std::vector<Vector3> targets = random_points(queries, 0.5 * kRadius, 3);
  const double rays = seconds_for([&] {
    for (std::size_t i = 0; i < queries; ++i)
      hits += ray_cast(mesh, Pose{}, points[i] * 3.0, targets[i] - points[i] * 3.0, 1.0).has_value();
  });
  line("ray cast: triangle mesh", rays, queries, "ray", fmt::format("{} hits", hits));
}

// SDF grids of a sphere on one and two threads, and of a curved airway-like tube (3 mm radius, 12 cm long): the usual
// case, where most nodes are far from most triangles (a sphere's centre, equidistant from every triangle, is the
// BVH's worst case).
void bench_sdf_grids(const TriangleMesh& sphere5) {
  for (unsigned threads : {1u, 2u}) {
    std::shared_ptr<const SignedDistanceGrid> built;
    const double seconds = seconds_for([&] {
      built = build_signed_distance_grid(sphere5,
                                         {.spacing_m = kRadius / 32, .inward_offset_m = 0.003, .threads = threads});
    });
    std::cout << fmt::format("  sdf grid from {} triangles, {}x{}x{} nodes, {} thread(s): {:8.1f} ms\n",
                             sphere5.triangle_count(), built->node_counts().x(), built->node_counts().y(),
                             built->node_counts().z(), threads, 1e3 * seconds);
  }
  std::vector<Vector3> path;
  for (int i = 0; i <= 60; ++i) {
    const double angle = 0.5 * std::numbers::pi * i / 60;
    path.emplace_back(0.08 * std::sin(angle), 0.08 * (1 - std::cos(angle)), 0.01 * std::sin(4 * angle));
  }
  const TriangleMesh tube(make_tube_mesh(path, 0.003, 48));
  std::shared_ptr<const SignedDistanceGrid> built;
  const double seconds = seconds_for([&] { built = build_signed_distance_grid(tube, {.spacing_m = 0.001}); });
  const std::size_t nodes = built->values().size();
  std::cout << fmt::format(
      "  sdf grid from a {}-triangle tube, {}x{}x{} nodes, 1 thread: {:8.1f} ms ({:.2f} us/node)\n",
      tube.triangle_count(), built->node_counts().x(), built->node_counts().y(), built->node_counts().z(),
      1e3 * seconds, 1e6 * seconds / nodes);
}

// Voxelizes the sphere at R/h = 20 and seeds clusters over the particles; returns the clusters' rest centres.
std::vector<Vector3> bench_voxelize_and_cluster(const TriangleMesh& sphere5, double spacing) {
  std::vector<Vector3> particles;
  const double voxel_seconds = seconds_for([&] { particles = voxelize_interior(sphere5, {.spacing_m = spacing}); });
  const double exact_volume = 4.0 / 3.0 * std::numbers::pi * kRadius * kRadius * kRadius;
  std::cout << fmt::format("  voxelize sphere at R/h = 20: {} particles in {:.1f} ms, volume error {:+.2f} %\n",
                           particles.size(), 1e3 * voxel_seconds,
                           100.0 * (particles.size() * spacing * spacing * spacing / exact_volume - 1.0));
  std::vector<Cluster> clusters;
  const double cluster_seconds = seconds_for([&] {
    clusters = generate_clusters(particles, {.seed_spacing_m = 3 * spacing, .member_radius_m = 4.5 * spacing});
  });
  std::size_t memberships = 0;
  for (const Cluster& c : clusters) memberships += c.members.size();
  std::cout << fmt::format("  clusters: {} clusters over {} particles ({:.1f} per particle) in {:.1f} ms\n",
                           clusters.size(), particles.size(), double(memberships) / particles.size(),
                           1e3 * cluster_seconds);
  std::vector<Vector3> centers;
  for (const Cluster& c : clusters) centers.push_back(c.rest_center);
  return centers;
}

// Skinning weights of a sphere's vertices to the cluster centres, and applying them under a rigid motion (which
// they should reproduce exactly).
void bench_skinning(const std::vector<Vector3>& centers, double spacing) {
  const MeshData skin = make_icosphere(kRadius, 5);
  SkinningWeights weights;
  const double weight_seconds = seconds_for([&] {
    weights = compute_skinning_weights(skin.vertices, centers, {.radius_m = 6 * spacing, .max_influences = 8});
  });
  const Pose pose = bench_pose();
  std::vector<Pose> frames;
  for (const Vector3& c : centers) frames.push_back(Pose{pose.apply(c), pose.orientation});
  std::vector<Vector3> moved(skin.vertices.size());
  const int repeats = 20;
  const double apply_seconds = seconds_for([&] {
    for (int r = 0; r < repeats; ++r) apply_skinning(weights, skin.vertices, centers, frames, moved);
  });
  double rigid_error = 0.0;
  for (std::size_t v = 0; v < moved.size(); ++v)
    rigid_error = std::max(rigid_error, (moved[v] - pose.apply(skin.vertices[v])).norm());
  std::cout << fmt::format(
      "  skinning {} vertices to {} clusters: weights {:.1f} ms, apply {:.3f} ms/frame "
      "(rigid-motion error {:.1e} m)\n",
      skin.vertices.size(), centers.size(), 1e3 * weight_seconds, 1e3 * apply_seconds / repeats, rigid_error);
}

void run_bench(const BenchOptions& options) {
  if (options.queries < 1000) throw eti::Error("--queries must be at least 1000");
  if (options.subdivisions < 2 || options.subdivisions > 7) throw eti::Error("--subdivisions must be in [2, 7]");
  const auto queries = static_cast<std::size_t>(options.queries);
  const TriangleMeshShape mesh = TriangleMesh::build(make_icosphere(kRadius, options.subdivisions));
  std::cout << fmt::format("eti bench geometry: icosphere r = {} m, {} triangles, {} BVH nodes, {} queries\n", kRadius,
                           mesh->triangle_count(), mesh->bvh_node_count(), queries);
  const std::vector<Vector3> points = random_points(queries, 1.5 * kRadius, 1);
  double checksum = 0.0;
  bench_closest_point(mesh, points, checksum);
  bench_closest_surface(mesh, points, checksum);
  bench_ray_casts(mesh, points);

  std::cout << "build-time tools:\n";
  const TriangleMesh sphere5(make_icosphere(kRadius, 5));
  bench_sdf_grids(sphere5);
  const double spacing = kRadius / 20;
  bench_skinning(bench_voxelize_and_cluster(sphere5, spacing), spacing);
  if (!std::isfinite(checksum)) throw eti::Error("bench geometry: non-finite checksum");
}

const eti::cli::Registration registration("bench geometry", [](CLI::App& root) {
  auto options = std::make_shared<BenchOptions>();
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  CLI::App* command = bench.add_subcommand("geometry", "Collision-geometry query throughput and build-time tools");
  command->add_option("--queries", options->queries, "queries per measurement")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000000));
  command->add_option("--subdivisions", options->subdivisions, "icosphere level of the big mesh")
      ->capture_default_str()
      ->check(CLI::Range(2, 7));
  command->callback([options] { run_bench(*options); });
});
}  // namespace
