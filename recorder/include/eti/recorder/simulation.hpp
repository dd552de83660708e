#pragma once
// What the record loop and the replay verifier drive: one trial (a shared trial::TrialModel, its trial::TrialState
// and a trial::TrialWorkspace) fed from the recorder's sensors. Everything a frame computes depends only on the
// latest sample of every sensor and the trial state, both of which the log holds, so a replay (from the start or
// from a snapshot) reproduces the recording bit for bit. The stepping itself is trial::advance (eti/trial/advance.hpp).
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "eti/recorder/input_source.hpp"
#include "eti/recorder/trial_snapshot.hpp"
#include "eti/trial/advance.hpp"
#include "eti/trial/frame.hpp"
#include "eti/trial/trial_model.hpp"
#include "eti/trial/trial_state.hpp"

namespace eti::recorder {
using trial::fingerprint_model;
using trial::FrameEvent;
using trial::FrameRecord;
using trial::InstrumentPose;
using trial::InstrumentSpec;
using trial::ProbeSpec;

/// Which of the input's sensors feeds each of the trial's frame inputs (indices into the sensor list, -1 none).
struct SensorBinding {
  int laryngoscope = -1;
  int ett_connector = -1;
  int hand_controller = -1;
};
/// Checks the input's sensors against what the model needs; throws eti::Error naming a missing sensor.
SensorBinding bind_sensors(const trial::TrialModel& model, const std::vector<SensorInfo>& sensors);
/// A frame's inputs from the newest sample of every sensor so far (`latest[i]`, nullptr before sensor i's first).
trial::FrameInputs frame_inputs(const SensorBinding& binding, std::span<const SensorSample* const> latest);

/// One trial's model, state, workspace and sensor binding, stepped by trial::advance.
class Simulation {
 public:
  explicit Simulation(std::shared_ptr<const trial::TrialModel> model);

  const trial::TrialModel& trial_model() const { return *model_; }
  const std::shared_ptr<const trial::TrialModel>& shared_model() const { return model_; }
  const trial::TrialState& trial_state() const { return state_; }
  std::string scene_name() const { return model_->scene_name(); }
  std::uint64_t model_fingerprint() const { return model_->fingerprint(); }
  const sim::Model& model() const { return model_->sim_model(); }
  const sim::State& state() const { return state_.engine; }
  /// The whole trial state at the end of the last frame, every section held (trial_snapshot.hpp). Throws
  /// eti::Error on restoring bytes that do not fit the scene or refer to a snapshot `earlier` does not give.
  std::vector<std::uint8_t> snapshot() const;
  void restore(std::span<const std::uint8_t> bytes, const EarlierSnapshot& earlier = {});

  const std::vector<InstrumentSpec>& instruments() const { return model_->instruments(); }
  bool has_controls() const { return model_->has_controls(); }
  const std::vector<ProbeSpec>& probe_specs() const { return model_->probe_specs(); }
  const std::vector<std::string>& probe_labels() const { return model_->probe_labels(); }
  bool has_haptics() const { return model_->has_haptics(); }
  void bind_sensors(const std::vector<SensorInfo>& sensors) { binding_ = recorder::bind_sensors(*model_, sensors); }
  /// Steps one frame. `latest[i]` is the newest sample of sensor i so far (nullptr before its first).
  FrameRecord advance(std::span<const SensorSample* const> latest, const sim::ExecutionOptions& options);
  /// The trial's outcome after the last frame: none | trachea | esophagus.
  std::string outcome() const { return trial::outcome(*model_, state_); }
  /// One line of where the frames' wall time went and work counters, for benchmarks (empty: nothing to say).
  std::string cost_summary() const { return workspace_.cost_summary(); }

 private:
  std::shared_ptr<const trial::TrialModel> model_;
  trial::TrialState state_;
  trial::TrialWorkspace workspace_;
  SensorBinding binding_;
};

/// Builds the simulation a log's scene text describes (the record and verify commands share one factory).
using SimulationFactory = std::function<std::unique_ptr<Simulation>(std::string_view scene_text)>;
}  // namespace eti::recorder
