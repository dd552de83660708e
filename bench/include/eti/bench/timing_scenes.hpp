#pragma once
// The particle engine's timing scenes (`eti bench sim`, `eti bench threads`): a cloth, a soft block and a dam break,
// each with its error figure, the cloth and the dam break at any multiple of their particle counts.
#include <cstdint>
#include <functional>
#include <string>

#include "eti/sim/model.hpp"
#include "eti/sim/state.hpp"

namespace eti::bench {
struct TimingScene {
  std::string name;
  eti::sim::Model model;
  std::string error_name;
  std::function<double(const eti::sim::Model&, const eti::sim::State&)> error;  // the error figure after a step
};

/// 64 x 64 cloth held at two corners (hung by its last row: the same cloth numbered from its free edge), or about
/// `particle_factor` times as many particles on a square grid of the same spacing.
TimingScene cloth_timing_scene(bool hung_by_last_row, double particle_factor = 1.0);
/// 20 x 15 x 20 = 6,000 particles in overlapping shape-matching clusters dropped on a floor.
TimingScene soft_block_timing_scene();
/// 15 x 20 x 15 = 4,500 water particles released at one end of a box, or about `particle_factor` times as many in
/// a proportionally larger column and box.
TimingScene dam_break_timing_scene(double particle_factor = 1.0);

struct TimingRun {
  double ms_per_step = 0.0;
  double worst_error = 0.0;
  std::uint64_t final_hash = 0;
};

/// Steps the scene `frames` times from rest at `threads` threads; throws eti::Error when the solver fails.
TimingRun time_scene(const TimingScene& scene, int threads, int frames);
}  // namespace eti::bench
