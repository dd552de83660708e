#pragma once
// Where a recording's inputs come from. Every source (synthetic operator, device stream file, live OpenIGTLink
// client) yields time-stamped sensor samples; the record loop stamps each with the frame that consumed it.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "eti/trial/frame.hpp"

namespace eti::recorder {

/// One sensor as the log declares it (inputs/<id>: kind, nominal rate, activation channel names).
struct SensorInfo {
  std::string id;
  std::string kind;  // haptic_stylus | em_tracker | hand_controller | synthetic
  double rate_hz = 0.0;
  std::vector<std::string> activation_names;  // width of every sample's activation row
};

/// The hand controller's activation channels, in the order every source logs them (sticks -1..1, trigger 0..1).
inline const std::vector<std::string> kHandControllerChannels = {"head_stick", "jaw_stick", "table_stick",
                                                                 "suction_trigger"};

/// One raw sample with its three time bases (the third, sim_tick, is set by the record loop).
struct SensorSample {
  std::size_t sensor = 0;      // index into InputSource::sensors()
  double device_time_s = 0;    // the device's own clock
  double receive_time_s = 0;   // host monotonic clock when received, from trial start
  std::int64_t sim_tick = -1;  // frame that consumed the sample
  std::array<double, 3> position_m{0, 0, 0};
  std::array<double, 4> orientation_wxyz{1, 0, 0, 0};  // unit quaternion, device frame
  std::vector<double> activation;                      // one value per activation name
};

using trial::HapticRow;

/// What a frame sends back to the operator's device (InputSource::feed_back).
struct FrameFeedback {
  double time_s = 0.0;                // the frame's end time
  double dt_s = 0.0;                  // the frame's length
  std::span<const HapticRow> haptic;  // the haptic ticks the frame ran, in order (empty without haptics)
  struct Pose {
    std::array<double, 3> position_m{0, 0, 0};
    std::array<double, 4> orientation_wxyz{1, 0, 0, 0};
  };
  std::optional<Pose> proxy;  // the laryngoscope proxy logged for the frame (scenes with a virtual coupling)
};

class InputSource {
 public:
  virtual ~InputSource() = default;
  /// The sensors, known before the first sample (their log groups are declared before streaming starts).
  virtual const std::vector<SensorInfo>& sensors() const = 0;
  /// meta/input_source: synthetic:PRESET, file:PATH, igtl://HOST:PORT or interactive:keyboard.
  virtual std::string description() const = 0;
  /// Live sources pace to wall time; offline sources run as fast as the simulation.
  virtual bool live() const { return false; }
  /// Appends every sample stamped up to trial time `until_s`, in receive order (the stamp is the receive time; a live
  /// OpenIGTLink source's is the device time on its receive clock, data-schema/igtl-v1.md). Returns false once the
  /// source has ended and every sample has been handed out. A live source blocks until `until_s` has passed on its
  /// clock; a dropped connection ends the source once the samples received are handed out (ended_by_disconnect()).
  virtual bool poll(double until_s, std::vector<SensorSample>& out) = 0;
  /// True when the source ended because its peer went away rather than by reaching its end.
  virtual bool ended_by_disconnect() const { return false; }
  /// A live source's clock: seconds since trial start on the clock its receive times are read from (the record loop
  /// logs how far each frame starts behind it). nullopt: the source has no such clock.
  virtual std::optional<double> clock_s() const { return std::nullopt; }
  /// Called after every frame is logged (after observe_frame) with what the frame sends back to the operator's
  /// device: a live OpenIGTLink source streams it to its peer (data-schema/igtl-v1.md). Default: ignored.
  virtual void feed_back(const FrameFeedback& /*feedback*/) {}
  /// What the frame that ended at trial time `time_s` measured: its probes, `probe_values[i]` named
  /// `probe_names[i]`, called by the record loop after every frame and before the next poll. A source that acts on
  /// what it sees (the synthetic operator steering the tube by sight) uses it; what it then sends is logged as any
  /// input is, so a replay needs no source. Default: ignored.
  virtual void observe_frame(double /*time_s*/, const std::vector<std::string>& /*probe_names*/,
                             const std::vector<std::vector<double>>& /*probe_values*/) {}
};
}  // namespace eti::recorder
