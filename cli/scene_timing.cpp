#include "scene_timing.hpp"

#include <algorithm>

namespace eti::cli {
SceneTiming time_scene_frames(const eti::airway::AirwayScene& scene, int frames, int threads) {
  eti::sim::State state = eti::sim::initial_state(scene.model);
  eti::sim::ExecutionOptions execution;
  execution.threads = threads;
  execution.compute_residuals = false;
  SceneTiming t;
  for (int f = 0; f < frames; ++f) {
    eti::airway::Controls controls;
    controls.jaw_opening_rad = std::min(1.0, f / 60.0) * scene.limits.jaw_opening.max_rad;
    eti::sim::step(scene.model, state, eti::airway::make_step_inputs(scene, state, controls, {}), execution);
    if (!state.ok()) break;
    ++t.frames_stepped;
    t.total_ms += state.timing.total_ms;
    t.collide_ms += state.timing.collision_detection_ms;
    t.constraints_ms += state.timing.constraints_ms;
    t.velocities_ms += state.timing.velocity_update_ms;
    t.capped_rows += state.neighbour_capped_rows;
  }
  const double n = std::max(1, t.frames_stepped);
  t.total_ms /= n, t.collide_ms /= n, t.constraints_ms /= n, t.velocities_ms /= n;
  for (const auto& counters : state.emitter_counters) t.active_saliva += counters.active;
  t.status = eti::sim::status_name(state.status);
  t.state_hash = eti::sim::state_hash(state);
  return t;
}
}  // namespace eti::cli
