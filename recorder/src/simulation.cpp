#include "eti/recorder/simulation.hpp"

#include <fmt/format.h>

#include "eti/common/error.hpp"
#include "eti/recorder/trial_snapshot.hpp"

namespace eti::recorder {
namespace {
sim::Pose pose_of(const SensorSample& s) {
  sim::Pose pose;
  pose.position = {s.position_m[0], s.position_m[1], s.position_m[2]};
  pose.orientation =
      Eigen::Quaterniond(s.orientation_wxyz[0], s.orientation_wxyz[1], s.orientation_wxyz[2], s.orientation_wxyz[3]);
  return pose;
}

const SensorSample* sample_of(int sensor, std::span<const SensorSample* const> latest) {
  if (sensor < 0 || static_cast<std::size_t>(sensor) >= latest.size()) return nullptr;
  return latest[static_cast<std::size_t>(sensor)];
}
}  // namespace

SensorBinding bind_sensors(const trial::TrialModel& model, const std::vector<SensorInfo>& sensors) {
  const trial::SensorRoles& roles = model.sensors();
  SensorBinding binding;
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    if (sensors[i].id == roles.laryngoscope) binding.laryngoscope = static_cast<int>(i);
    if (roles.ett_connector && sensors[i].id == *roles.ett_connector) binding.ett_connector = static_cast<int>(i);
    if (roles.hand_controller && sensors[i].kind == "hand_controller") binding.hand_controller = static_cast<int>(i);
  }
  if (binding.laryngoscope < 0 && !model.airway())
    throw Error(fmt::format("the capsule-pusher scene needs a sensor named '{}'", roles.laryngoscope));
  if (binding.laryngoscope < 0)
    throw Error(fmt::format("scene '{}' needs the laryngoscope sensor '{}'", model.scene_name(), roles.laryngoscope));
  if (roles.ett_connector && binding.ett_connector < 0)
    throw Error(fmt::format("scene '{}' needs the ETT sensor '{}'", model.scene_name(), *roles.ett_connector));
  return binding;
}

trial::FrameInputs frame_inputs(const SensorBinding& binding, std::span<const SensorSample* const> latest) {
  trial::FrameInputs inputs;
  if (const SensorSample* s = sample_of(binding.laryngoscope, latest)) inputs.laryngoscope = pose_of(*s);
  if (const SensorSample* s = sample_of(binding.ett_connector, latest)) inputs.ett_connector = pose_of(*s);
  if (const SensorSample* s = sample_of(binding.hand_controller, latest)) inputs.hand_activation = s->activation;
  return inputs;
}

Simulation::Simulation(std::shared_ptr<const trial::TrialModel> model)
    : model_(std::move(model)), state_(model_->initial_state()), workspace_(*model_) {}

std::vector<std::uint8_t> Simulation::snapshot() const { return snapshot_trial(*model_, state_); }

void Simulation::restore(std::span<const std::uint8_t> bytes, const EarlierSnapshot& earlier) {
  state_ = restore_trial(*model_, bytes, earlier);
}

FrameRecord Simulation::advance(std::span<const SensorSample* const> latest, const sim::ExecutionOptions& options) {
  return trial::advance(*model_, state_, frame_inputs(binding_, latest), options, workspace_);
}
}  // namespace eti::recorder
