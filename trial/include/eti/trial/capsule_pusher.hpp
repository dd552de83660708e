#pragma once
// A small scene for testing and benchmarking the record / replay machinery without the ETI scene: a block of
// colliding particles on a floor, pushed by a kinematic capsule that follows one sensor ("pusher"). It logs the
// capsule as the laryngoscope instrument and three probes (tip position, contact force, contact flag) with
// insertion / withdrawal events on contact changes.
//
// Scene text (JSON): {"format": "eti-test-scene", "name": "capsule-pusher", "version": "1.0",
//                     "block": [NX, NY, NZ], "substeps": 4, "iterations": 2}
#include <memory>
#include <string>
#include <string_view>

#include "eti/trial/trial_model.hpp"

namespace eti::trial {

inline constexpr std::string_view kCapsulePusherSensor = "pusher";

/// Scene text of a capsule-pusher scene with an nx x ny x nz particle block.
std::string capsule_pusher_scene_text(int nx, int ny, int nz);
/// True when the text is a capsule-pusher scene (format "eti-test-scene").
bool is_capsule_pusher_scene(std::string_view scene_text);
/// Builds its model; throws eti::Error for a malformed scene text.
std::shared_ptr<const TrialModel> make_capsule_pusher_model(std::string_view scene_text);

/// The capsule's pose at time t of a scripted push (a sweep through the block and back out), for tests and benches.
sim::Pose capsule_pusher_script(double t_s);
}  // namespace eti::trial
