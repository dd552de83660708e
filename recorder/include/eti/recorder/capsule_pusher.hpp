#pragma once
// The capsule-pusher test scene (eti/trial/capsule_pusher.hpp) as a recorder Simulation, and its scripted input.
#include <memory>
#include <string_view>

#include "eti/recorder/simulation.hpp"
#include "eti/trial/capsule_pusher.hpp"

namespace eti::recorder {
using trial::capsule_pusher_scene_text;
using trial::capsule_pusher_script;
using trial::is_capsule_pusher_scene;
using trial::kCapsulePusherSensor;

/// Builds it; throws eti::Error for a malformed scene text.
std::unique_ptr<Simulation> make_capsule_pusher(std::string_view scene_text);

/// An offline source of the scripted push: one "pusher" em_tracker at `rate_hz` for `duration_s`, device time
/// starting at 100 s (description "synthetic:push").
std::unique_ptr<InputSource> capsule_pusher_source(double duration_s, double rate_hz = 120.0);
}  // namespace eti::recorder
