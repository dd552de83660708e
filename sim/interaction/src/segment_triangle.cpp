#include "eti/interaction/segment_triangle.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <limits>

namespace eti::interaction {
namespace {
using Eigen::Vector3d;

// Squared lengths below this are points (1e-12 m): far below the float precision the rigid layer's meshes carry.
constexpr double point_length_sq_m2 = 1e-24;

// A triangle whose sine of its angle at `a` is below 1e-10 has no usable face: its edges answer for it.
bool degenerate(const Vector3d& ab, const Vector3d& ac, const Vector3d& normal) {
  const double ab2 = ab.squaredNorm(), ac2 = ac.squaredNorm();
  return ab2 <= point_length_sq_m2 || ac2 <= point_length_sq_m2 || normal.squaredNorm() <= 1e-20 * ab2 * ac2;
}

// Ericson, Real-Time Collision Detection 5.1.5, for a triangle with a non-zero area (every denominator is then
// a positive squared length or area).
Vector3d closest_on_face(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denominator = 1.0 / (va + vb + vc);
  return a + ab * (vb * denominator) + ac * (vc * denominator);
}

void keep_closer(SegmentTriangleClosest& best, const Vector3d& on_segment, const Vector3d& on_triangle) {
  const double distance = (on_segment - on_triangle).norm();
  if (distance < best.distance_m) {
    best.on_segment = on_segment;
    best.on_triangle = on_triangle;
    best.distance_m = distance;
  }
}
}  // namespace

SegmentSegmentClosest closest_segment_segment(const Vector3d& p0, const Vector3d& p1, const Vector3d& q0,
                                              const Vector3d& q1) {
  // Ericson 5.1.9.
  const Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= point_length_sq_m2 && e <= point_length_sq_m2) {
    // both points
  } else if (a <= point_length_sq_m2) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= point_length_sq_m2) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double denominator = a * e - b * b;  // >= 0; 0 for parallel segments (any s will do)
      s = denominator > 0.0 ? std::clamp((b * f - c * e) / denominator, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  SegmentSegmentClosest result;
  result.on_first = p0 + s * d1;
  result.on_second = q0 + t * d2;
  result.distance_m = (result.on_first - result.on_second).norm();
  return result;
}

Vector3d closest_point_on_triangle(const Vector3d& point, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a;
  if (!degenerate(ab, ac, ab.cross(ac))) return closest_on_face(point, a, b, c);
  Vector3d best = a;
  double best_sq = (point - a).squaredNorm();
  const Vector3d edges[3][2] = {{a, b}, {b, c}, {c, a}};
  for (const auto& edge : edges) {
    const SegmentSegmentClosest on_edge = closest_segment_segment(point, point, edge[0], edge[1]);
    if (on_edge.distance_m * on_edge.distance_m < best_sq) {
      best = on_edge.on_second;
      best_sq = on_edge.distance_m * on_edge.distance_m;
    }
  }
  return best;
}

SegmentTriangleClosest closest_segment_triangle(const Vector3d& p0, const Vector3d& p1, const Vector3d& a,
                                                const Vector3d& b, const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a;
  const Vector3d normal = ab.cross(ac);
  const bool has_face = !degenerate(ab, ac, normal);
  if (has_face) {
    // Does the segment pierce the face? (Unnormalised plane distances: only their signs and ratio matter.)
    const double s0 = normal.dot(p0 - a), s1 = normal.dot(p1 - a);
    if (((s0 <= 0.0 && s1 >= 0.0) || (s0 >= 0.0 && s1 <= 0.0)) && s0 != s1) {
      const Vector3d x = p0 + (s0 / (s0 - s1)) * (p1 - p0);
      if (ab.cross(x - a).dot(normal) >= 0.0 && (c - b).cross(x - b).dot(normal) >= 0.0 &&
          (a - c).cross(x - c).dot(normal) >= 0.0) {
        SegmentTriangleClosest hit;
        hit.on_segment = hit.on_triangle = x;
        hit.distance_m = 0.0;
        hit.crosses = true;
        return hit;
      }
    }
  }
  // Not pierced: the closest pair has a segment end on the triangle's side, or lies on one of its edges.
  SegmentTriangleClosest best;
  best.distance_m = std::numeric_limits<double>::infinity();
  if (has_face) {
    keep_closer(best, p0, closest_on_face(p0, a, b, c));
    keep_closer(best, p1, closest_on_face(p1, a, b, c));
  }
  const Vector3d edges[3][2] = {{a, b}, {b, c}, {c, a}};
  for (const auto& edge : edges) {
    const SegmentSegmentClosest pair = closest_segment_segment(p0, p1, edge[0], edge[1]);
    keep_closer(best, pair.on_first, pair.on_second);
  }
  best.crosses = best.distance_m == 0.0;
  return best;
}
}  // namespace eti::interaction
