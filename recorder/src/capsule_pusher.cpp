#include "eti/recorder/capsule_pusher.hpp"

#include "eti/recorder/device_stream_csv.hpp"

namespace eti::recorder {
std::unique_ptr<Simulation> make_capsule_pusher(std::string_view scene_text) {
  return std::make_unique<Simulation>(trial::make_capsule_pusher_model(scene_text));
}

std::unique_ptr<InputSource> capsule_pusher_source(double duration_s, double rate_hz) {
  DeviceStream stream;
  stream.sensors.push_back({std::string(kCapsulePusherSensor), "em_tracker", rate_hz, {}});
  for (int i = 0; i / rate_hz <= duration_s; ++i) {
    const double t = i / rate_hz;
    const sim::Pose pose = capsule_pusher_script(t);
    SensorSample sample;
    sample.device_time_s = 100.0 + t;
    sample.receive_time_s = t;
    sample.position_m = {pose.position.x(), pose.position.y(), pose.position.z()};
    sample.orientation_wxyz = {pose.orientation.w(), pose.orientation.x(), pose.orientation.y(), pose.orientation.z()};
    stream.samples.push_back(std::move(sample));
  }
  return make_stream_source(std::move(stream), "synthetic:push");
}

}  // namespace eti::recorder
