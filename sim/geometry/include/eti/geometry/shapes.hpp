#pragma once
// Collision shape geometry in its local frame. A shape's pose (sim's business) places it in the world.
// Small shapes are held by value; hulls, meshes and grids are immutable and shared by pointer, so copying a
// ShapeGeometry (e.g. into a compiled Model) is cheap.
#include <Eigen/Core>
#include <memory>
#include <variant>

#include "eti/geometry/convex_hull.hpp"
#include "eti/geometry/sdf_grid.hpp"
#include "eti/geometry/triangle_mesh.hpp"

namespace eti::geometry {
/// Half-space { x : normal . x <= offset_m } (local frame); the surface is normal . x == offset_m.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();  // unit, pointing out of the solid
  double offset_m = 0.0;
};

struct Sphere {
  double radius_m = 0.0;
};

/// Centred at the local origin.
struct Box {
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Zero();
};

/// Segment from (-half_length, 0, 0) to (+half_length, 0, 0) in local coordinates, swept by a sphere of radius_m.
struct Capsule {
  double radius_m = 0.0;
  double half_length_m = 0.0;
};

using ConvexHullShape = std::shared_ptr<const ConvexHull>;
using TriangleMeshShape = std::shared_ptr<const TriangleMesh>;  // closed -> solid; open -> thin two-sided sheet
using SignedDistanceGridShape = std::shared_ptr<const SignedDistanceGrid>;

using ShapeGeometry =
    std::variant<Plane, Sphere, Box, Capsule, ConvexHullShape, TriangleMeshShape, SignedDistanceGridShape>;

/// Throws eti::Error naming the problem when a shape is unusable (non-positive radius, null pointer, non-unit
/// plane normal...). Call once when a scene is compiled; queries then assume valid shapes.
void validate_shape(const ShapeGeometry& shape);
/// A short name for messages ("plane", "sphere", "box", "capsule", "convex_hull", "triangle_mesh", "sdf_grid").
const char* shape_kind_name(const ShapeGeometry& shape);
}  // namespace eti::geometry
