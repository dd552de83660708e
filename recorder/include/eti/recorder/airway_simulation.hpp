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
// stream. The Bullet state (proxy velocity, contact caches) is not in sim::State, so such a trial replays from its
// first frame only (Simulation::snapshots_restore_everything is false).
//
// With "coupling": "direct" the blade follows its sensor kinematically and the probes are the ones computable from
// the PBD state and the landmarks (no gum force, sight line or haptics). Replay from a snapshot rebuilds the
// hand-controller state from the previous frame's logged controls; a stick held across the snapshot frame may then
// end its adjustment event one frame differently.
#include <memory>
#include <string_view>

#include "eti/recorder/simulation.hpp"

namespace eti::recorder {
/// Builds the Simulation of an ETI scene text (format eti-scene). Throws eti::Error.
std::unique_ptr<Simulation> make_airway_simulation(std::string_view scene_text);
}  // namespace eti::recorder
