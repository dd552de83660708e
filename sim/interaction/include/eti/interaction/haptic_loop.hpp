#pragma once
// The 1 kHz haptic loop (seed 3.8, 5.6). The physics thread publishes a PhysicsSnapshot once per frame; each haptic
// tick reads the newest one without blocking, reads the device's haptic interface point (HIP), computes
// f = f_rigid (eq. 3.1) + f_soft (eq. 3.2, from the snapshot) and sends it to the device. Physics never waits for
// or reads anything from the haptic side.
//
// Live use: LiveHapticLoop runs the ticks on its own thread against the wall clock. Offline (synthetic or file
// input): LockstepHaptics runs the ticks in simulated time between physics frames, so the force stream is a pure
// function of the inputs and bit-identical across runs.
#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "eti/interaction/haptic_force.hpp"
#include "eti/interaction/latest_value.hpp"
#include "eti/interaction/sensor.hpp"

namespace eti::interaction {
class RigidLayer;

/// What the haptic thread needs from a physics frame, already in the device workspace.
struct PhysicsSnapshot {
  std::uint64_t frame = 0;
  double time_s = 0.0;
  Eigen::Vector3d proxy_position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d proxy_velocity_m_per_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d soft_force_N = Eigen::Vector3d::Zero();
  bool valid = false;  // false until physics has published (the loop then sends zero force)
};

/// Builds the snapshot from the rigid layer: the proxy's origin and velocity and the soft force (world frame) are
/// taken into the device workspace by the inverse of the sensor's calibration (device -> world).
PhysicsSnapshot make_snapshot(std::uint64_t frame, double time_s, const RigidLayer& layer,
                              const Eigen::Vector3d& soft_force_world_N, const Pose& device_to_world);

/// The haptic interface point as the device reports it, device workspace.
struct DeviceState {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();
};

/// One haptic tick: the rows of the trial log's haptic group.
struct HapticTick {
  double time_s = 0.0;
  Eigen::Vector3d force_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_rigid_N = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_soft_N = Eigen::Vector3d::Zero();
};

class HapticDevice {
 public:
  virtual ~HapticDevice() = default;
  /// The HIP at `time_s` (simulated time offline, wall time since start live).
  virtual DeviceState read_state(double time_s) = 0;
  virtual void send_force(const HapticTick& tick) = 0;
};

/// A device that follows a scripted HIP trajectory and logs every force it is sent (stand-in for real hardware).
/// The log is preallocated so the haptic thread does not allocate until `capacity` ticks are exceeded.
class LoggingDevice final : public HapticDevice {
 public:
  explicit LoggingDevice(std::function<DeviceState(double)> trajectory, std::size_t capacity = 600000);
  DeviceState read_state(double time_s) override { return trajectory_(time_s); }
  void send_force(const HapticTick& tick) override { log_.push_back(tick); }
  /// Read after the loop has stopped (LiveHapticLoop::stop joins the thread).
  const std::vector<HapticTick>& log() const { return log_; }

 private:
  std::function<DeviceState(double)> trajectory_;
  std::vector<HapticTick> log_;
};

/// The force of one tick from the newest snapshot and the device state.
HapticTick haptic_tick(double time_s, const PhysicsSnapshot& snapshot, const DeviceState& device,
                       const RigidForceGains& gains);

/// Offline lock-step: tick k happens at simulated time k * period (integer tick count, so no drift). Call
/// run_until(t_n) before stepping physics frame n+1, after publishing frame n's snapshot: ticks in (t_prev, t_n]
/// see the snapshot of the frame before them, as they would live.
class LockstepHaptics {
 public:
  LockstepHaptics(HapticDevice& device, RigidForceGains gains, double period_s = 1e-3);
  /// Runs every tick with time <= `time_s` using `snapshot`; returns how many ran.
  std::size_t run_until(double time_s, const PhysicsSnapshot& snapshot);
  std::uint64_t ticks() const { return next_tick_; }
  /// Continues a restored trial: the next tick to run is `next_tick` (a ticks() value).
  void restore_next_tick(std::uint64_t next_tick) { next_tick_ = next_tick; }

 private:
  HapticDevice& device_;
  RigidForceGains gains_;
  double period_s_;
  std::uint64_t next_tick_ = 1;  // tick 0 would be at t = 0, before any physics
};

struct LoopTimingStats {
  std::uint64_t ticks = 0;
  double period_p50_s = 0.0;
  double period_p99_s = 0.0;
  double period_max_s = 0.0;
  double period_mean_s = 0.0;
};

/// Live loop on its own thread (1 kHz by default), reading `snapshots` without blocking the physics thread.
class LiveHapticLoop {
 public:
  LiveHapticLoop(HapticDevice& device, LatestValue<PhysicsSnapshot>& snapshots, RigidForceGains gains,
                 double period_s = 1e-3);
  ~LiveHapticLoop();
  LiveHapticLoop(const LiveHapticLoop&) = delete;
  LiveHapticLoop& operator=(const LiveHapticLoop&) = delete;

  void start();
  /// Stops and joins the thread (idempotent).
  void stop();
  /// Period statistics of the ticks so far; call after stop().
  LoopTimingStats timing() const;
  /// Measured periods (s) between consecutive ticks; call after stop().
  const std::vector<double>& periods_s() const { return periods_s_; }

 private:
  void run();
  HapticDevice& device_;
  LatestValue<PhysicsSnapshot>& snapshots_;
  RigidForceGains gains_;
  double period_s_;
  std::vector<double> periods_s_;
  std::atomic<bool> stop_requested_{false};
  std::thread thread_;
};

/// Percentile (0..100) of `values` by nearest rank; 0 when empty.
double percentile(std::vector<double> values, double percent);
}  // namespace eti::interaction
