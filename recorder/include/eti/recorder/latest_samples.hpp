#pragma once
// The newest sample of every sensor as a trial reaches each frame: what trial::advance reads (through
// recorder::frame_inputs). The record loop takes the source's samples, a replay the logged ones (logged_inputs.hpp),
// so both feed a frame the same way.
#include <fmt/format.h>

#include <cstddef>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "eti/common/error.hpp"
#include "eti/recorder/input_source.hpp"

namespace eti::recorder {
class LatestSamples {
 public:
  explicit LatestSamples(std::size_t sensor_count) : values_(sensor_count), latest_(sensor_count, nullptr) {}
  LatestSamples(const LatestSamples&) = delete;  // latest() points into this object
  LatestSamples& operator=(const LatestSamples&) = delete;

  /// Keeps `sample` as its sensor's newest; throws eti::Error for a sensor index out of range.
  void take(SensorSample sample) {
    const std::size_t sensor = sample.sensor;
    check_sensor(sensor);
    values_[sensor] = std::move(sample);
    latest_[sensor] = &*values_[sensor];
  }
  /// The samples one logged frame consumed (sensor index, sample).
  void take_frame(const std::vector<std::pair<std::size_t, SensorSample>>& consumed) {
    for (const auto& [sensor, sample] : consumed) {
      check_sensor(sensor);
      values_[sensor] = sample;  // copied once, then labelled with its sensor
      values_[sensor]->sensor = sensor;
      latest_[sensor] = &*values_[sensor];
    }
  }
  /// Back to no sample of any sensor (a replay restarting at the first frame).
  void clear() {
    for (std::size_t i = 0; i < values_.size(); ++i) {
      values_[i].reset();
      latest_[i] = nullptr;
    }
  }
  /// Per sensor, its newest sample so far (nullptr before its first).
  std::span<const SensorSample* const> latest() const { return latest_; }

 private:
  void check_sensor(std::size_t sensor) const {
    if (sensor >= values_.size()) throw Error(fmt::format("input sample of unknown sensor {}", sensor));
  }
  std::vector<std::optional<SensorSample>> values_;
  std::vector<const SensorSample*> latest_;
};
}  // namespace eti::recorder
