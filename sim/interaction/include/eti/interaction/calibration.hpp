#pragma once
// Registration of a device's space into world space from corresponding points (seed 5.2, eq. 5.1): the rotation R
// and translation t minimizing sum_i |R p_i + t - q_i|^2, by SVD of the cross-covariance (Arun et al. 1987 / Kabsch,
// with the reflection fix so that det R = +1).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "eti/geometry/pose.hpp"

namespace eti::interaction {
struct PointPair {
  Eigen::Vector3d device_m;  // p_i: the point in the device's space
  Eigen::Vector3d world_m;   // q_i: the same point in world space
};

struct RigidFit {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
  double rms_residual_m = 0.0;  // sqrt(mean |R p_i + t - q_i|^2)
  double max_residual_m = 0.0;
  std::size_t pair_count = 0;

  eti::geometry::Pose pose() const;
};

/// Least-squares rigid transform from device to world. Throws eti::Error for fewer than 3 pairs, non-finite
/// coordinates, or device points that are (nearly) collinear, where the rotation about their line is undetermined.
RigidFit fit_rigid_transform(const std::vector<PointPair>& pairs);

/// Reads `device_x,device_y,device_z,world_x,world_y,world_z` rows (metres). A first line that is not numeric is a
/// header; blank lines and lines starting with '#' are skipped. Throws eti::Error naming the file and line.
std::vector<PointPair> read_point_pairs_csv(const std::string& path);
/// Same, from text (for tests); `source` names it in messages.
std::vector<PointPair> parse_point_pairs_csv(const std::string& text, const std::string& source);
}  // namespace eti::interaction
