#pragma once
// What the record loop and the replay verifier drive: a scene's Model and State plus the per-frame mapping from
// sensor samples to StepInputs and from the stepped State to the logged outputs (instrument poses, controls,
// probes, events). Everything a frame computes depends only on the latest sample of every sensor and the trial
// state (the engine's State and the rest, snapshot()), both of which the log holds, so a replay (from the start or
// from a snapshot) reproduces the recording bit for bit.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "eti/recorder/input_source.hpp"
#include "eti/sim/model.hpp"
#include "eti/sim/state.hpp"
#include "eti/sim/step.hpp"

namespace eti::recorder {

/// A per-frame probe dataset (probes/<name>); values are kept as doubles (u8 and i32 convert exactly).
struct ProbeSpec {
  std::string name;  // dataset name in the trial-log schema, e.g. "gum_force_N"
  int width = 1;     // 1, or 3 for vectors
};

struct InstrumentSpec {
  std::string name;  // frames/instruments/<name>: laryngoscope | ett | suction
  bool has_proxy = false;
};

struct InstrumentPose {
  sim::Pose kinematic;
  std::optional<sim::Pose> proxy;
};

struct FrameEvent {
  std::int32_t kind = 0;  // trial-log enum event_kind
  double value = 0.0;
};

/// Everything logged for one frame.
struct FrameRecord {
  std::int64_t tick = 0;
  double time_s = 0.0;  // (tick + 1) * dt: the time at the end of the frame
  std::uint64_t state_hash = 0;
  std::optional<std::array<double, 3>> controls_rad;  // head, jaw, table
  std::vector<InstrumentPose> instruments;            // in instruments() order
  std::vector<std::vector<double>> probes;            // in probe_specs() order
  std::vector<FrameEvent> events;
  std::vector<HapticRow> haptic;  // the haptic ticks that ran during this frame (empty without haptics)
};

class Simulation {
 public:
  virtual ~Simulation() = default;
  virtual std::string scene_name() const = 0;
  /// A fingerprint of the built model: a log whose fingerprint differs was recorded with another scene build
  /// and cannot be verified bit for bit.
  virtual std::uint64_t model_fingerprint() const = 0;
  virtual const sim::Model& model() const = 0;
  virtual const sim::State& state() const = 0;
  /// The whole trial state at the end of the last frame (format eti-trial-state-1, state_serialization.hpp): the
  /// engine's State and everything else a frame reads and changes. restore() of these bytes on a simulation of the
  /// same scene continues exactly as this one does. Throws eti::Error when the bytes do not fit the scene.
  virtual std::vector<std::uint8_t> snapshot() const = 0;
  virtual void restore(std::span<const std::uint8_t> bytes) = 0;

  virtual std::vector<InstrumentSpec> instruments() const = 0;
  virtual bool has_controls() const = 0;  // frames/controls
  virtual std::vector<ProbeSpec> probe_specs() const = 0;
  virtual std::vector<std::string> probe_labels() const { return {}; }  // probes/labels
  virtual bool has_haptics() const { return false; }                    // the haptic group
  /// Checks the input's sensors against what the scene needs; throws eti::Error naming a missing sensor.
  virtual void bind_sensors(const std::vector<SensorInfo>& sensors) = 0;
  /// Steps one frame. `latest[i]` is the newest sample of sensor i so far (nullptr before its first).
  virtual FrameRecord advance(std::span<const SensorSample* const> latest, const sim::ExecutionOptions& options) = 0;
  /// The trial's outcome after the last frame: none | trachea | esophagus.
  virtual std::string outcome() const { return "none"; }
  /// One line of where the frames' wall time went and work counters, for benchmarks (empty: nothing to say).
  virtual std::string cost_summary() const { return {}; }
};

/// Builds the simulation a log's scene text describes (the record and verify commands share one factory).
using SimulationFactory = std::function<std::unique_ptr<Simulation>(std::string_view scene_text)>;

/// A 64-bit fingerprint of a model: the hash of its initial state combined with its element counts and solver
/// settings.
std::uint64_t fingerprint_model(const sim::Model& model);
}  // namespace eti::recorder
