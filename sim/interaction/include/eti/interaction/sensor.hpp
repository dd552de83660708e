#pragma once
// A tracked input device (seed 3.5): a 6-DOF pose with activation values (buttons, trigger, hinge angle) and a time
// stamp, plus the calibration transform that registers the device's space into world space (seed 5.2).
#include <string>
#include <vector>

#include "eti/geometry/pose.hpp"

namespace eti::interaction {
using Pose = eti::geometry::Pose;

/// One reading of a device, in the device's own space.
struct SensorSample {
  double time_s = 0.0;
  Pose pose;                        // device space
  std::vector<double> activations;  // buttons (0/1), trigger (0..1), hinge angle (rad)...
};

/// How a sensor drives its instrument: the instrument takes the sensor's pose (direct), or a dynamic proxy follows
/// it through a 6-DOF damped spring (virtual coupling, seed 3.8.1).
enum class Coupling { direct, virtual_spring };

class Sensor {
 public:
  explicit Sensor(std::string name, Pose device_to_world = Pose::identity())
      : name_(std::move(name)), device_to_world_(device_to_world) {}

  const std::string& name() const { return name_; }
  /// Accepts a new reading; throws eti::Error when its time stamp goes backwards or the pose is not finite.
  void update(SensorSample sample);
  const SensorSample& latest() const { return latest_; }
  bool has_sample() const { return has_sample_; }

  void set_calibration(const Pose& device_to_world) { device_to_world_ = device_to_world; }
  const Pose& calibration() const { return device_to_world_; }
  /// The latest pose registered into world space.
  Pose world_pose() const { return device_to_world_ * latest_.pose; }
  /// Activation `index`, or `fallback` when the device did not send that many.
  double activation(std::size_t index, double fallback = 0.0) const {
    return index < latest_.activations.size() ? latest_.activations[index] : fallback;
  }

 private:
  std::string name_;
  Pose device_to_world_;
  SensorSample latest_;
  bool has_sample_ = false;
};
}  // namespace eti::interaction
