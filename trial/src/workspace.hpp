#pragma once
// What a TrialWorkspace holds: the caches a frame of a trial needs that follow from its TrialState (advance.hpp).
#include <algorithm>
#include <memory>
#include <optional>
#include <vector>

#include "eti/interaction/controls.hpp"
#include "eti/interaction/haptic_force.hpp"
#include "eti/interaction/haptic_loop.hpp"
#include "eti/interaction/scene_interaction.hpp"
#include "eti/trial/advance.hpp"

namespace eti::trial {

// The haptic stylus as the lock-step loop reads it: the HIP moves linearly from the previous frame's scope pose to
// this frame's over the frame (offline inputs have no 1 kHz samples), and every force sent is kept for the log.
class FrameHapticDevice final : public interaction::HapticDevice {
 public:
  void set_segment(double from_time_s, const Eigen::Vector3d& from_m, double to_time_s, const Eigen::Vector3d& to_m);
  interaction::DeviceState read_state(double time_s) override;
  void send_force(const interaction::HapticTick& tick) override;
  std::vector<HapticRow> rows;

 private:
  double from_time_s_ = 0.0, to_time_s_ = 0.0;
  Eigen::Vector3d from_m_ = Eigen::Vector3d::Zero(), to_m_ = Eigen::Vector3d::Zero();
};

// The interaction layer of a virtual-coupling scene: Bullet proxy and meshes, probes, soft force and the lock-step
// haptics. Not movable (the haptics refer to the device).
struct RigidCaches {
  RigidCaches(const airway::AirwayScene& scene, const sim::State& initial);
  RigidCaches(const RigidCaches&) = delete;
  RigidCaches& operator=(const RigidCaches&) = delete;
  /// The RigidTrialState of a new interaction layer (a model's initial state).
  RigidTrialState state() const;
  /// Rebuilds the caches from `state`: the meshes re-skinned at its refit frames, the proxy at its pose.
  void follow(const RigidTrialState& state);

  interaction::SceneInteraction interaction;
  interaction::SoftTissueForce soft;
  FrameHapticDevice device;
  interaction::LockstepHaptics haptics;
};

// Where the frames' time went (wall time never feeds back into the simulation; CPU time is the calling thread's).
struct FrameCost {
  double step_s = 0.0, rigid_s = 0.0, probes_s = 0.0;
  double step_cpu_s = 0.0, rigid_cpu_s = 0.0;
  std::int64_t frames = 0;
};

struct TrialWorkspace::Caches {
  const TrialModel* model = nullptr;
  StateOrigin produced = kInitialOrigin;  // the state the caches follow (new caches: the model's initial state)
  std::optional<interaction::HandControls> controls;
  std::unique_ptr<RigidCaches> rigid;
  FrameCost cost;
};

/// The frame of an ETI scene (airway_trial.cpp) and of the capsule-pusher scene (capsule_pusher.cpp). `stale`: the
/// caches do not follow `state` and are rebuilt from it first.
FrameRecord advance_airway(const TrialModel& model, TrialState& state, const FrameInputs& inputs,
                           const sim::ExecutionOptions& options, TrialWorkspace::Caches& caches, bool stale);
FrameRecord advance_capsule_pusher(const TrialModel& model, TrialState& state, const FrameInputs& inputs,
                                   const sim::ExecutionOptions& options, TrialWorkspace::Caches& caches);
/// The airway caches of a new workspace, following the model's initial state.
void build_airway_caches(const TrialModel& model, TrialWorkspace::Caches& caches);
/// An ETI scene's probe table, in the order its frames fill it (with or without the rigid layer's probes).
std::vector<ProbeSpec> airway_probe_specs(bool virtual_coupling);
/// An ETI scene's initial state.
TrialState airway_initial_state(const airway::AirwayScene& scene, bool virtual_coupling);
}  // namespace eti::trial
