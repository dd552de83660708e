#pragma once
// Problem 4, the soft block of overlapping shape-matching clusters.
#include <string>

#include "eti/bench/problem.hpp"

namespace eti::bench {
struct BlockCompression {
  double compression_m = 0.0;         // height lost under the load (own weight subtracted)
  double effective_modulus_Pa = 0.0;  // E = F L / (A delta)
  double linearity = 0.0;             // delta(2F) / (2 delta(F)); 1 for a linear material
  double volume_error = 0.0;          // |V/V0 - 1| under the load
  double ms_per_frame = 0.0;
};
BlockCompression block_compression(const SolverPoint& point, double load_kg);

struct BlockSqueeze {
  double squeezed_height_ratio = 0.0;  // highest particle / rest top while held at 10 %
  double recovery = 0.0;               // height after release / rest height
  double final_volume_ratio = 0.0;
  bool finite = false;
  std::string failure;  // engine failure message (empty when it ran through)
};
BlockSqueeze block_squeeze(const SolverPoint& point);
double soft_block_height_m();
Problem soft_block_problem();
}  // namespace eti::bench
