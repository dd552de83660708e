#pragma once
// Stepping a trial: advance(model, state, inputs, options, workspace) runs one frame and returns what the log holds
// for it. Recording, verification, the re-simulated views and the viewer all step through it.
//
// An ETI scene's frame, in this fixed order: the hand controls follow the hand controller; the first ETT pose puts
// the tube in the hand. With a virtual-coupling laryngoscope (seed fig. 5.10): (1) the lock-step haptic ticks of the
// frame run on the previous frame's physics snapshot (proxy pose and velocity, soft-tissue force of eq. 3.2), (2) the
// Bullet rigid layer follows the meshes and steps the proxy laryngoscope toward the sensor pose, (3) the PBD step
// runs with the blade capsules at the proxy's last non-colliding pose, (4) the probes (gum penetration and force,
// sight line hit and label, glottic opening, ...) are measured and the next haptic snapshot is published. With a
// direct coupling the blade follows its sensor kinematically and the probes are those computable from the PBD state
// and the landmarks (no gum force, sight line or haptics).
//
// The workspace holds what is not state but costly to rebuild: the Bullet world and collision meshes, the skinned
// vertex buffers, the haptic device's frame segment and scratch. It follows the state it last produced; given any
// other (a copy, a restored snapshot, another trial of the same model) it rebuilds its caches from that state first,
// so advancing a copy gives the same bits as continuing the original.
#include <memory>
#include <string>

#include "eti/sim/step.hpp"
#include "eti/trial/frame.hpp"
#include "eti/trial/trial_model.hpp"
#include "eti/trial/trial_state.hpp"

namespace eti::trial {

class TrialWorkspace {
 public:
  TrialWorkspace();
  /// Builds the caches of `model` up front (the Bullet world and meshes), so that a live trial's first frame does not
  /// pay for them; otherwise the first advance() builds them.
  explicit TrialWorkspace(const TrialModel& model);
  ~TrialWorkspace();
  TrialWorkspace(TrialWorkspace&&) noexcept;
  TrialWorkspace& operator=(TrialWorkspace&&) noexcept;

  /// Where the frames' wall time went and work counters, one line for benchmarks (empty before the first frame).
  std::string cost_summary() const;

  struct Caches;  // trial/src/workspace.hpp

 private:
  friend FrameRecord advance(const TrialModel&, TrialState&, const FrameInputs&, const sim::ExecutionOptions&,
                             TrialWorkspace&);
  std::unique_ptr<Caches> caches_;
};

/// Steps `state` one frame of `model` (which must outlive `workspace`'s use with it). Throws eti::Error when the
/// engine fails (the state is then left mid-frame) or the state does not fit the model.
FrameRecord advance(const TrialModel& model, TrialState& state, const FrameInputs& inputs,
                    const sim::ExecutionOptions& options, TrialWorkspace& workspace);

/// The trial's outcome after the last frame, a trial-log outcome name: none | trachea | esophagus.
std::string outcome(const TrialModel& model, const TrialState& state);
}  // namespace eti::trial
