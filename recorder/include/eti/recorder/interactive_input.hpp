#pragma once
// A trial without hardware (`eti record --input interactive`): a person drives the laryngoscope, the ETT and the
// hand controller with the keyboard. InteractiveMotion is the pure key -> pose mapping (held keys move the active
// instrument at fixed rates in its own frame); InteractiveSource turns it into the sensor streams the other sources
// produce (the two EM trackers at 120 Hz, the hand controller at 90 Hz, device time stamps), paced to wall time, so
// the log is a normal trial log. The window that shows the trial and reads the keyboard is not here (cli/replay):
// it hands the held keys and the key presses to the source between frames.
//
// Keys (lowercase ASCII; ' ' is the space bar), the active instrument in its own frame (airway/instruments.hpp:
// laryngoscope +x along the blade toward its tip, +z up the handle; ETT +x from the connector toward the tip):
//   w / s   forward / back (+x / -x)          a / d   left / right (+y / -y)      r / f   up / down (+z / -z)
//   i / k   pitch tip up / down (about y)     j / l   yaw tip left / right (z)    q / e   roll (-x / +x)
//   t / g   head up / down (head stick)       y / h   jaw open / close            b / n   table up / down
//   space   suction trigger (held)            Tab     switch instrument           Enter / Esc   finish the trial
//   p       pause / resume the trial clock (InteractiveSource: no frame is stepped while paused)
// Mouse, the active instrument: left drag moves it (right: -y, down: -z), right drag turns it (right: yaw tip right,
// down: pitch tip down), the wheel moves it forward / back (+x / -x).
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "eti/geometry/pose.hpp"
#include "eti/recorder/input_source.hpp"

namespace eti::recorder {

struct OperatorScene;

enum class InteractiveInstrument { laryngoscope, ett };

struct InteractiveRates {
  double translate_m_per_s = 0.02;  // a held translation key
  double rotate_rad_per_s = 0.5;    // a held rotation key
  double drag_m_per_px = 1e-4;      // a left-button drag: 0.1 mm per pixel
  double drag_rad_per_px = 2e-3;    // a right-button drag: 2 mrad per pixel
  double wheel_m_per_notch = 1e-3;  // one wheel notch
};

constexpr int kKeyTab = 9;
constexpr int kKeyEnter = 13;
constexpr int kKeyEscape = 27;
constexpr int kKeyPause = 'p';  // InteractiveSource: pauses / resumes the trial clock

/// One line of the key help (what the window's help panel and replay/INTERACTIVE.md show).
struct InteractiveKeyHelp {
  std::string keys;
  std::string action;
};
std::vector<InteractiveKeyHelp> interactive_key_help(const InteractiveRates& rates = {});

/// True for the keys that act while held (motion, sticks, suction), false for the others.
bool is_held_key(int key);

class InteractiveMotion {
 public:
  InteractiveMotion(const geometry::Pose& scope_start, const geometry::Pose& ett_start, InteractiveRates rates = {});
  /// The keys held from now on (lowercase ASCII; keys that do not act while held are ignored).
  void set_held_keys(std::span<const int> keys);
  /// A key press: Tab switches the instrument, Enter or Esc finishes. Returns true when the key did something.
  bool press(int key);
  /// Moves the active instrument by the held keys for `dt_s` (>= 0): translation in its frame, then rotation about
  /// its origin.
  void advance(double dt_s);
  /// A mouse drag of (`dx_px` right, `dy_px` down) pixels, applied to the active instrument at once: with the left
  /// button a translation in its frame (right -> -y, down -> -z), with the right button (`turn`) a rotation (right ->
  /// yaw tip right, down -> pitch tip down). Non-finite values are refused.
  void drag(double dx_px, double dy_px, bool turn);
  /// Wheel notches (positive away from the user): forward (+x) or back along the active instrument.
  void wheel(double notches);

  const geometry::Pose& scope_pose() const { return scope_; }
  const geometry::Pose& ett_pose() const { return ett_; }
  InteractiveInstrument active() const { return active_; }
  /// The hand controller's activations (head_stick, jaw_stick, table_stick, suction_trigger): -1, 0 or 1 per stick,
  /// 0 or 1 for the trigger.
  std::array<double, 4> activation() const;
  bool finished() const { return finished_; }
  const InteractiveRates& rates() const { return rates_; }

 private:
  bool held(int key) const;
  geometry::Pose& active_pose() { return active_ == InteractiveInstrument::laryngoscope ? scope_ : ett_; }
  geometry::Pose scope_, ett_;
  InteractiveRates rates_;
  InteractiveInstrument active_ = InteractiveInstrument::laryngoscope;
  std::vector<int> held_;
  bool finished_ = false;
};

/// Where the instruments start: the synthetic operator's poses at t = 0 (the blade 3 cm outside the mouth on the
/// oral axis, the tube held 9 cm outside aimed at the airway).
struct InteractiveStart {
  geometry::Pose scope, ett;
  std::string scope_sensor = "scope_tracker", ett_sensor = "ett_tracker", hand_sensor = "hand_controller";
};
InteractiveStart interactive_start(const OperatorScene& scene);

struct InteractiveSourceOptions {
  InteractiveRates rates;
  double tracker_rate_hz = 120.0;  // both EM trackers
  double hand_rate_hz = 90.0;      // the hand controller
  /// Pace to wall time (a live source). Off in tests: poll then returns at once.
  bool pace = true;
};

/// An input the window read (on its own thread), stamped with the wall time it was read: a key press, the set of
/// keys held from then on, a drag (left button: move; right: turn) of (`dx`, `dy`) pixels, or `dx` wheel notches.
struct InteractiveEvent {
  enum class Kind { press, held, drag, turn, wheel };
  Kind kind = Kind::press;
  std::chrono::steady_clock::time_point read_at;
  int key = 0;
  std::vector<int> held;
  double dx = 0, dy = 0;
};

/// The live keyboard source. Sample k of a sensor is taken at trial time k / rate (from 0), received 3 ms later;
/// its device clock runs from a fixed per-sensor offset. Each sample carries the instruments' poses after the motion
/// has been advanced to its time with the keys held at that moment. poll(until) first waits until `until` has
/// passed on the wall clock since the first poll (never runs ahead of real time; a slower simulation makes trial
/// time run slower than the wall). The source ends at the first poll after finish.
class InteractiveSource final : public InputSource {
 public:
  InteractiveSource(const InteractiveStart& start, InteractiveSourceOptions options = {});
  const std::vector<SensorInfo>& sensors() const override { return sensors_; }
  std::string description() const override { return "interactive:keyboard"; }
  bool live() const override { return options_.pace; }
  bool poll(double until_s, std::vector<SensorSample>& out) override;
  /// Paced: the wall clock since the first poll (0 before it), which the frames' lag is measured against.
  std::optional<double> clock_s() const override;

  /// True while the trial clock is paused (P); from any thread.
  bool paused() const { return paused_; }
  /// Wall time spent paused so far, s; from any thread.
  double paused_s() const { return paused_s_; }

  /// From any thread: an input to apply at the first sample due at or after the wall time it was read (the trial's
  /// lag behind the wall clock at that poll subtracted), so the samples, and the log, follow when the keys were
  /// read, not when the window drew. Events not yet due wait for a later poll.
  void post(InteractiveEvent event);

  /// The keyboard, between polls (see InteractiveMotion), on the polling thread.
  void set_held_keys(std::span<const int> keys) { motion_.set_held_keys(keys); }
  bool press(int key) { return motion_.press(key); }
  /// The mouse, between polls: the next sample carries the moved instrument.
  void drag(double dx_px, double dy_px, bool turn) { motion_.drag(dx_px, dy_px, turn); }
  void wheel(double notches) { motion_.wheel(notches); }
  const InteractiveMotion& motion() const { return motion_; }

 private:
  SensorSample make_sample(std::size_t sensor, std::int64_t index);
  void apply(const InteractiveEvent& event);
  void apply_due(std::chrono::steady_clock::time_point due);
  void wait_while_paused();
  InteractiveMotion motion_;
  InteractiveSourceOptions options_;
  std::vector<SensorInfo> sensors_;
  std::vector<double> clock_offsets_s_;
  std::vector<std::int64_t> next_index_;
  double motion_time_s_ = 0.0;
  bool started_ = false;
  bool ended_ = false;
  std::chrono::steady_clock::time_point wall_start_;
  std::mutex posted_mutex_;
  std::deque<InteractiveEvent> posted_;        // under posted_mutex_, in the order read
  std::deque<InteractiveEvent> pending_;       // taken from posted_, not yet due
  std::chrono::steady_clock::duration lag_{};  // wall clock minus trial time at this poll
  std::atomic<bool> paused_ = false;
  std::atomic<double> paused_s_ = 0.0;
  std::chrono::steady_clock::time_point paused_at_;
};
}  // namespace eti::recorder
