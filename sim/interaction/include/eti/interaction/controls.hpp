#pragma once
// The hand controller's activations drive the patient controls (seed 5.4.1): head elevation, jaw opening, table
// angle (rate control: a stick deflection moves the angle at a set rate, clamped to the scene's limits) and the
// suction trigger. An adjustment ends when its stick returns to rest; that ends-of-adjustment event is when the
// soft-force rest positions are reset (seed 5.6) and what the trial log records.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "eti/airway/scene.hpp"
#include "eti/schema/log_enums.hpp"

namespace eti::interaction {
/// Which activation channel does what, and how fast.
struct HandControllerMapping {
  int head_axis = 0;        // -1..1 stick
  int jaw_axis = 1;         // -1..1 stick
  int table_axis = 2;       // -1..1 stick
  int suction_trigger = 3;  // 0..1 trigger
  double head_rate_rad_per_s = 0.35;
  double jaw_rate_rad_per_s = 0.35;
  double table_rate_rad_per_s = 0.2;
  double dead_zone = 0.1;  // |stick| below this is rest
  double trigger_on = 0.5;
};

struct ControlEvent {
  eti::schema::EventKind kind;  // suction_start | suction_stop | head_adjust | jaw_adjust | table_adjust
  double value = 0.0;           // new angle (rad) for adjustments, 0 for suction
};

/// What of the hand controls changes over a trial: the angles and which sticks are deflected and the trigger held.
struct HandControlsState {
  eti::airway::Controls controls;
  std::array<bool, 3> moving{};  // head, jaw, table
  bool suction_on = false;
};

class HandControls {
 public:
  /// Throws eti::Error for negative rates or channel indices, or limits with min > max.
  HandControls(const eti::airway::ControlLimits& limits, const eti::airway::Controls& initial,
               const HandControllerMapping& mapping = {});
  /// Applies one controller sample held for `dt_s`; returns the events it ends (in a fixed order: head, jaw,
  /// table, suction). Missing channels read as rest; non-finite values throw eti::Error.
  std::vector<ControlEvent> update(std::span<const double> activations, double dt_s);
  const eti::airway::Controls& controls() const { return controls_; }
  bool suction_on() const { return suction_on_; }
  /// True when the last update ended an adjustment (reset the soft-force rest positions now).
  bool adjustment_ended() const { return adjustment_ended_; }
  HandControlsState state() const { return {controls_, {moving_[0], moving_[1], moving_[2]}, suction_on_}; }
  /// Continues from state() (angles clamped to the limits, as a new controller's would be).
  void restore(const HandControlsState& state);

 private:
  eti::airway::ControlLimits limits_;
  eti::airway::Controls controls_;
  HandControllerMapping mapping_;
  bool moving_[3] = {false, false, false};
  bool suction_on_ = false;
  bool adjustment_ended_ = false;
};
}  // namespace eti::interaction
