// A rectangular cloth: a grid of particles, distance constraints on the triangle edges, bending on interior edges.
#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "eti/sim/builder.hpp"

namespace eti::sim {
ClothIndices add_cloth(ModelBuilder& builder, const ClothSpec& spec) {
  if (spec.nx < 2 || spec.ny < 2)
    throw Error(fmt::format("cloth: needs at least 2 x 2 nodes, got {} x {}", spec.nx, spec.ny));
  if (!(spec.spacing_m > 0.0)) throw Error("cloth: spacing_m must be > 0");
  ClothIndices indices;
  indices.first_particle = static_cast<std::int32_t>(builder.particle_count());
  auto node = [&](int i, int j) { return indices.first_particle + j * spec.nx + i; };
  for (int j = 0; j < spec.ny; ++j)
    for (int i = 0; i < spec.nx; ++i)
      builder.add_particle(spec.origin_m + Eigen::Vector3d(i * spec.spacing_m, 0.0, j * spec.spacing_m),
                           spec.particle_mass_kg, spec.phase);
  // Each quad (i, j) splits along the diagonal (i, j)-(i+1, j+1) into triangles A = (00, 10, 11) and B = (00, 11, 01).
  bool first = true;
  auto distance = [&](std::int32_t a, std::int32_t b) {
    const std::int32_t index = builder.add_distance(a, b, spec.stretch);
    if (first) indices.first_distance = index;
    first = false;
    ++indices.distance_count;
  };
  for (int j = 0; j < spec.ny; ++j)
    for (int i = 0; i < spec.nx; ++i) {
      if (i + 1 < spec.nx) distance(node(i, j), node(i + 1, j));
      if (j + 1 < spec.ny) distance(node(i, j), node(i, j + 1));
      if (i + 1 < spec.nx && j + 1 < spec.ny) distance(node(i, j), node(i + 1, j + 1));
    }
  bool first_bend = true;
  auto bend = [&](std::int32_t wing_a, std::int32_t wing_b, std::int32_t edge_a, std::int32_t edge_b) {
    const std::int32_t index = builder.add_bending(wing_a, wing_b, edge_a, edge_b, spec.bending);
    if (first_bend) indices.first_bending = index;
    first_bend = false;
    ++indices.bending_count;
  };
  for (int j = 0; j + 1 < spec.ny; ++j)
    for (int i = 0; i + 1 < spec.nx; ++i) {
      bend(node(i + 1, j), node(i, j + 1), node(i, j), node(i + 1, j + 1));  // diagonal inside the quad
      if (i + 2 < spec.nx) bend(node(i, j), node(i + 2, j + 1), node(i + 1, j), node(i + 1, j + 1));  // vertical edge
      if (j + 2 < spec.ny) bend(node(i, j), node(i + 1, j + 2), node(i, j + 1), node(i + 1, j + 1));  // horizontal
    }
  return indices;
}
}  // namespace eti::sim
