#include "eti/interaction/controls.hpp"

#include <fmt/format.h>

#include <cmath>

#include "eti/common/error.hpp"

namespace eti::interaction {
HandControls::HandControls(const eti::airway::ControlLimits& limits, const eti::airway::Controls& initial,
                           const HandControllerMapping& mapping)
    : limits_(limits), mapping_(mapping) {
  for (const auto* range : {&limits.head_elevation, &limits.jaw_opening, &limits.table_angle})
    if (!(range->min_rad <= range->max_rad)) throw eti::Error("hand controls: a control range has min > max");
  if (mapping.head_axis < 0 || mapping.jaw_axis < 0 || mapping.table_axis < 0 || mapping.suction_trigger < 0)
    throw eti::Error("hand controls: channel indices must be >= 0");
  if (!(mapping.head_rate_rad_per_s >= 0.0) || !(mapping.jaw_rate_rad_per_s >= 0.0) ||
      !(mapping.table_rate_rad_per_s >= 0.0) || !(mapping.dead_zone >= 0.0 && mapping.dead_zone < 1.0))
    throw eti::Error("hand controls: rates must be >= 0 and the dead zone in [0, 1)");
  controls_.head_elevation_rad = limits.head_elevation.clamp(initial.head_elevation_rad);
  controls_.jaw_opening_rad = limits.jaw_opening.clamp(initial.jaw_opening_rad);
  controls_.table_angle_rad = limits.table_angle.clamp(initial.table_angle_rad);
}

void HandControls::restore(const HandControlsState& state) {
  controls_.head_elevation_rad = limits_.head_elevation.clamp(state.controls.head_elevation_rad);
  controls_.jaw_opening_rad = limits_.jaw_opening.clamp(state.controls.jaw_opening_rad);
  controls_.table_angle_rad = limits_.table_angle.clamp(state.controls.table_angle_rad);
  for (std::size_t a = 0; a < 3; ++a) moving_[a] = state.moving[a];
  suction_on_ = state.suction_on;
  adjustment_ended_ = false;
}

std::vector<ControlEvent> HandControls::update(std::span<const double> activations, double dt_s) {
  if (!(dt_s >= 0.0) || !std::isfinite(dt_s)) throw eti::Error("hand controls: dt must be finite and >= 0");
  for (std::size_t i = 0; i < activations.size(); ++i)
    if (!std::isfinite(activations[i])) throw eti::Error(fmt::format("hand controls: activation {} is not finite", i));
  auto channel = [&](int index) {
    return static_cast<std::size_t>(index) < activations.size() ? activations[static_cast<std::size_t>(index)] : 0.0;
  };
  std::vector<ControlEvent> events;
  adjustment_ended_ = false;
  struct Axis {
    int channel;
    double rate;
    const eti::airway::ControlRange* range;
    double* value;
    eti::schema::EventKind kind;
  };
  const Axis axes[3] = {{mapping_.head_axis, mapping_.head_rate_rad_per_s, &limits_.head_elevation,
                         &controls_.head_elevation_rad, eti::schema::EventKind::head_adjust},
                        {mapping_.jaw_axis, mapping_.jaw_rate_rad_per_s, &limits_.jaw_opening,
                         &controls_.jaw_opening_rad, eti::schema::EventKind::jaw_adjust},
                        {mapping_.table_axis, mapping_.table_rate_rad_per_s, &limits_.table_angle,
                         &controls_.table_angle_rad, eti::schema::EventKind::table_adjust}};
  for (int a = 0; a < 3; ++a) {
    const double stick = std::clamp(channel(axes[a].channel), -1.0, 1.0);
    if (std::abs(stick) > mapping_.dead_zone) {
      *axes[a].value = axes[a].range->clamp(*axes[a].value + axes[a].rate * stick * dt_s);
      moving_[a] = true;
    } else if (moving_[a]) {
      moving_[a] = false;
      adjustment_ended_ = true;
      events.push_back({axes[a].kind, *axes[a].value});
    }
  }
  const bool trigger = channel(mapping_.suction_trigger) >= mapping_.trigger_on;
  if (trigger != suction_on_) {
    suction_on_ = trigger;
    events.push_back({trigger ? eti::schema::EventKind::suction_start : eti::schema::EventKind::suction_stop, 0.0});
  }
  return events;
}
}  // namespace eti::interaction
