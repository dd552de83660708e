#pragma once
// The solve plan for distance, particle-attachment and bending constraints: packed rows in solve order, split into
// particle blocks. The particles are cut into `block_count` contiguous index ranges (fixed by the model alone); a
// constraint whose movable particles all lie in one block is that block's, the rest are boundary constraints.
// Blocks share no movable particle, so they can run on any thread in any order and give the same bits; each block
// runs Gauss-Seidel in the model's colour order (colour by colour, as the coloured solver did: a plain sweep in
// constraint order marches across a cloth in one direction and, with a pinned corner, pumps energy into it until it
// explodes), then the boundary constraints run serially in the same order.
// Per iteration that is one parallel region and two barriers, whatever the number of colours.
#include <cstdint>
#include <vector>

namespace eti::sim::detail {
/// A distance or particle attachment row (list 0: Model::distances, 1: Model::particle_attachments).
struct PackedDistance {
  std::int32_t a, b;
  double w_a, w_b;
  double rest_m;
  double stretch_value, compress_value;  // k (PBD) or compliance (XPBD)
  std::uint8_t stretch_pbd, compress_pbd;
  std::uint8_t list;
  std::int32_t index;  // in its Model list
};
struct PackedBending {
  std::int32_t i1, i2, i3, i4;  // wing_a, wing_b, edge_a, edge_b
  double w1, w2, w3, w4;
  double rest_rad;
  double value;
  std::uint8_t pbd;
  std::int32_t index;
};
struct GaussSeidelPlan {
  int block_count = 1;
  // Rows of block b: [starts[b], starts[b + 1]); boundary rows: [starts[block_count], starts[block_count + 1]).
  std::vector<std::int32_t> distance_starts, bending_starts;
  std::vector<PackedDistance> distances;
  std::vector<PackedBending> bendings;
  // At the first row of a group: 4 or 2 rows k.. of one range that share no movable particle, projected side by side;
  // else 1.
  std::vector<std::uint8_t> bending_lanes;
  std::vector<double> distance_lambdas, bending_lambdas;  // in packed order
};
}  // namespace eti::sim::detail
