#pragma once
// The timed run of an ETI scene shared by `eti scene time` and `eti bench scene`: the jaw opens over the first
// second (as a trial starts) and each phase's wall time is averaged over the frames that stepped.
#include <cstdint>

#include "eti/airway/scene.hpp"

namespace eti::cli {
struct SceneTiming {
  int frames_stepped = 0;
  double total_ms = 0, collide_ms = 0, constraints_ms = 0, velocities_ms = 0;  // per frame
  std::uint64_t capped_rows = 0;   // neighbour rows that hit the engine's cap, all frames
  std::int64_t active_saliva = 0;  // at the end
  const char* status = "ok";       // the engine's status at the end
  std::uint64_t state_hash = 0;    // shows that thread counts (and exact speed-ups) give the same state
};

SceneTiming time_scene_frames(const eti::airway::AirwayScene& scene, int frames, int threads);
}  // namespace eti::cli
