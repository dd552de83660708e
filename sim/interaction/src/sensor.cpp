#include "eti/interaction/sensor.hpp"

#include <fmt/format.h>

#include <cmath>

#include "eti/common/error.hpp"

namespace eti::interaction {
void Sensor::update(SensorSample sample) {
  if (!std::isfinite(sample.time_s) || !sample.pose.position.allFinite() ||
      !sample.pose.orientation.coeffs().allFinite())
    throw eti::Error(fmt::format("sensor '{}': non-finite sample", name_));
  if (has_sample_ && sample.time_s < latest_.time_s)
    throw eti::Error(
        fmt::format("sensor '{}': time stamp {} s is before the previous {} s", name_, sample.time_s, latest_.time_s));
  sample.pose.orientation.normalize();
  latest_ = std::move(sample);
  has_sample_ = true;
}
}  // namespace eti::interaction
