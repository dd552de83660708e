#include "eti/recorder/interactive_input.hpp"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <thread>

#include "eti/common/error.hpp"
#include "eti/recorder/synthetic_operator.hpp"

namespace eti::recorder {
namespace {
using geometry::Pose;

constexpr double kLatency_s = 0.003;  // device to host, as the synthetic operator's devices

// A held key's motion of the active instrument, in its own frame: a unit translation or a unit rotation axis.
struct HeldMotion {
  int key;
  Eigen::Vector3d translation;
  Eigen::Vector3d rotation_axis;
};

const std::vector<HeldMotion>& held_motions() {
  static const std::vector<HeldMotion> motions = {
      {'w', Eigen::Vector3d::UnitX(), Eigen::Vector3d::Zero()},
      {'s', -Eigen::Vector3d::UnitX(), Eigen::Vector3d::Zero()},
      {'a', Eigen::Vector3d::UnitY(), Eigen::Vector3d::Zero()},
      {'d', -Eigen::Vector3d::UnitY(), Eigen::Vector3d::Zero()},
      {'r', Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()},
      {'f', -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()},
      // A rotation about -y turns +x toward +z: the tip up, toward the handle side.
      {'i', Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitY()},
      {'k', Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY()},
      {'j', Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()},
      {'l', Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitZ()},
      {'q', Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitX()},
      {'e', Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()},
  };
  return motions;
}

// Hand-controller keys: channel (head, jaw, table, suction) and value while held.
struct HeldControl {
  int key;
  int channel;
  double value;
};
constexpr HeldControl kHeldControls[] = {{'t', 0, 1.0}, {'g', 0, -1.0}, {'y', 1, 1.0}, {'h', 1, -1.0},
                                         {'b', 2, 1.0}, {'n', 2, -1.0}, {' ', 3, 1.0}};

std::array<double, 3> array_of(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
}  // namespace

std::vector<InteractiveKeyHelp> interactive_key_help(const InteractiveRates& rates) {
  const std::string move = fmt::format("{:g} mm/s", rates.translate_m_per_s * 1000.0);
  const std::string turn = fmt::format("{:g} rad/s", rates.rotate_rad_per_s);
  return {{"W / S", "forward / back, " + move},
          {"A / D", "left / right, " + move},
          {"R / F", "up / down (handle), " + move},
          {"I / K", "pitch tip up / down, " + turn},
          {"J / L", "yaw tip left / right, " + turn},
          {"Q / E", "roll, " + turn},
          {"T / G", "head up / down"},
          {"Y / H", "jaw open / close"},
          {"B / N", "table up / down"},
          {"Space", "suction (hold)"},
          {"Tab", "switch laryngoscope / ETT"},
          {"Enter / Esc", "finish the trial"},
          {"P", "pause / resume the trial clock"},
          {"mouse left", fmt::format("drag: move, {:g} mm/px", rates.drag_m_per_px * 1000.0)},
          {"mouse right", fmt::format("drag: turn, {:g} mrad/px", rates.drag_rad_per_px * 1000.0)},
          {"wheel", fmt::format("forward / back, {:g} mm/notch", rates.wheel_m_per_notch * 1000.0)},
          {"V / O", "layout / overlays"},
          {"[ ] - = Z X", "orbit / elevation / zoom"}};
}

bool is_held_key(int key) {
  for (const HeldMotion& motion : held_motions())
    if (motion.key == key) return true;
  for (const HeldControl& control : kHeldControls)
    if (control.key == key) return true;
  return false;
}

InteractiveMotion::InteractiveMotion(const Pose& scope_start, const Pose& ett_start, InteractiveRates rates)
    : scope_(scope_start), ett_(ett_start), rates_(rates) {
  for (double rate : {rates_.translate_m_per_s, rates_.rotate_rad_per_s, rates_.drag_m_per_px, rates_.drag_rad_per_px,
                      rates_.wheel_m_per_notch})
    if (!(rate > 0) || !std::isfinite(rate))
      throw Error("interactive input: the key, drag and wheel rates must be finite and > 0");
  scope_.orientation.normalize();
  ett_.orientation.normalize();
}

void InteractiveMotion::set_held_keys(std::span<const int> keys) {
  held_.clear();
  for (int key : keys)
    if (is_held_key(key) && std::find(held_.begin(), held_.end(), key) == held_.end()) held_.push_back(key);
}

bool InteractiveMotion::held(int key) const { return std::find(held_.begin(), held_.end(), key) != held_.end(); }

bool InteractiveMotion::press(int key) {
  if (key == kKeyTab) {
    active_ = active_ == InteractiveInstrument::laryngoscope ? InteractiveInstrument::ett
                                                             : InteractiveInstrument::laryngoscope;
    return true;
  }
  if (key == kKeyEnter || key == '\n' || key == kKeyEscape) {
    finished_ = true;
    return true;
  }
  return false;
}

void InteractiveMotion::advance(double dt_s) {
  if (!(dt_s >= 0) || !std::isfinite(dt_s)) throw Error(fmt::format("interactive input: bad time step {}", dt_s));
  Eigen::Vector3d translation = Eigen::Vector3d::Zero(), rotation = Eigen::Vector3d::Zero();
  for (const HeldMotion& motion : held_motions())
    if (held(motion.key)) {
      translation += motion.translation;
      rotation += motion.rotation_axis;
    }
  Pose& pose = active_pose();
  if (translation.squaredNorm() > 0) pose.position += pose.rotate(translation * rates_.translate_m_per_s * dt_s);
  if (rotation.squaredNorm() > 0) {
    const double angle = rotation.norm() * rates_.rotate_rad_per_s * dt_s;
    pose.orientation =
        (pose.orientation * Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation.normalized()))).normalized();
  }
}

void InteractiveMotion::drag(double dx_px, double dy_px, bool turn) {
  if (!std::isfinite(dx_px) || !std::isfinite(dy_px))
    throw Error(fmt::format("interactive input: bad mouse drag ({}, {}) px", dx_px, dy_px));
  Pose& pose = active_pose();
  if (!turn) {
    pose.position += pose.rotate(Eigen::Vector3d(0.0, -dx_px, -dy_px) * rates_.drag_m_per_px);
    return;
  }
  // As the keys: yaw tip right is about -z (L), pitch tip down about +y (K); yaw first, then pitch, in its frame.
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(dx_px * rates_.drag_rad_per_px, -Eigen::Vector3d::UnitZ()));
  const Eigen::Quaterniond pitch(Eigen::AngleAxisd(dy_px * rates_.drag_rad_per_px, Eigen::Vector3d::UnitY()));
  pose.orientation = (pose.orientation * yaw * pitch).normalized();
}

void InteractiveMotion::wheel(double notches) {
  if (!std::isfinite(notches)) throw Error(fmt::format("interactive input: bad wheel notches {}", notches));
  Pose& pose = active_pose();
  pose.position += pose.rotate(Eigen::Vector3d::UnitX() * notches * rates_.wheel_m_per_notch);
}

std::array<double, 4> InteractiveMotion::activation() const {
  std::array<double, 4> channels{0, 0, 0, 0};
  for (const HeldControl& control : kHeldControls)
    if (held(control.key)) channels[control.channel] += control.value;  // both directions held: rest
  return channels;
}

InteractiveStart interactive_start(const OperatorScene& scene) {
  OperatorSkill skill = operator_preset("intermediate");
  skill.tremor_m = 0.0;
  skill.tremor_rad = 0.0;
  skill.esophageal_miss_chance = 0.0;  // the tube aimed at the airway
  const SyntheticOperator planned(scene, skill, 1);
  InteractiveStart start;
  start.scope = planned.scope_pose(0.0);
  start.ett = planned.ett_pose(0.0);
  start.scope_sensor = scene.scope_sensor;
  start.ett_sensor = scene.ett_sensor;
  start.hand_sensor = scene.hand_sensor;
  return start;
}

InteractiveSource::InteractiveSource(const InteractiveStart& start, InteractiveSourceOptions options)
    : motion_(start.scope, start.ett, options.rates), options_(options) {
  if (!(options_.tracker_rate_hz > 0) || !(options_.hand_rate_hz > 0))
    throw Error("interactive input: sensor rates must be > 0");
  sensors_ = {{start.scope_sensor, "em_tracker", options_.tracker_rate_hz, {}},
              {start.ett_sensor, "em_tracker", options_.tracker_rate_hz, {}},
              {start.hand_sensor, "hand_controller", options_.hand_rate_hz, kHandControllerChannels}};
  clock_offsets_s_ = {100.0, 200.0, 300.0};  // each device's own clock
  next_index_.assign(sensors_.size(), 0);
}

void InteractiveSource::post(InteractiveEvent event) {
  const std::lock_guard lock(posted_mutex_);
  posted_.push_back(std::move(event));
}

void InteractiveSource::apply(const InteractiveEvent& event) {
  switch (event.kind) {
    case InteractiveEvent::Kind::press:
      if (event.key == kKeyPause && !paused_) {
        paused_at_ = event.read_at;
        paused_ = true;
      } else if (event.key == kKeyPause) {
        // The trial clock resumes where it stopped: the wall time paused is taken out of the pacing.
        const auto paused = std::max(std::chrono::steady_clock::duration{}, event.read_at - paused_at_);
        wall_start_ += paused;
        paused_s_ = paused_s_ + std::chrono::duration<double>(paused).count();
        paused_ = false;
      } else {
        motion_.press(event.key);
      }
      break;
    case InteractiveEvent::Kind::held:
      motion_.set_held_keys(event.held);
      break;
    case InteractiveEvent::Kind::drag:
    case InteractiveEvent::Kind::turn:
      motion_.drag(event.dx, event.dy, event.kind == InteractiveEvent::Kind::turn);
      break;
    case InteractiveEvent::Kind::wheel:
      motion_.wheel(event.dx);
      break;
  }
}

void InteractiveSource::apply_due(std::chrono::steady_clock::time_point due) {
  while (!pending_.empty() && pending_.front().read_at <= due) {
    apply(pending_.front());
    pending_.pop_front();
  }
}

SensorSample InteractiveSource::make_sample(std::size_t sensor, std::int64_t index) {
  const double t = static_cast<double>(index) / sensors_[sensor].rate_hz;
  // The inputs read by the wall time this sample stands for (its trial time, shifted by the trial's lag).
  if (!pending_.empty())
    apply_due(wall_start_ + lag_ +
              std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(t)));
  motion_.advance(t - motion_time_s_);
  motion_time_s_ = t;
  SensorSample sample;
  sample.sensor = sensor;
  sample.device_time_s = clock_offsets_s_[sensor] + t;
  sample.receive_time_s = t + kLatency_s;
  if (sensor == 2) {
    const std::array<double, 4> activation = motion_.activation();
    sample.activation.assign(activation.begin(), activation.end());
    return sample;
  }
  const Pose& pose = sensor == 0 ? motion_.scope_pose() : motion_.ett_pose();
  sample.position_m = array_of(pose.position);
  sample.orientation_wxyz = {pose.orientation.w(), pose.orientation.x(), pose.orientation.y(), pose.orientation.z()};
  return sample;
}

std::optional<double> InteractiveSource::clock_s() const {
  if (!options_.pace) return std::nullopt;
  if (!started_) return 0.0;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start_).count();
}

// Paused: no sample is made and no frame stepped; the inputs read meanwhile apply in order up to the press that
// resumes (or finishes) the trial.
void InteractiveSource::wait_while_paused() {
  while (paused_ && !motion_.finished()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(4));
    {
      const std::lock_guard lock(posted_mutex_);
      for (InteractiveEvent& event : posted_) pending_.push_back(std::move(event));
      posted_.clear();
    }
    while (paused_ && !motion_.finished() && !pending_.empty()) {
      apply(pending_.front());
      pending_.pop_front();
    }
  }
}

bool InteractiveSource::poll(double until_s, std::vector<SensorSample>& out) {
  if (ended_) return false;
  if (!started_) {
    wall_start_ = std::chrono::steady_clock::now();
    started_ = true;
  }
  if (options_.pace) wait_while_paused();
  const auto due = wall_start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                     std::chrono::duration<double>(until_s));
  if (options_.pace) std::this_thread::sleep_until(due);
  lag_ = options_.pace ? std::max(std::chrono::steady_clock::duration{}, std::chrono::steady_clock::now() - due)
                       : std::chrono::steady_clock::duration{};
  {
    const std::lock_guard lock(posted_mutex_);
    for (InteractiveEvent& event : posted_) pending_.push_back(std::move(event));
    posted_.clear();
  }
  // Every sample received by `until_s`, in time order across the sensors (the motion advances monotonically).
  for (;;) {
    std::size_t next = sensors_.size();
    double next_t = 0;
    for (std::size_t sensor = 0; sensor < sensors_.size(); ++sensor) {
      const double t = static_cast<double>(next_index_[sensor]) / sensors_[sensor].rate_hz;
      if (t + kLatency_s <= until_s && (next == sensors_.size() || t < next_t)) {
        next = sensor;
        next_t = t;
      }
    }
    if (next == sensors_.size()) break;
    out.push_back(make_sample(next, next_index_[next]++));
  }
  // Unpaced (tests): every input posted so far belongs to this poll.
  if (!options_.pace) apply_due(std::chrono::steady_clock::time_point::max());
  if (motion_.finished()) ended_ = true;
  return !ended_;
}
}  // namespace eti::recorder
