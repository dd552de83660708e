#pragma once
// A trial's state: a copyable value holding everything that changes over a trial, the engine's sim::State and the
// rest a frame reads and writes (hand controls, the ETT's placement, the previous frame's probes, the rigid layer,
// the haptic loop). Two copies advanced with the same model and inputs stay bit-identical (advance.hpp).
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "eti/interaction/controls.hpp"
#include "eti/interaction/haptic_loop.hpp"
#include "eti/interaction/scene_interaction.hpp"
#include "eti/sim/state.hpp"

namespace eti::trial {

/// The state of a virtual-coupling laryngoscope: the interaction layer (the Bullet proxy's pose and velocity, its
/// kinematic track, the skinned meshes' refit frames, the last ETT tip) and the lock-step haptic loop.
struct RigidTrialState {
  bool proxy_placed = false;  // set by the first laryngoscope pose (the proxy starts there, not at the scene's pose)
  Eigen::Vector3d previous_hip_m = Eigen::Vector3d::Zero();  // the haptic interface point at the previous frame's end
  std::uint64_t next_haptic_tick = 1;
  interaction::PhysicsSnapshot haptic_snapshot;        // published at the end of the previous frame
  std::vector<Eigen::Vector3d> soft_rest_positions_m;  // the soft force's rest positions (eq. 3.2)
  interaction::SceneInteractionState interaction;
};

/// Which advance() produced a state, so a workspace knows whether its caches follow from it (not trial state: left
/// out of equality and snapshots). Code that changes a state other than through advance() sets kUnknownOrigin.
using StateOrigin = std::uint64_t;
inline constexpr StateOrigin kUnknownOrigin = ~StateOrigin{0};  // restored or built by hand: caches are rebuilt
inline constexpr StateOrigin kInitialOrigin = 0;                // a model's initial state

struct TrialState {
  sim::State engine;
  interaction::HandControlsState controls;           // ETI scenes
  bool ett_placed = false;                           // set by the first ETT pose (the tube starts in the hand at rest)
  std::vector<std::vector<double>> previous_probes;  // the last frame's, in probe_specs() order (empty before it)
  std::optional<RigidTrialState> rigid;              // scenes with a virtual-coupling laryngoscope
  std::optional<bool> pusher_in_contact;             // the capsule-pusher test scene's last contact (none before it)
  StateOrigin origin = kUnknownOrigin;
};

/// Bit-for-bit equality of two trial states: every field above but `origin`, and of the engine State its physical
/// (hashed) part, the part a snapshot holds.
bool operator==(const TrialState& a, const TrialState& b);
bool operator==(const RigidTrialState& a, const RigidTrialState& b);
}  // namespace eti::trial
