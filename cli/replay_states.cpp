#include "replay_states.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/schema/trial_log.hpp"

namespace eti::cli {
namespace {
using recorder::SensorInfo;
using recorder::SensorSample;

class ReplayedStates : public render::StateSource {
 public:
  ReplayedStates(const std::filesystem::path& log, int threads) : log_(log) {
    execution_.threads = threads;
    read_inputs();
    restart();
  }

  const sim::State& state_at(std::size_t frame) override {
    if (frame >= frame_count_)
      throw Error(fmt::format("{}: frame {} is past the log's {} frames", log_.string(), frame, frame_count_));
    if (next_frame_ > frame + 1) restart();  // seeking back: from the start (the rigid layer is not in snapshots)
    while (next_frame_ <= frame) {
      for (auto& [sensor, sample] : consumed_[next_frame_]) {
        latest_values_[sensor] = sample;
        latest_[sensor] = &*latest_values_[sensor];
      }
      recorder::FrameRecord record = simulation_->advance(latest_, previous_ ? &*previous_ : nullptr, execution_);
      previous_ = std::move(record);
      ++next_frame_;
    }
    return simulation_->state();
  }

 private:
  void restart() {
    try {
      simulation_ = recorder::make_simulation(scene_text_);
    } catch (const Error& error) {
      throw Error(fmt::format("{}: cannot re-simulate its scene: {}", log_.string(), error.what()));
    }
    simulation_->bind_sensors(sensors_);
    latest_values_.assign(sensors_.size(), std::nullopt);
    latest_.assign(sensors_.size(), nullptr);
    previous_.reset();
    next_frame_ = 0;
  }

  // The logged samples, each to the frame that consumed it (the last per sensor and frame), as the verifier feeds
  // them.
  void read_inputs() {
    h5::Handle file = schema::open_trial_log(log_);
    const hid_t root = file.get();
    scene_text_ = h5::read_string_dataset(root, "scene/text");
    frame_count_ = h5::read_dataset<std::int64_t>(root, "frames/tick").size();
    consumed_.assign(frame_count_, {});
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
      const std::size_t sensor = sensors_.size();
      const std::size_t samples = std::min({device.size(), receive.size(), sim_tick.size(), position.size() / 3,
                                            orientation.size() / 4, width ? activation.size() / width : device.size()});
      for (std::size_t i = 0; i < samples; ++i) {
        if (sim_tick[i] < 0 || static_cast<std::size_t>(sim_tick[i]) >= frame_count_) continue;  // in flight
        SensorSample s;
        s.sensor = sensor;
        s.device_time_s = device[i];
        s.receive_time_s = receive[i];
        s.sim_tick = sim_tick[i];
        std::copy_n(position.begin() + 3 * i, 3, s.position_m.begin());
        std::copy_n(orientation.begin() + 4 * i, 4, s.orientation_wxyz.begin());
        s.activation.assign(activation.begin() + width * i, activation.begin() + width * (i + 1));
        auto& slot = consumed_[static_cast<std::size_t>(s.sim_tick)];
        if (!slot.empty() && slot.back().first == sensor)
          slot.back().second = std::move(s);
        else
          slot.emplace_back(sensor, std::move(s));
      }
      sensors_.push_back(std::move(info));
    }
  }

  std::filesystem::path log_;
  sim::ExecutionOptions execution_;
  std::string scene_text_;
  std::size_t frame_count_ = 0;
  std::vector<SensorInfo> sensors_;
  std::vector<std::vector<std::pair<std::size_t, SensorSample>>> consumed_;
  std::unique_ptr<recorder::Simulation> simulation_;
  std::vector<std::optional<SensorSample>> latest_values_;
  std::vector<const SensorSample*> latest_;
  std::optional<recorder::FrameRecord> previous_;
  std::size_t next_frame_ = 0;
};
}  // namespace

std::unique_ptr<render::StateSource> open_replayed_states(const std::filesystem::path& log, int threads) {
  return std::make_unique<ReplayedStates>(log, threads);
}
}  // namespace eti::cli
