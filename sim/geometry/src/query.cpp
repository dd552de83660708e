// Closest surface point, world bounds and ray casts for every shape kind. Each works in the shape's local frame and
// maps the answer back to the world with the pose.
#include "eti/geometry/query.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "eti/common/error.hpp"

namespace eti::geometry {
namespace {
template <class... Handlers>
struct Overloaded : Handlers... {
  using Handlers::operator()...;
};
// Explicit guide: clang 14 (the fuzz preset) lacks C++20's deduction for aggregates.
template <class... Handlers>
Overloaded(Handlers...) -> Overloaded<Handlers...>;

using Vector3 = Eigen::Vector3d;
constexpr double kInfinity = std::numeric_limits<double>::infinity();

// ---- closest surface point (local frame) -------------------------------------------------------------------------

std::optional<SurfacePoint> closest_plane(const Plane& plane, const Vector3& p, double max_distance) {
  const double distance = plane.normal.dot(p) - plane.offset_m;
  if (distance > max_distance) return std::nullopt;
  return SurfacePoint{distance, p - distance * plane.normal, plane.normal};
}

std::optional<SurfacePoint> closest_sphere(const Sphere& sphere, const Vector3& p, double max_distance) {
  const double radius = p.norm();
  const double distance = radius - sphere.radius_m;
  if (distance > max_distance) return std::nullopt;
  const Vector3 normal = radius > 0.0 ? Vector3(p / radius) : Vector3::UnitY();  // centre: every direction is nearest
  return SurfacePoint{distance, sphere.radius_m * normal, normal};
}

std::optional<SurfacePoint> closest_box(const Box& box, const Vector3& p, double max_distance) {
  const Vector3& half = box.half_extents_m;
  const Vector3 clamped = p.cwiseMax(-half).cwiseMin(half);
  const Vector3 outside = p - clamped;
  const double outside_distance = outside.norm();
  if (outside_distance > 0.0) {
    if (outside_distance > max_distance) return std::nullopt;
    return SurfacePoint{outside_distance, clamped, outside / outside_distance};
  }
  // Inside: the nearest face is the one with the least slack.
  Eigen::Index axis = 0;
  const double distance = (p.cwiseAbs() - half).maxCoeff(&axis);
  const double side = p[axis] >= 0.0 ? 1.0 : -1.0;
  Vector3 point = p;
  point[axis] = side * half[axis];
  return SurfacePoint{distance, point, side * Vector3::Unit(axis)};
}

std::optional<SurfacePoint> closest_capsule(const Capsule& capsule, const Vector3& p, double max_distance) {
  const Vector3 on_axis(std::clamp(p.x(), -capsule.half_length_m, capsule.half_length_m), 0.0, 0.0);
  const Vector3 offset = p - on_axis;
  const double radius = offset.norm();
  const double distance = radius - capsule.radius_m;
  if (distance > max_distance) return std::nullopt;
  const Vector3 normal = radius > 0.0 ? Vector3(offset / radius) : Vector3::UnitY();  // on the axis: any radial way
  return SurfacePoint{distance, on_axis + capsule.radius_m * normal, normal};
}

std::optional<SurfacePoint> closest_hull(const ConvexHull& hull, const Vector3& p, double max_distance) {
  std::size_t plane_index = 0;
  const double plane_distance = hull.plane_distance(p, &plane_index);
  const FacePlane& plane = hull.planes()[plane_index];
  if (plane_distance <= 0.0)  // inside a convex body the nearest boundary point is on the nearest face plane
    return SurfacePoint{plane_distance, p - plane_distance * plane.normal, plane.normal};
  if (plane_distance > max_distance) return std::nullopt;  // the plane distance is a lower bound outside
  const std::optional<MeshClosestPoint> closest = hull.surface().closest_point(p, max_distance);
  if (!closest) return std::nullopt;
  const double distance = std::sqrt(closest->squared_distance_m2);
  const Vector3 normal = distance > 0.0 ? Vector3((p - closest->point) / distance) : plane.normal;
  return SurfacePoint{distance, closest->point, normal};
}

std::optional<SurfacePoint> closest_mesh(const TriangleMesh& mesh, const Vector3& p, double max_distance) {
  MeshClosestPoint closest;
  if (const std::optional<MeshClosestPoint> near = mesh.closest_point(p, std::max(max_distance, 0.0))) {
    closest = *near;
  } else {
    // Nothing within reach: only a closed mesh's interior can still answer (deep penetration). Ray casts reject
    // far-outside points cheaply; the unbounded search and the pseudo-normal sign decide the rest.
    if (!mesh.is_closed() || !mesh.contains_by_rays(p)) return std::nullopt;
    closest = *mesh.closest_point(p);
  }
  const double distance = std::sqrt(closest.squared_distance_m2);
  const Vector3 pseudo_normal = mesh.pseudo_normal(closest);
  const Vector3 away = p - closest.point;
  if (!mesh.is_closed()) {  // a two-sided sheet: unsigned distance, normal toward the query side
    if (distance > max_distance) return std::nullopt;
    const Vector3 normal = distance > 0.0 ? Vector3(away / distance) : pseudo_normal;
    return SurfacePoint{distance, closest.point, normal};
  }
  const bool inside = away.dot(pseudo_normal) < 0.0;
  const double signed_distance = inside ? -distance : distance;
  if (signed_distance > max_distance) return std::nullopt;
  const Vector3 normal = distance > 0.0 ? Vector3((inside ? -away : away) / distance) : pseudo_normal;
  return SurfacePoint{signed_distance, closest.point, normal};
}

std::optional<SurfacePoint> closest_grid(const SignedDistanceGrid& grid, const Vector3& p, double max_distance) {
  if (grid.lower_bound(p) > max_distance) return std::nullopt;  // the same answer, without the eight corners
  Vector3 gradient;
  const double distance = grid.value_and_gradient(p, gradient);
  if (distance > max_distance) return std::nullopt;
  const double length = gradient.norm();
  const Vector3 normal = length > 0.0 ? Vector3(gradient / length) : Vector3::UnitY();  // flat spot: any way out
  return SurfacePoint{distance, p - distance * normal, normal};
}

// ---- ray casts (local frame, unit direction) ---------------------------------------------------------------------

struct LocalHit {
  double t;
  Vector3 normal;
  std::int32_t triangle = -1;
  std::int32_t label = -1;
};

// Roots of t^2 + 2 b t + c = 0 in ascending order; false when there are none.
bool solve_half_quadratic(double b, double c, double& t0, double& t1) {
  const double discriminant = b * b - c;
  if (discriminant < 0.0) return false;
  const double root = std::sqrt(discriminant);
  t0 = -b - root;
  t1 = -b + root;
  return true;
}

// First root >= 0 of a sphere crossing (entry when outside, exit when inside).
std::optional<double> first_sphere_crossing(const Vector3& center, double radius, const Vector3& o, const Vector3& d) {
  const Vector3 relative = o - center;
  double t0 = 0.0, t1 = 0.0;
  if (!solve_half_quadratic(relative.dot(d), relative.squaredNorm() - radius * radius, t0, t1)) return std::nullopt;
  if (t0 >= 0.0) return t0;
  if (t1 >= 0.0) return t1;
  return std::nullopt;
}

std::optional<LocalHit> ray_plane(const Plane& plane, const Vector3& o, const Vector3& d, double max_t) {
  const double approach = plane.normal.dot(d);
  if (approach == 0.0) return std::nullopt;
  const double t = -(plane.normal.dot(o) - plane.offset_m) / approach;
  if (t < 0.0 || t > max_t) return std::nullopt;
  return LocalHit{t, plane.normal};
}

std::optional<LocalHit> ray_sphere(const Sphere& sphere, const Vector3& o, const Vector3& d, double max_t) {
  const std::optional<double> t = first_sphere_crossing(Vector3::Zero(), sphere.radius_m, o, d);
  if (!t || *t > max_t) return std::nullopt;
  return LocalHit{*t, (o + *t * d) / sphere.radius_m};
}

std::optional<LocalHit> ray_box(const Box& box, const Vector3& o, const Vector3& d, double max_t) {
  double t_near = -kInfinity, t_far = kInfinity;
  int near_axis = 0, far_axis = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const double h = box.half_extents_m[axis];
    if (d[axis] == 0.0) {
      if (std::abs(o[axis]) > h) return std::nullopt;
      continue;
    }
    double t0 = (-h - o[axis]) / d[axis];
    double t1 = (h - o[axis]) / d[axis];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) {
      t_near = t0;
      near_axis = axis;
    }
    if (t1 < t_far) {
      t_far = t1;
      far_axis = axis;
    }
  }
  if (t_near > t_far || t_far < 0.0) return std::nullopt;
  const bool from_inside = t_near < 0.0;
  const double t = from_inside ? t_far : t_near;
  const int axis = from_inside ? far_axis : near_axis;
  if (t > max_t) return std::nullopt;
  const double side = (o[axis] + t * d[axis]) >= 0.0 ? 1.0 : -1.0;
  return LocalHit{t, side * Vector3::Unit(axis)};
}

std::optional<LocalHit> ray_capsule(const Capsule& capsule, const Vector3& o, const Vector3& d, double max_t) {
  const double radius = capsule.radius_m;
  const double half = capsule.half_length_m;
  std::optional<LocalHit> best;
  const auto consider = [&](double t, const Vector3& normal) {
    if (t >= 0.0 && t <= max_t && (!best || t < best->t)) best = LocalHit{t, normal};
  };
  // Cylinder side |(y, z)| = radius for |x| <= half.
  const double a = d.y() * d.y() + d.z() * d.z();
  if (a > 0.0) {
    double t0 = 0.0, t1 = 0.0;
    const double b = (o.y() * d.y() + o.z() * d.z()) / a;
    const double c = (o.y() * o.y() + o.z() * o.z() - radius * radius) / a;
    if (solve_half_quadratic(b, c, t0, t1))
      for (double t : {t0, t1}) {
        const Vector3 hit = o + t * d;
        if (std::abs(hit.x()) <= half) consider(t, Vector3(0.0, hit.y(), hit.z()) / radius);
      }
  }
  // End caps: the outer halves of the spheres at +-half.
  for (double side : {-1.0, 1.0}) {
    const Vector3 center(side * half, 0.0, 0.0);
    const Vector3 relative = o - center;
    double t0 = 0.0, t1 = 0.0;
    if (!solve_half_quadratic(relative.dot(d), relative.squaredNorm() - radius * radius, t0, t1)) continue;
    for (double t : {t0, t1}) {
      const Vector3 hit = o + t * d;
      if (side * hit.x() >= half) consider(t, (hit - center) / radius);
    }
  }
  return best;
}

std::optional<LocalHit> ray_mesh(const TriangleMesh& mesh, const Vector3& o, const Vector3& d, double max_t) {
  const std::optional<MeshRayHit> hit = mesh.ray_cast(o, d, max_t);
  if (!hit) return std::nullopt;
  return LocalHit{hit->t_m, hit->face_normal, hit->triangle, mesh.label(hit->triangle)};
}

std::optional<LocalHit> ray_grid(const SignedDistanceGrid& grid, const Vector3& o, const Vector3& d, double max_t) {
  // Clip to the grid box, then march with steps of the (roughly 1-Lipschitz) field value, never shorter than a
  // twentieth of a cell, and bisect the first sign change.
  const Aabb& box = grid.bounds();
  double t_enter = 0.0, t_exit = max_t;
  for (int axis = 0; axis < 3; ++axis) {
    if (d[axis] == 0.0) {
      if (o[axis] < box.min[axis] || o[axis] > box.max[axis]) return std::nullopt;
      continue;
    }
    double t0 = (box.min[axis] - o[axis]) / d[axis];
    double t1 = (box.max[axis] - o[axis]) / d[axis];
    if (t0 > t1) std::swap(t0, t1);
    t_enter = std::max(t_enter, t0);
    t_exit = std::min(t_exit, t1);
  }
  if (t_enter > t_exit) return std::nullopt;
  const double min_step = 0.05 * grid.spacing();
  double t_previous = t_enter;
  double value_previous = grid.value(o + t_enter * d);
  if (value_previous == 0.0) {
    Vector3 gradient;
    grid.value_and_gradient(o + t_enter * d, gradient);
    const double length = gradient.norm();
    return LocalHit{t_enter, length > 0.0 ? Vector3(gradient / length) : Vector3(-d)};
  }
  const bool start_inside = value_previous < 0.0;
  while (t_previous < t_exit) {
    const double t = std::min(t_exit, t_previous + std::max(0.9 * std::abs(value_previous), min_step));
    const double value = grid.value(o + t * d);
    if ((value < 0.0) != start_inside || value == 0.0) {
      double low = t_previous, high = t;
      for (int iteration = 0; iteration < 60 && high - low > 1e-12 * grid.spacing(); ++iteration) {
        const double middle = 0.5 * (low + high);
        if ((grid.value(o + middle * d) < 0.0) == start_inside)
          low = middle;
        else
          high = middle;
      }
      Vector3 gradient;
      grid.value_and_gradient(o + high * d, gradient);
      const double length = gradient.norm();
      return LocalHit{high, length > 0.0 ? Vector3(gradient / length) : Vector3(-d)};
    }
    t_previous = t;
    value_previous = value;
  }
  return std::nullopt;
}
}  // namespace

std::optional<SurfacePoint> closest_surface(const ShapeGeometry& shape, const Pose& pose,
                                            const Eigen::Vector3d& world_point, double max_distance_m) {
  if (!world_point.allFinite()) throw Error("closest_surface: query point is not finite");
  if (std::isnan(max_distance_m)) throw Error("closest_surface: max distance is NaN");
  const Vector3 p = pose.inverse_apply(world_point);
  const std::optional<SurfacePoint> local =
      std::visit(Overloaded{
                     [&](const Plane& s) { return closest_plane(s, p, max_distance_m); },
                     [&](const Sphere& s) { return closest_sphere(s, p, max_distance_m); },
                     [&](const Box& s) { return closest_box(s, p, max_distance_m); },
                     [&](const Capsule& s) { return closest_capsule(s, p, max_distance_m); },
                     [&](const ConvexHullShape& s) { return closest_hull(*s, p, max_distance_m); },
                     [&](const TriangleMeshShape& s) { return closest_mesh(*s, p, max_distance_m); },
                     [&](const SignedDistanceGridShape& s) { return closest_grid(*s, p, max_distance_m); },
                 },
                 shape);
  if (!local) return std::nullopt;
  return SurfacePoint{local->signed_distance_m, pose.apply(local->point), pose.rotate(local->normal)};
}

namespace {
Aabb transformed_box(const Aabb& local, const Pose& pose) {
  const Eigen::Matrix3d rotation = pose.orientation.toRotationMatrix();
  const Vector3 center = pose.apply(local.center());
  const Vector3 half = rotation.cwiseAbs() * (0.5 * local.extent());
  return {center - half, center + half};
}
}  // namespace

Aabb world_aabb(const ShapeGeometry& shape, const Pose& pose) {
  return std::visit(Overloaded{
                        [&](const Plane& plane) {
                          Aabb box = Aabb::everything();
                          const Vector3 normal = pose.rotate(plane.normal);
                          const double offset = plane.offset_m + normal.dot(pose.position);
                          for (int axis = 0; axis < 3; ++axis) {
                            if (std::abs(std::abs(normal[axis]) - 1.0) > 1e-12) continue;
                            if (normal[axis] > 0.0)
                              box.max[axis] = offset / normal[axis];
                            else
                              box.min[axis] = offset / normal[axis];
                          }
                          return box;
                        },
                        [&](const Sphere& sphere) {
                          return Aabb{pose.position - Vector3::Constant(sphere.radius_m),
                                      pose.position + Vector3::Constant(sphere.radius_m)};
                        },
                        [&](const Box& box) {
                          return transformed_box({-box.half_extents_m, box.half_extents_m}, pose);
                        },
                        [&](const Capsule& capsule) {
                          const Vector3 axis = pose.rotate(Vector3(capsule.half_length_m, 0.0, 0.0));
                          const Vector3 a = pose.position - axis;
                          const Vector3 b = pose.position + axis;
                          return Aabb{a.cwiseMin(b) - Vector3::Constant(capsule.radius_m),
                                      a.cwiseMax(b) + Vector3::Constant(capsule.radius_m)};
                        },
                        [&](const ConvexHullShape& hull) {
                          Aabb box;
                          for (const Vector3& vertex : hull->vertices()) box.expand(pose.apply(vertex));
                          return box;
                        },
                        [&](const TriangleMeshShape& mesh) { return transformed_box(mesh->bounds(), pose); },
                        [&](const SignedDistanceGridShape& grid) { return transformed_box(grid->bounds(), pose); },
                    },
                    shape);
}

std::optional<RayHit> ray_cast(const ShapeGeometry& shape, const Pose& pose, const Eigen::Vector3d& origin,
                               const Eigen::Vector3d& direction, double max_t_m) {
  if (!origin.allFinite() || !direction.allFinite()) throw Error("ray_cast: origin or direction is not finite");
  const double length = direction.norm();
  if (!(length > 0.0)) throw Error("ray_cast: direction is zero");
  if (!(max_t_m >= 0.0)) throw Error("ray_cast: max_t must be >= 0, got " + std::to_string(max_t_m));
  const Vector3 o = pose.inverse_apply(origin);
  const Vector3 d = pose.inverse_rotate(direction / length);
  const std::optional<LocalHit> hit =
      std::visit(Overloaded{
                     [&](const Plane& s) { return ray_plane(s, o, d, max_t_m); },
                     [&](const Sphere& s) { return ray_sphere(s, o, d, max_t_m); },
                     [&](const Box& s) { return ray_box(s, o, d, max_t_m); },
                     [&](const Capsule& s) { return ray_capsule(s, o, d, max_t_m); },
                     [&](const ConvexHullShape& s) {
                       std::optional<LocalHit> h = ray_mesh(s->surface(), o, d, max_t_m);
                       if (h) h->triangle = h->label = -1;  // hull triangles are an implementation detail
                       return h;
                     },
                     [&](const TriangleMeshShape& s) { return ray_mesh(*s, o, d, max_t_m); },
                     [&](const SignedDistanceGridShape& s) { return ray_grid(*s, o, d, max_t_m); },
                 },
                 shape);
  if (!hit) return std::nullopt;
  return RayHit{hit->t, origin + hit->t * (direction / length), pose.rotate(hit->normal), hit->triangle, hit->label};
}
}  // namespace eti::geometry
