#include "eti/interaction/haptic_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "eti/common/error.hpp"
#include "eti/interaction/rigid_layer.hpp"

namespace eti::interaction {
PhysicsSnapshot make_snapshot(std::uint64_t frame, double time_s, const RigidLayer& layer,
                              const Eigen::Vector3d& soft_force_world_N, const Pose& device_to_world) {
  PhysicsSnapshot snapshot;
  snapshot.frame = frame;
  snapshot.time_s = time_s;
  snapshot.proxy_position_m = device_to_world.inverse_apply(layer.proxy_pose().position);
  snapshot.proxy_velocity_m_per_s = device_to_world.inverse_rotate(layer.proxy_linear_velocity_m_per_s());
  snapshot.soft_force_N = device_to_world.inverse_rotate(soft_force_world_N);
  snapshot.valid = true;
  return snapshot;
}

LoggingDevice::LoggingDevice(std::function<DeviceState(double)> trajectory, std::size_t capacity)
    : trajectory_(std::move(trajectory)) {
  if (!trajectory_) throw eti::Error("logging device: needs a HIP trajectory");
  log_.reserve(capacity);
}

HapticTick haptic_tick(double time_s, const PhysicsSnapshot& snapshot, const DeviceState& device,
                       const RigidForceGains& gains) {
  HapticTick tick;
  tick.time_s = time_s;
  if (!snapshot.valid) return tick;
  tick.force_rigid_N = rigid_force_N(gains, snapshot.proxy_position_m, device.position_m,
                                     snapshot.proxy_velocity_m_per_s, device.velocity_m_per_s);
  tick.force_soft_N = snapshot.soft_force_N;
  tick.force_N = tick.force_rigid_N + tick.force_soft_N;
  return tick;
}

LockstepHaptics::LockstepHaptics(HapticDevice& device, RigidForceGains gains, double period_s)
    : device_(device), gains_(gains), period_s_(period_s) {
  if (!(period_s > 0.0)) throw eti::Error("haptics: the tick period must be positive");
}

std::size_t LockstepHaptics::run_until(double time_s, const PhysicsSnapshot& snapshot) {
  // Ticks up to time_s, allowing for rounding in the caller's frame times (a tick at exactly t_n belongs here).
  const double last = std::floor(time_s / period_s_ + 1e-9);
  std::size_t ran = 0;
  while (static_cast<double>(next_tick_) <= last) {
    const double tick_time_s = static_cast<double>(next_tick_) * period_s_;
    device_.send_force(haptic_tick(tick_time_s, snapshot, device_.read_state(tick_time_s), gains_));
    ++next_tick_;
    ++ran;
  }
  return ran;
}

LiveHapticLoop::LiveHapticLoop(HapticDevice& device, LatestValue<PhysicsSnapshot>& snapshots, RigidForceGains gains,
                               double period_s)
    : device_(device), snapshots_(snapshots), gains_(gains), period_s_(period_s) {
  if (!(period_s > 0.0)) throw eti::Error("haptics: the tick period must be positive");
  periods_s_.reserve(600000);
}

LiveHapticLoop::~LiveHapticLoop() { stop(); }

void LiveHapticLoop::start() {
  if (thread_.joinable()) return;
  stop_requested_.store(false);
  thread_ = std::thread([this] { run(); });
}

void LiveHapticLoop::stop() {
  stop_requested_.store(true);
  if (thread_.joinable()) thread_.join();
}

void LiveHapticLoop::run() {
  using clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(period_s_));
  const clock::time_point start = clock::now();
  clock::time_point next = start;
  clock::time_point previous{};
  bool first = true;
  while (!stop_requested_.load(std::memory_order_relaxed)) {
    next += period;
    std::this_thread::sleep_until(next);
    const clock::time_point now = clock::now();
    if (!first && periods_s_.size() < periods_s_.capacity())
      periods_s_.push_back(std::chrono::duration<double>(now - previous).count());
    first = false;
    previous = now;
    const double time_s = std::chrono::duration<double>(now - start).count();
    device_.send_force(haptic_tick(time_s, snapshots_.read(), device_.read_state(time_s), gains_));
    // A late tick does not make the next ones early: missed deadlines are dropped (a burst of catch-up ticks would
    // render stale forces at several kHz), and the grid restarts from this tick.
    if (now > next) next = now;
  }
}

double percentile(std::vector<double> values, double percent) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double rank = std::ceil(percent / 100.0 * static_cast<double>(values.size()));
  const std::size_t index = static_cast<std::size_t>(std::clamp(rank, 1.0, static_cast<double>(values.size()))) - 1;
  return values[index];
}

LoopTimingStats LiveHapticLoop::timing() const {
  LoopTimingStats stats;
  stats.ticks = periods_s_.size();
  if (periods_s_.empty()) return stats;
  stats.period_p50_s = percentile(periods_s_, 50);
  stats.period_p99_s = percentile(periods_s_, 99);
  stats.period_max_s = *std::max_element(periods_s_.begin(), periods_s_.end());
  double sum = 0.0;
  for (double p : periods_s_) sum += p;
  stats.period_mean_s = sum / static_cast<double>(periods_s_.size());
  return stats;
}
}  // namespace eti::interaction
