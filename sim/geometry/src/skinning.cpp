// Linear-blend skinning weights (inverse squared distance to cluster rest centres within a radius) and their use.
#include "eti/geometry/skinning.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "eti/common/error.hpp"
#include "point_grid.hpp"

namespace eti::geometry {
SkinningWeights compute_skinning_weights(std::span<const Eigen::Vector3d> rest_vertices,
                                         std::span<const Eigen::Vector3d> rest_cluster_centers,
                                         const SkinningOptions& options) {
  if (!(options.radius_m > 0.0) || !std::isfinite(options.radius_m))
    throw Error("skinning: radius must be positive and finite, got " + std::to_string(options.radius_m));
  if (options.max_influences < 0) throw Error("skinning: max influences must be >= 0");
  if (rest_cluster_centers.empty()) throw Error("skinning: no clusters to skin to");
  for (std::size_t c = 0; c < rest_cluster_centers.size(); ++c)
    if (!rest_cluster_centers[c].allFinite())
      throw Error("skinning: cluster centre " + std::to_string(c) + " is not finite");
  const double min_distance = options.min_distance_m > 0.0 ? options.min_distance_m : 1e-3 * options.radius_m;
  const double min_squared = min_distance * min_distance;

  const detail::PointGrid grid(rest_cluster_centers, options.radius_m);
  SkinningWeights weights;
  weights.offsets.reserve(rest_vertices.size() + 1);
  weights.offsets.push_back(0);
  std::vector<std::pair<double, std::int32_t>> nearby;  // (squared distance, cluster)
  for (std::size_t v = 0; v < rest_vertices.size(); ++v) {
    const Eigen::Vector3d& vertex = rest_vertices[v];
    if (!vertex.allFinite()) throw Error("skinning: vertex " + std::to_string(v) + " is not finite");
    nearby.clear();
    grid.for_each_within(vertex, options.radius_m,
                         [&](std::int32_t cluster, double squared) { nearby.emplace_back(squared, cluster); });
    if (nearby.empty()) {  // fallback: the nearest cluster alone
      std::pair<double, std::int32_t> nearest{std::numeric_limits<double>::infinity(), -1};
      for (std::size_t c = 0; c < rest_cluster_centers.size(); ++c)
        nearest = std::min(nearest, {(rest_cluster_centers[c] - vertex).squaredNorm(), static_cast<std::int32_t>(c)});
      nearby.push_back(nearest);
    }
    std::sort(nearby.begin(), nearby.end());
    if (options.max_influences > 0 && nearby.size() > static_cast<std::size_t>(options.max_influences))
      nearby.resize(static_cast<std::size_t>(options.max_influences));
    double total = 0.0;
    for (const auto& [squared, cluster] : nearby) total += 1.0 / std::max(squared, min_squared);
    for (const auto& [squared, cluster] : nearby) {
      weights.clusters.push_back(cluster);
      weights.weights.push_back((1.0 / std::max(squared, min_squared)) / total);
    }
    weights.offsets.push_back(static_cast<std::uint32_t>(weights.clusters.size()));
  }
  return weights;
}

namespace {
void check_sizes(const SkinningWeights& weights, std::size_t vertex_count, std::size_t output_count,
                 std::size_t frame_count) {
  if (weights.vertex_count() != vertex_count || output_count != vertex_count)
    throw Error("skinning: weights for " + std::to_string(weights.vertex_count()) + " vertices, given " +
                std::to_string(vertex_count) + " rest and " + std::to_string(output_count) + " output vertices");
  for (std::int32_t cluster : weights.clusters)
    if (cluster < 0 || static_cast<std::size_t>(cluster) >= frame_count)
      throw Error("skinning: weights name cluster " + std::to_string(cluster) + " but " + std::to_string(frame_count) +
                  " cluster frames were given");
}
}  // namespace

void apply_skinning(const SkinningWeights& weights, std::span<const Eigen::Vector3d> rest_vertices,
                    std::span<const Eigen::Vector3d> rest_cluster_centers, std::span<const Pose> cluster_frames,
                    std::span<Eigen::Vector3d> out_vertices) {
  check_sizes(weights, rest_vertices.size(), out_vertices.size(), cluster_frames.size());
  if (rest_cluster_centers.size() != cluster_frames.size())
    throw Error("skinning: " + std::to_string(rest_cluster_centers.size()) + " rest centres but " +
                std::to_string(cluster_frames.size()) + " cluster frames");
  for (std::size_t v = 0; v < rest_vertices.size(); ++v) {
    Eigen::Vector3d blended = Eigen::Vector3d::Zero();
    for (std::uint32_t e = weights.offsets[v]; e < weights.offsets[v + 1]; ++e) {
      const auto c = static_cast<std::size_t>(weights.clusters[e]);
      blended += weights.weights[e] * cluster_frames[c].apply(rest_vertices[v] - rest_cluster_centers[c]);
    }
    out_vertices[v] = blended;
  }
}

void apply_skinning_to_normals(const SkinningWeights& weights, std::span<const Eigen::Vector3d> rest_normals,
                               std::span<const Pose> cluster_frames, std::span<Eigen::Vector3d> out_normals) {
  check_sizes(weights, rest_normals.size(), out_normals.size(), cluster_frames.size());
  for (std::size_t v = 0; v < rest_normals.size(); ++v) {
    Eigen::Vector3d blended = Eigen::Vector3d::Zero();
    for (std::uint32_t e = weights.offsets[v]; e < weights.offsets[v + 1]; ++e)
      blended +=
          weights.weights[e] * cluster_frames[static_cast<std::size_t>(weights.clusters[e])].rotate(rest_normals[v]);
    const double length = blended.norm();
    out_normals[v] = length > 0.0 ? Eigen::Vector3d(blended / length) : rest_normals[v];
  }
}
}  // namespace eti::geometry
