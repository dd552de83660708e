#pragma once
// Linear-blend skinning of a render mesh to shape-matching clusters (seed 5.4.2): each vertex follows the clusters
// whose rest centres are within a radius, weighted by inverse squared distance.
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "eti/geometry/pose.hpp"

namespace eti::geometry {
struct SkinningOptions {
  double radius_m = 0.0;   // clusters with rest centre within this distance influence a vertex (> 0)
  int max_influences = 0;  // keep only the nearest N (0 = all within radius)
  /// Distances below this are treated as this (avoids the 1/d^2 singularity; default 1e-3 * radius when <= 0).
  double min_distance_m = 0.0;
};

/// Sparse weights: vertex v uses entries [offsets[v], offsets[v+1]) of `clusters` / `weights`; weights sum to 1.
/// A vertex with no cluster within the radius gets its nearest cluster with weight 1.
struct SkinningWeights {
  std::vector<std::uint32_t> offsets;  // vertex_count + 1 entries
  std::vector<std::int32_t> clusters;
  std::vector<double> weights;
  std::size_t vertex_count() const { return offsets.empty() ? 0 : offsets.size() - 1; }
};

SkinningWeights compute_skinning_weights(std::span<const Eigen::Vector3d> rest_vertices,
                                         std::span<const Eigen::Vector3d> rest_cluster_centers,
                                         const SkinningOptions& options);

/// Current vertex positions: v = sum_c w_c (R_c (v0 - c0_c) + x_c), where cluster c's frame has position x_c (its
/// current centre) and orientation R_c (its shape-matching rotation). Throws eti::Error on size mismatches.
void apply_skinning(const SkinningWeights& weights, std::span<const Eigen::Vector3d> rest_vertices,
                    std::span<const Eigen::Vector3d> rest_cluster_centers, std::span<const Pose> cluster_frames,
                    std::span<Eigen::Vector3d> out_vertices);

/// Current unit normals: n = normalize(sum_c w_c R_c n0).
void apply_skinning_to_normals(const SkinningWeights& weights, std::span<const Eigen::Vector3d> rest_normals,
                               std::span<const Pose> cluster_frames, std::span<Eigen::Vector3d> out_normals);
}  // namespace eti::geometry
