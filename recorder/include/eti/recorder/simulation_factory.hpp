#pragma once
// The scenes `eti record` and `eti replay --verify` can simulate, chosen from the scene text.
#include <memory>
#include <string_view>

#include "eti/recorder/simulation.hpp"

namespace eti::recorder {
/// Builds the Simulation for a scene text: the capsule-pusher test scene (format "eti-test-scene") or an ETI scene
/// (format "eti-scene"). Throws eti::Error for a scene this build cannot simulate.
std::unique_ptr<Simulation> make_simulation(std::string_view scene_text);
}  // namespace eti::recorder
