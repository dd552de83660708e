#include "eti/recorder/logged_inputs.hpp"

#include <algorithm>
#include <string>

namespace eti::recorder {
namespace {
// Sample i of a sensor's rows.
SensorSample sample_at(const schema::SensorRows& rows, std::size_t sensor, std::size_t i) {
  SensorSample s;
  s.sensor = sensor;
  s.device_time_s = rows.device_time_s[i];
  s.receive_time_s = rows.receive_time_s[i];
  s.sim_tick = rows.sim_tick[i];
  std::copy_n(rows.position_m.values.begin() + 3 * i, 3, s.position_m.begin());
  std::copy_n(rows.orientation_wxyz.values.begin() + 4 * i, 4, s.orientation_wxyz.begin());
  const std::size_t width = rows.activation.width;
  s.activation.assign(rows.activation.values.begin() + width * i, rows.activation.values.begin() + width * (i + 1));
  return s;
}
}  // namespace

LoggedInputs read_logged_inputs(const schema::TrialLogReader& log, std::size_t frame_count) {
  LoggedInputs logged;
  logged.consumed.resize(frame_count);
  for (const std::string& id : log.sensor_ids()) {
    const schema::SensorRows rows = log.sensor(id);
    const std::size_t sensor = logged.sensors.size();
    std::size_t samples = std::min({rows.device_time_s.size(), rows.receive_time_s.size(), rows.sim_tick.size(),
                                    static_cast<std::size_t>(rows.position_m.rows),
                                    static_cast<std::size_t>(rows.orientation_wxyz.rows)});
    if (rows.activation.width > 0) samples = std::min(samples, static_cast<std::size_t>(rows.activation.rows));
    for (std::size_t i = 0; i < samples; ++i) {
      const std::int64_t tick = rows.sim_tick[i];
      if (tick < 0 || static_cast<std::size_t>(tick) >= frame_count) continue;  // the frame in flight
      auto& slot = logged.consumed[static_cast<std::size_t>(tick)];
      if (!slot.empty() && slot.back().first == sensor)
        slot.back().second = sample_at(rows, sensor, i);
      else
        slot.emplace_back(sensor, sample_at(rows, sensor, i));
    }
    logged.sensors.push_back({id, rows.kind, rows.rate_hz, rows.activation_names});
  }
  return logged;
}
}  // namespace eti::recorder
