#pragma once
// The ETI scene (eti_airway) as a recorder Simulation. The laryngoscope and ETT follow their sensors directly
// (kinematic coupling); the hand controller drives head, jaw and table through interaction::HandControls. Probes
// are the ones computable from the PBD state and the landmarks: blade in mouth, insertion depth, blade angles and
// tip, glottic opening along the blade camera's axis, epiglottis contact, ETT tip, velocity and placement. (Gum force
// and the sight-line hit need the rigid layer of interaction::SceneInteraction and are not logged yet.)
//
// Replay from a snapshot rebuilds the hand-controller state from the previous frame's logged controls; a stick held
// across the snapshot frame may then end its adjustment event one frame differently.
#include <memory>
#include <string_view>

#include "eti/recorder/simulation.hpp"

namespace eti::recorder {
/// Builds the Simulation of an ETI scene text (format eti-scene). Throws eti::Error.
std::unique_ptr<Simulation> make_airway_simulation(std::string_view scene_text);
}  // namespace eti::recorder
