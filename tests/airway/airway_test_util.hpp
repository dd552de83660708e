#pragma once
// Scenes shared by the airway tests (built once per test process).
#include <algorithm>
#include <functional>
#include <string>

#include "eti/airway/scene.hpp"
#include "eti/schema/scene.hpp"
#include "eti/sim/step.hpp"

namespace eti::airway::testing {
inline schema::SceneDescription builtin(const char* name) {
  return schema::parse_scene(schema::builtin_scene_text(name), name);
}
inline const AirwayScene& term_scene() {
  static const AirwayScene scene = build_airway_scene(builtin("term-default"));
  return scene;
}
/// A scene file shipped in scenes/ (not built in), read strictly.
inline schema::SceneDescription shipped_scene(const std::string& name) {
  const std::string path = std::string(ETI_SOURCE_DIR) + "/scenes/" + name + ".json";
  return schema::parse_scene(schema::load_scene_text(path), path);
}
/// scenes/term-coarse.json: the term scene on a 2 mm lattice (about a third of the particles), for the dynamic tests.
inline const AirwayScene& coarse_term_scene() {
  static const AirwayScene scene = build_airway_scene(shipped_scene("term-coarse"));
  return scene;
}

/// Largest distance of the particles in [first, first + count) from where they were in `reference`.
inline double max_displacement(const sim::State& state, const std::vector<Eigen::Vector3d>& reference,
                               std::int32_t first, std::int32_t count) {
  double worst = 0.0;
  for (std::int32_t i = first; i < first + count; ++i)
    worst = std::max(worst,
                     (state.positions_m[static_cast<std::size_t>(i)] - reference[static_cast<std::size_t>(i)]).norm());
  return worst;
}

/// Steps `frames` frames with the tools and controls `drive(frame)` returns; fails the test on a solver failure.
inline bool run(const AirwayScene& scene, sim::State& state, int frames,
                const std::function<std::pair<Controls, InstrumentPoses>(int)>& drive,
                const std::function<void(const sim::State&)>& after_each = {}) {
  for (int f = 0; f < frames; ++f) {
    const auto [controls, tools] = drive(f);
    if (sim::step(scene.model, state, make_step_inputs(scene, state, controls, tools)) != sim::SolverStatus::ok)
      return false;
    if (after_each) after_each(state);
  }
  return true;
}
}  // namespace eti::airway::testing
