#include "eti/recorder/simulation_factory.hpp"

#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "eti/recorder/capsule_pusher.hpp"
#include "eti/schema/scene.hpp"

namespace eti::recorder {
std::unique_ptr<Simulation> make_simulation(std::string_view scene_text) {
  if (is_capsule_pusher_scene(scene_text)) return make_capsule_pusher(scene_text);
  const schema::SceneDescription scene = schema::parse_scene(scene_text, "scene");
  throw Error(
      fmt::format("scene '{}': the recorder does not drive the ETI airway scene yet (only the capsule-pusher "
                  "test scene); see issue #7",
                  scene.name));
}
}  // namespace eti::recorder
