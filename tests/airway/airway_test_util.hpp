#pragma once
// Scenes shared by the airway tests (built once per test process).
#include "eti/airway/scene.hpp"
#include "eti/schema/scene.hpp"

namespace eti::airway::testing {
inline schema::SceneDescription builtin(const char* name) {
  return schema::parse_scene(schema::builtin_scene_text(name), name);
}
inline const AirwayScene& term_scene() {
  static const AirwayScene scene = build_airway_scene(builtin("term-default"));
  return scene;
}
}  // namespace eti::airway::testing
