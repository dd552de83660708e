#pragma once
// Watertightness and orientation check of a triangle mesh, with its enclosed volume and area.
#include <cstddef>

#include "eti/geometry/triangle_mesh.hpp"

namespace eti::geometry {
struct MeshCheck {
  std::size_t boundary_edges = 0;        // edges used by one triangle only
  std::size_t non_manifold_edges = 0;    // edges used by three or more triangles
  std::size_t misoriented_edges = 0;     // edges used twice in the same direction
  std::size_t degenerate_triangles = 0;  // repeated indices or zero area
  double volume_m3 = 0.0;                // signed volume by the divergence theorem (> 0 when outward)
  double area_m2 = 0.0;
  /// Closed, consistently oriented, outward (positive volume), no degenerate triangles.
  bool watertight() const {
    return boundary_edges == 0 && non_manifold_edges == 0 && misoriented_edges == 0 && degenerate_triangles == 0 &&
           volume_m3 > 0.0;
  }
};

/// Throws eti::Error for out-of-range indices.
MeshCheck check_mesh(const MeshData& mesh);
}  // namespace eti::geometry
