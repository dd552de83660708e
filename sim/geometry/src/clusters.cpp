// Greedy overlapping clusters (seed 5.4.2): a seed at a remaining particle claims every particle within the seed
// spacing (they can no longer seed) and gathers every particle within the member radius (so clusters overlap).
#include "eti/geometry/clusters.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

#include "eti/common/error.hpp"
#include "point_grid.hpp"

namespace eti::geometry {
std::vector<Cluster> generate_clusters(std::span<const Eigen::Vector3d> rest_positions, const ClusterOptions& options) {
  if (!(options.seed_spacing_m > 0.0) || !std::isfinite(options.seed_spacing_m))
    throw Error("clusters: seed spacing must be positive and finite, got " + std::to_string(options.seed_spacing_m));
  if (!(options.member_radius_m >= options.seed_spacing_m) || !std::isfinite(options.member_radius_m))
    throw Error("clusters: member radius (" + std::to_string(options.member_radius_m) +
                ") must be finite and >= the seed spacing (" + std::to_string(options.seed_spacing_m) + ")");
  for (std::size_t i = 0; i < rest_positions.size(); ++i)
    if (!rest_positions[i].allFinite()) throw Error("clusters: particle " + std::to_string(i) + " is not finite");
  std::vector<Cluster> clusters;
  if (rest_positions.empty()) return clusters;

  std::vector<std::int32_t> order(rest_positions.size());
  std::iota(order.begin(), order.end(), 0);
  if (options.shuffle_seed) {
    // Fisher-Yates with explicit index arithmetic: std::shuffle and the std distributions are not specified exactly,
    // mt19937_64's output sequence is.
    std::mt19937_64 generator(*options.shuffle_seed);
    for (std::size_t i = order.size() - 1; i > 0; --i) {
      const std::size_t j = static_cast<std::size_t>(generator() % (i + 1));
      std::swap(order[i], order[j]);
    }
  }
  const detail::PointGrid grid(rest_positions, options.member_radius_m);
  std::vector<bool> claimed(rest_positions.size(), false);
  for (std::int32_t seed : order) {
    if (claimed[static_cast<std::size_t>(seed)]) continue;
    Cluster cluster;
    cluster.seed_particle = seed;
    const Eigen::Vector3d& center = rest_positions[static_cast<std::size_t>(seed)];
    const double spacing_squared = options.seed_spacing_m * options.seed_spacing_m;
    grid.for_each_within(center, options.member_radius_m, [&](std::int32_t index, double squared_distance) {
      cluster.members.push_back(index);
      if (squared_distance <= spacing_squared) claimed[static_cast<std::size_t>(index)] = true;
    });
    std::sort(cluster.members.begin(), cluster.members.end());
    for (std::int32_t member : cluster.members) cluster.rest_center += rest_positions[static_cast<std::size_t>(member)];
    cluster.rest_center /= static_cast<double>(cluster.members.size());
    clusters.push_back(std::move(cluster));
  }
  return clusters;
}

std::vector<std::vector<std::int32_t>> clusters_of_particles(std::span<const Cluster> clusters,
                                                             std::size_t particle_count) {
  std::vector<std::vector<std::int32_t>> result(particle_count);
  for (std::size_t c = 0; c < clusters.size(); ++c)
    for (std::int32_t member : clusters[c].members) {
      if (member < 0 || static_cast<std::size_t>(member) >= particle_count)
        throw Error("clusters: cluster " + std::to_string(c) + " names particle " + std::to_string(member) + " of " +
                    std::to_string(particle_count));
      result[static_cast<std::size_t>(member)].push_back(static_cast<std::int32_t>(c));
    }
  return result;
}
}  // namespace eti::geometry
