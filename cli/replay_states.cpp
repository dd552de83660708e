#include "replay_states.hpp"

#include <fmt/format.h>

#include <optional>

#include "eti/common/error.hpp"
#include "eti/recorder/latest_samples.hpp"
#include "eti/recorder/logged_inputs.hpp"
#include "eti/recorder/simulation.hpp"
#include "eti/recorder/trial_snapshot.hpp"
#include "eti/schema/trial_log_reader.hpp"
#include "eti/trial/advance.hpp"
#include "eti/trial/trial_model.hpp"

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
    try {
      model_ = trial::make_trial_model(scene_text_);
    } catch (const Error& error) {
      throw Error(fmt::format("{}: cannot re-simulate its scene: {}", log_.string(), error.what()));
    }
    binding_ = recorder::bind_sensors(*model_, sensors_);
    workspace_ = trial::TrialWorkspace(*model_);
    restart();
  }

  const sim::State& state_at(std::size_t frame) override {
    if (frame >= frame_count_)
      throw Error(fmt::format("{}: frame {} is past the log's {} frames", log_.string(), frame, frame_count_));
    start_from_nearest_snapshot(frame);
    while (next_frame_ <= frame) {
      feed_inputs_of(next_frame_);
      trial::advance(*model_, state_, recorder::frame_inputs(binding_, latest_->latest()), execution_, workspace_);
      ++next_frame_;
    }
    return state_.engine;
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
    // The workspace notices the restored state and rebuilds its caches from it; the model is reused.
    state_ = recorder::restore_trial(*model_, file_->snapshot_bytes(snapshots_, *s),
                                     recorder::earlier_snapshots(*file_, snapshots_));
    latest_->clear();
    for (std::size_t tick = 0; tick < resume; ++tick) feed_inputs_of(tick);
    next_frame_ = resume;
  }

  void feed_inputs_of(std::size_t tick) { latest_->take_frame(consumed_[tick]); }

  void restart() {
    state_ = model_->initial_state();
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
    std::string unread_format;  // such a log's frames are reached from its first frame
    snapshots_ = recorder::restorable_snapshot_index(file, unread_format);
  }

  std::filesystem::path log_;
  std::optional<schema::TrialLogReader> file_;  // kept open: snapshots are read when a seek needs them
  schema::SnapshotIndex snapshots_;
  sim::ExecutionOptions execution_;
  std::string scene_text_;
  std::size_t frame_count_ = 0;
  std::vector<SensorInfo> sensors_;
  std::vector<std::vector<std::pair<std::size_t, SensorSample>>> consumed_;
  std::shared_ptr<const trial::TrialModel> model_;
  trial::TrialState state_;
  trial::TrialWorkspace workspace_;
  recorder::SensorBinding binding_;
  std::optional<recorder::LatestSamples> latest_;  // sized once the sensors are read
  std::size_t next_frame_ = 0;
};
}  // namespace

std::unique_ptr<render::StateSource> open_replayed_states(const std::filesystem::path& log, int threads) {
  return std::make_unique<ReplayedStates>(log, threads);
}
}  // namespace eti::cli
