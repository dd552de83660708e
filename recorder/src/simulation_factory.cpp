#include "eti/recorder/simulation_factory.hpp"

#include "eti/recorder/airway_simulation.hpp"
#include "eti/recorder/capsule_pusher.hpp"

namespace eti::recorder {
std::unique_ptr<Simulation> make_simulation(std::string_view scene_text) {
  if (is_capsule_pusher_scene(scene_text)) return make_capsule_pusher(scene_text);
  return make_airway_simulation(scene_text);
}
}  // namespace eti::recorder
