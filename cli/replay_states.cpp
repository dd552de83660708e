#include "replay_states.hpp"

#include <fmt/format.h>

#include <optional>

#include "eti/common/error.hpp"
#include "eti/recorder/latest_samples.hpp"
#include "eti/recorder/logged_inputs.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/schema/trial_log_reader.hpp"

namespace eti::cli {
namespace {
using recorder::SensorInfo;
using recorder::SensorSample;

class ReplayedStates : public render::StateSource {
 public:
  ReplayedStates(const std::filesystem::path& log, int threads) : log_(log) {
    execution_.threads = threads;
    read_inputs();
    latest_.emplace(sensors_.size());
    restart();
  }

  const sim::State& state_at(std::size_t frame) override {
    if (frame >= frame_count_)
      throw Error(fmt::format("{}: frame {} is past the log's {} frames", log_.string(), frame, frame_count_));
    start_from_nearest_snapshot(frame);
    while (next_frame_ <= frame) {
      feed_inputs_of(next_frame_);
      simulation_->advance(latest_->latest(), execution_);
      ++next_frame_;
    }
    return simulation_->state();
  }

 private:
  // Seeking back, or forward past a snapshot: continue from the latest snapshot at or before `frame` (from the first
  // frame when there is none).
  void start_from_nearest_snapshot(std::size_t frame) {
    const std::optional<std::size_t> s =
        schema::latest_snapshot_at_or_before(snapshots_, static_cast<std::int64_t>(frame));
    const std::size_t resume = s ? static_cast<std::size_t>(snapshots_.ticks[*s]) + 1 : 0;
    const bool going_back = next_frame_ > frame + 1;
    if (!going_back && resume <= next_frame_) return;
    if (!s) {
      restart();
      return;
    }
    // A restore replaces the whole trial state, so the simulation (its scene already built) is reused.
    simulation_->restore(file_->snapshot_bytes(snapshots_, *s));
    latest_->clear();
    for (std::size_t tick = 0; tick < resume; ++tick) feed_inputs_of(tick);
    next_frame_ = resume;
  }

  void feed_inputs_of(std::size_t tick) { latest_->take_frame(consumed_[tick]); }

  void restart() {
    try {
      simulation_ = recorder::make_simulation(scene_text_);
    } catch (const Error& error) {
      throw Error(fmt::format("{}: cannot re-simulate its scene: {}", log_.string(), error.what()));
    }
    simulation_->bind_sensors(sensors_);
    latest_->clear();
    next_frame_ = 0;
  }

  // The logged samples, each to the frame that consumed it (the last per sensor and frame), as the verifier feeds
  // them.
  void read_inputs() {
    const schema::TrialLogReader& file = file_.emplace(log_);
    scene_text_ = file.scene_text();
    frame_count_ = file.frame_ticks().size();
    recorder::LoggedInputs inputs = recorder::read_logged_inputs(file, frame_count_);
    sensors_ = std::move(inputs.sensors);
    consumed_ = std::move(inputs.consumed);
    snapshots_ = file.snapshot_index();
  }

  std::filesystem::path log_;
  std::optional<schema::TrialLogReader> file_;  // kept open: snapshots are read when a seek needs them
  schema::SnapshotIndex snapshots_;
  sim::ExecutionOptions execution_;
  std::string scene_text_;
  std::size_t frame_count_ = 0;
  std::vector<SensorInfo> sensors_;
  std::vector<std::vector<std::pair<std::size_t, SensorSample>>> consumed_;
  std::unique_ptr<recorder::Simulation> simulation_;
  std::optional<recorder::LatestSamples> latest_;  // sized once the sensors are read
  std::size_t next_frame_ = 0;
};
}  // namespace

std::unique_ptr<render::StateSource> open_replayed_states(const std::filesystem::path& log, int threads) {
  return std::make_unique<ReplayedStates>(log, threads);
}
}  // namespace eti::cli
