#pragma once
// Drives the capsule-pusher fixture scene: samples of its scripted push, as an input source would deliver them.
#include "eti/recorder/capsule_pusher.hpp"
#include "eti/recorder/device_stream_csv.hpp"

namespace eti::test {
inline recorder::SensorSample pusher_sample(double t_s) {
  const sim::Pose pose = recorder::capsule_pusher_script(t_s);
  recorder::SensorSample sample;
  sample.device_time_s = 100.0 + t_s;
  sample.receive_time_s = t_s;
  sample.position_m = {pose.position.x(), pose.position.y(), pose.position.z()};
  sample.orientation_wxyz = {pose.orientation.w(), pose.orientation.x(), pose.orientation.y(), pose.orientation.z()};
  return sample;
}

/// A device stream of the scripted push at `rate_hz` for `duration_s`.
inline recorder::DeviceStream pusher_stream(double duration_s, double rate_hz = 120.0) {
  recorder::DeviceStream stream;
  stream.sensors.push_back({std::string(recorder::kCapsulePusherSensor), "em_tracker", rate_hz, {}});
  for (int i = 0; i * (1.0 / rate_hz) <= duration_s; ++i) stream.samples.push_back(pusher_sample(i / rate_hz));
  return stream;
}

/// Advances `simulation` one frame with the script's sample at the frame's end time.
inline recorder::FrameRecord advance_scripted(recorder::Simulation& simulation, int threads = 1) {
  const double t = (simulation.state().frame + 1) * simulation.model().settings.frame_dt_s;
  const recorder::SensorSample sample = pusher_sample(t);
  const recorder::SensorSample* latest[1] = {&sample};
  sim::ExecutionOptions options;
  options.threads = threads;
  return simulation.advance(latest, options);
}
}  // namespace eti::test
