#include "eti/recorder/logged_inputs.hpp"

#include <algorithm>
#include <string>

#include "eti/common/h5.hpp"

namespace eti::recorder {
LoggedInputs read_logged_inputs(hid_t root, std::size_t frame_count) {
  LoggedInputs logged;
  logged.consumed.resize(frame_count);
  h5::Handle inputs = h5::open_group(root, "inputs");
  for (const std::string& id : h5::list_children(inputs.get())) {
    const std::string group_path = "inputs/" + id;
    h5::Handle group = h5::open_group(root, group_path);
    SensorInfo info{
        id, h5::read_string_attribute(group.get(), "kind"), h5::read_double_attribute(group.get(), "rate_hz"), {}};
    const auto device = h5::read_dataset<double>(root, group_path + "/device_time_s");
    const auto receive = h5::read_dataset<double>(root, group_path + "/receive_time_s");
    const auto sim_tick = h5::read_dataset<std::int64_t>(root, group_path + "/sim_tick");
    const auto position = h5::read_dataset<double>(root, group_path + "/position_m");
    const auto orientation = h5::read_dataset<double>(root, group_path + "/orientation_wxyz");
    std::vector<double> activation;
    std::size_t width = 0;
    if (h5::exists(root, group_path + "/activation")) {
      std::vector<hsize_t> shape;
      activation = h5::read_dataset<double>(root, group_path + "/activation", &shape);
      width = shape.size() == 2 ? shape[1] : 0;
      const std::string names = h5::has_attribute(group.get(), "activation_names")
                                    ? h5::read_string_attribute(group.get(), "activation_names")
                                    : "";
      for (std::size_t start = 0; start <= names.size() && !names.empty();) {
        const std::size_t comma = std::min(names.find(',', start), names.size());
        info.activation_names.push_back(names.substr(start, comma - start));
        start = comma + 1;
      }
      info.activation_names.resize(width, "activation");
    }
    const std::size_t sensor = logged.sensors.size();
    const std::size_t samples = std::min({device.size(), receive.size(), sim_tick.size(), position.size() / 3,
                                          orientation.size() / 4, width ? activation.size() / width : device.size()});
    for (std::size_t i = 0; i < samples; ++i) {
      if (sim_tick[i] < 0 || static_cast<std::size_t>(sim_tick[i]) >= frame_count) continue;  // the frame in flight
      SensorSample s;
      s.sensor = sensor;
      s.device_time_s = device[i];
      s.receive_time_s = receive[i];
      s.sim_tick = sim_tick[i];
      std::copy_n(position.begin() + 3 * i, 3, s.position_m.begin());
      std::copy_n(orientation.begin() + 4 * i, 4, s.orientation_wxyz.begin());
      s.activation.assign(activation.begin() + width * i, activation.begin() + width * (i + 1));
      auto& slot = logged.consumed[static_cast<std::size_t>(s.sim_tick)];
      if (!slot.empty() && slot.back().first == sensor)
        slot.back().second = std::move(s);
      else
        slot.emplace_back(sensor, std::move(s));
    }
    logged.sensors.push_back(std::move(info));
  }
  return logged;
}
}  // namespace eti::recorder
