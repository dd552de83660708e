#pragma once
// Greedy generation of overlapping shape-matching clusters over a particle set (seed 5.4.2).
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace eti::geometry {
struct ClusterOptions {
  /// Seeds are taken one at a time at particle positions; every particle within seed_spacing_m of a seed is removed
  /// from the seed candidates. > 0.
  double seed_spacing_m = 0.0;
  /// A cluster's members are all particles within member_radius_m of its seed (>= seed_spacing_m, so every particle
  /// is covered and neighbouring clusters overlap).
  double member_radius_m = 0.0;
  /// Seed order: particle index order when empty, otherwise a Fisher-Yates shuffle driven by std::mt19937_64 with this
  /// seed (both fully specified by the standard, so the result is the same everywhere).
  std::optional<std::uint64_t> shuffle_seed = std::nullopt;
};

struct Cluster {
  std::int32_t seed_particle = -1;
  std::vector<std::int32_t> members;                      // ascending particle indices, includes the seed
  Eigen::Vector3d rest_center = Eigen::Vector3d::Zero();  // mean rest position of the members (equal masses)
};

/// Throws eti::Error for bad options or non-finite positions. Returns clusters in creation order.
std::vector<Cluster> generate_clusters(std::span<const Eigen::Vector3d> rest_positions, const ClusterOptions& options);

/// For each particle, the clusters it belongs to (ascending).
std::vector<std::vector<std::int32_t>> clusters_of_particles(std::span<const Cluster> clusters,
                                                             std::size_t particle_count);
}  // namespace eti::geometry
