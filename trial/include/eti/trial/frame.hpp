#pragma once
// What one frame of a trial reads (FrameInputs: the newest pose or activation of each instrument's sensor) and what
// it produces (FrameRecord: everything the trial log holds for the frame).
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "eti/sim/model.hpp"

namespace eti::trial {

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

/// One tick of the lock-step haptic loop (the rows of the log's haptic group), device workspace.
struct HapticRow {
  double time_s = 0.0;
  std::array<double, 3> force_N{};
  std::array<double, 3> force_rigid_N{};
  std::array<double, 3> force_soft_N{};
};

/// Everything logged for one frame.
struct FrameRecord {
  std::int64_t tick = 0;
  double time_s = 0.0;  // (tick + 1) * dt: the time at the end of the frame
  std::uint64_t state_hash = 0;
  std::optional<std::array<double, 3>> controls_rad;  // head, jaw, table
  std::vector<InstrumentPose> instruments;            // in TrialModel::instruments() order
  std::vector<std::vector<double>> probes;            // in TrialModel::probe_specs() order
  std::vector<FrameEvent> events;
  std::vector<HapticRow> haptic;  // the haptic ticks that ran during this frame (empty without haptics)
};

/// The inputs of one frame: the newest sample so far of each sensor the trial reads (nullopt before its first).
struct FrameInputs {
  std::optional<sim::Pose> laryngoscope;  // the laryngoscope's (or the test scene's pusher's) sensor pose
  std::optional<sim::Pose> ett_connector;
  std::optional<std::span<const double>> hand_activation;  // the hand controller's channels
};
}  // namespace eti::trial
