// Shape validation and names.
#include "eti/geometry/shapes.hpp"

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

void require_positive(double value, const char* what) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw Error(std::string(what) + " must be positive and finite, got " + std::to_string(value));
}
}  // namespace

const char* shape_kind_name(const ShapeGeometry& shape) {
  static constexpr const char* names[] = {"plane",       "sphere",        "box",     "capsule",
                                          "convex_hull", "triangle_mesh", "sdf_grid"};
  return names[shape.index()];
}

void validate_shape(const ShapeGeometry& shape) {
  std::visit(Overloaded{
                 [](const Plane& plane) {
                   if (!plane.normal.allFinite() || std::abs(plane.normal.norm() - 1.0) > 1e-9)
                     throw Error("plane: normal must be a unit vector");
                   if (!std::isfinite(plane.offset_m)) throw Error("plane: offset must be finite");
                 },
                 [](const Sphere& sphere) { require_positive(sphere.radius_m, "sphere: radius"); },
                 [](const Box& box) {
                   for (int axis = 0; axis < 3; ++axis) require_positive(box.half_extents_m[axis], "box: half extent");
                 },
                 [](const Capsule& capsule) {
                   require_positive(capsule.radius_m, "capsule: radius");
                   if (!(capsule.half_length_m >= 0.0) || !std::isfinite(capsule.half_length_m))
                     throw Error("capsule: half length must be finite and >= 0");
                 },
                 [](const ConvexHullShape& hull) {
                   if (!hull) throw Error("convex hull shape: null pointer");
                 },
                 [](const TriangleMeshShape& mesh) {
                   if (!mesh) throw Error("triangle mesh shape: null pointer");
                 },
                 [](const SignedDistanceGridShape& grid) {
                   if (!grid) throw Error("sdf grid shape: null pointer");
                 },
             },
             shape);
}
}  // namespace eti::geometry
