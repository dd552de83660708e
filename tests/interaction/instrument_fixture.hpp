#pragma once
// A constructed laryngoscope (three capsules) and bone block shared by the rigid-layer, haptics and probe tests.
#include <Eigen/Geometry>
#include <algorithm>
#include <vector>

#include "eti/geometry/mesh_builders.hpp"
#include "eti/interaction/rigid_layer.hpp"

namespace eti::interaction::testing {
/// Blade along local +x (tip at x = +0.04), handle rising along +y from the blade's heel.
inline std::vector<InstrumentCapsule> laryngoscope_capsules() {
  InstrumentCapsule blade_proximal{Pose::identity(), 0.004, 0.02};
  InstrumentCapsule blade_distal{Pose::identity(), 0.003, 0.01};
  blade_distal.local_pose.position = Eigen::Vector3d(0.03, 0.001, 0.0);
  InstrumentCapsule handle{Pose::identity(), 0.006, 0.03};
  handle.local_pose.position = Eigen::Vector3d(-0.02, 0.04, 0.0);
  handle.local_pose.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  return {blade_proximal, blade_distal, handle};
}

inline Pose pose_at(const Eigen::Vector3d& position) {
  Pose pose;
  pose.position = position;
  return pose;
}

/// A bone block whose top face is the plane y = 0 (x, z in [-0.05, 0.05]).
inline eti::geometry::MeshData bone_block() {
  eti::geometry::MeshData box = eti::geometry::make_box_mesh(Eigen::Vector3d(0.05, 0.05, 0.05), 4);
  eti::geometry::transform_mesh(box, pose_at(Eigen::Vector3d(0, -0.05, 0)));
  return box;
}

/// Depth (>= 0) of the instrument's capsules below the plane y = 0 at `pose`.
inline double depth_below_plane(const std::vector<InstrumentCapsule>& capsules, const Pose& pose) {
  double lowest = 1e9;
  for (const InstrumentCapsule& capsule : capsules) {
    const Pose placed = pose * capsule.local_pose;
    for (double end : {-1.0, 1.0}) {
      const Eigen::Vector3d point = placed.apply(Eigen::Vector3d(end * capsule.half_length_m, 0, 0));
      lowest = std::min(lowest, point.y() - capsule.radius_m);
    }
  }
  return std::max(0.0, -lowest);
}
}  // namespace eti::interaction::testing
