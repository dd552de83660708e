#pragma once
// Closest points between a line segment and a triangle, in closed form: the narrowphase of a capsule (a segment
// swept by a sphere) against a triangle mesh, which Bullet would otherwise answer with GJK per triangle.
#include <Eigen/Core>

namespace eti::interaction {
struct SegmentTriangleClosest {
  Eigen::Vector3d on_segment = Eigen::Vector3d::Zero();
  Eigen::Vector3d on_triangle = Eigen::Vector3d::Zero();
  double distance_m = 0.0;  // |on_segment - on_triangle|; 0 when the segment pierces or touches the triangle
  bool crosses = false;     // the segment passes through the triangle's interior or boundary
};

/// Exact closest points between segment [p0, p1] and triangle (a, b, c). Degenerate inputs are allowed: a zero-length
/// segment is a point, a zero-area triangle is answered by its edges. Among equally close pairs the first found in a
/// fixed order is returned (deterministic).
SegmentTriangleClosest closest_segment_triangle(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                                const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                                const Eigen::Vector3d& c);

/// Closest points between segments [p0, p1] and [q0, q1] (either may be a point).
struct SegmentSegmentClosest {
  Eigen::Vector3d on_first = Eigen::Vector3d::Zero();
  Eigen::Vector3d on_second = Eigen::Vector3d::Zero();
  double distance_m = 0.0;
};
SegmentSegmentClosest closest_segment_segment(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                              const Eigen::Vector3d& q0, const Eigen::Vector3d& q1);

/// The closest point of triangle (a, b, c) to `point` (a zero-area triangle: the closest point of its edges).
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& point, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c);
}  // namespace eti::interaction
