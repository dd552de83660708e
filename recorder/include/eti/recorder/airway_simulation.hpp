#pragma once
// The ETI scene (eti_airway) as a recorder Simulation. The hand controller drives head, jaw and table through
// interaction::HandControls; the ETT follows its sensor directly.
//
// A scene whose laryngoscope has "coupling": "virtual" gets the interaction layer (interaction::SceneInteraction):
// per frame, in this fixed order, (1) the lock-step haptic ticks of the frame run on the previous frame's physics
// snapshot (proxy pose and velocity, soft-tissue force of eq. 3.2), (2) the Bullet rigid layer follows the meshes
// and steps the proxy laryngoscope toward the sensor pose, (3) the PBD step runs with the blade capsules at the
// proxy's last non-colliding pose, (4) the probes (gum penetration and force, sight line hit and label, glottic
// opening, ...) are measured and the next snapshot is published. The log then holds the proxy pose and the haptic
// stream. The Bullet world is a cache: the rigid layer rebuilds its collision world from its state at every step.
//
// With "coupling": "direct" the blade follows its sensor kinematically and the probes are the ones computable from
// the PBD state and the landmarks (no gum force, sight line or haptics).
//
// A snapshot's trial part (after the engine part, state_serialization.hpp), little-endian: hand controls (head, jaw,
// table angles f64; head, jaw, table stick moving u8; suction on u8), ETT placed (u8), the previous frame's probes (u64
// count, then per probe a u64 width and its f64 values; count 0 before the first frame), virtual coupling (u8), and
// with virtual coupling: proxy placed (u8), previous haptic interface point (3 f64), next haptic tick (u64), the
// haptic loop's physics snapshot (frame u64, time f64, proxy position, proxy velocity, soft force 3 f64 each, valid
// u8), soft-force rest positions (u64 count, then per coordinate its f64 bits XOR those of the engine part's
// position, u64), the rigid layer (proxy transform 12 f32: basis row-major
// then origin; linear and angular velocity 3 f32 each; kinematic previous, current, target and last non-colliding
// poses, each position 3 f64 + quaternion w,x,y,z 4 f64; kinematic velocity 3 f64; Bullet steps u64), the skinned
// collision meshes' cluster frames at their last refit (u64 mesh count; per mesh u64 count, poses as above), and the
// last measured ETT tip (have u8, position 3 f64, time f64). Every trial restores from any of its snapshots.
#include <memory>
#include <string_view>

#include "eti/recorder/simulation.hpp"

namespace eti::recorder {
/// Builds the Simulation of an ETI scene text (format eti-scene). Throws eti::Error.
std::unique_ptr<Simulation> make_airway_simulation(std::string_view scene_text);
}  // namespace eti::recorder
