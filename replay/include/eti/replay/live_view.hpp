#pragma once
// The live view of a trial being recorded (`eti record --input interactive`): the renderer draws the simulation's
// current State (skinned tissue, the ETT along its particles, saliva) in the viewer's layouts, with the real-time
// guidance overlays of seed 5.7 (gum force colour, laser dot with the structure's name, % glottic opening, timer,
// outcome message) and a key help panel at the right. The caller pushes each frame's logged values and State;
// the recorder is not a dependency (cli wires the two). LiveWindow is the HighGUI window that shows the frames and
// reads the keyboard: presses as events, held keys from the X server's keyboard state.
#include <Eigen/Core>
#include <array>
#include <chrono>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "eti/geometry/pose.hpp"
#include "eti/replay/logged_trial.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/replay_viewer.hpp"
#include "eti/sim/state.hpp"

namespace eti::render {

/// What one recorded frame shows (NaN / absent: not drawn).
struct LiveFrame {
  double time_s = 0.0;                          // end of the frame
  std::array<double, 3> controls_rad{0, 0, 0};  // head, jaw, table
  std::optional<geometry::Pose> laryngoscope, ett;
  double gum_force_N = std::numeric_limits<double>::quiet_NaN();
  double glottic_opening_frac = std::numeric_limits<double>::quiet_NaN();
  double insertion_depth_m = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d blade_tip_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d sightline_hit_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  int sightline_label = -1;
  std::vector<LoggedEvent> events;
  std::string outcome;  // "" while none; "trachea" | "esophagus" once the tube is there
};

/// A frame the simulation finished, as the live view draws it: its values, a copy of the simulation's State at its
/// end, and what the status lines say of it.
struct PublishedFrame {
  LiveFrame frame;
  sim::State state;
  std::int64_t tick = -1;
  bool scope_active = true;  // the laryngoscope is the instrument the keys move
};

/// The hand-over from the simulation thread to the render thread: the simulation publishes every finished frame (its
/// State copied outside the lock into a spare buffer, then swapped in), the renderer takes the newest one (a swap).
/// A frame is never torn; frames the renderer did not take are dropped, their events carried into the next one.
class FrameMailbox {
 public:
  /// Simulation thread.
  void publish(const LiveFrame& frame, const sim::State& state, std::int64_t tick, bool scope_active);
  /// Simulation thread, once: no more frames come.
  void close();
  /// Render thread: swaps the newest frame into `out` (its previous contents become the spare buffer). False when
  /// no frame was published since the last take.
  bool take(PublishedFrame& out);
  bool closed() const;
  /// Frames published, and taken by the renderer.
  std::int64_t published() const;
  std::int64_t taken() const;

 private:
  mutable std::mutex mutex_;
  PublishedFrame slot_, spare_;  // slot_ under mutex_; spare_ only on the simulation thread
  bool fresh_ = false, closed_ = false;
  std::int64_t published_ = 0, taken_ = 0;
};

class LiveView {
 public:
  /// `help_lines` are drawn in the panel right of the view (the window is `width` + panel width wide).
  LiveView(const OffscreenContext& context, std::string scene_text, double dt_s, std::vector<std::string> labels,
           int width, int height, std::vector<std::string> help_lines);
  ~LiveView();
  LiveView(const LiveView&) = delete;
  LiveView& operator=(const LiveView&) = delete;

  /// Appends a frame; `state` (the simulation at the end of that frame) must stay valid until compose().
  void push(const LiveFrame& frame, const sim::State& state);
  /// The trial's final outcome (shown from the last frame on).
  void set_outcome(const std::string& result);
  /// The view keys: v layout, o overlays, [ ] azimuth, - = elevation, z x zoom. False for other keys.
  bool handle_key(int key);
  static bool is_view_key(int key);
  /// The last pushed frame drawn, overlays and the help panel with `status` lines under the help.
  ShownFrame compose(const std::vector<std::string>& status);
  size_t frame_count() const;
  ViewKind layout() const { return layout_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  ViewKind layout_ = ViewKind::split;
  bool overlays_on_ = true;
};

/// Width of the help panel LiveView adds right of the view.
constexpr int kLiveHelpPanelWidth = 330;

/// The mouse since the last read: drags with the left and the right button (pixels, x right, y down) and wheel
/// notches (positive away from the user).
struct MouseMotion {
  double left_dx_px = 0, left_dy_px = 0;
  double right_dx_px = 0, right_dy_px = 0;
  double wheel_notches = 0;
};

/// The keyboard as a sampling thread reads it: the keys pressed since its last read, in order, the keys held, and
/// when it read them.
struct KeySample {
  std::vector<int> pressed;
  std::vector<int> held;
  std::chrono::steady_clock::time_point read_at;
};

class LiveWindow {
 public:
  virtual ~LiveWindow() = default;
  virtual void show(const ShownFrame& frame) = 0;
  /// Keys pressed since the last call, waiting at most `wait_ms` (>= 1) for events (ASCII: Tab 9, Enter 13, Esc 27;
  /// a closed window or the safety timeout gives Esc).
  virtual std::vector<int> pressed_keys(int wait_ms) = 0;
  /// The keys held now (lowercase letters and ' '). Read from the X server's keyboard state when libX11 can be
  /// loaded (true key-up, as xdotool keydown / keyup); otherwise a key counts as held for 0.3 s after each press
  /// (the keyboard's auto-repeat keeps it held).
  virtual std::vector<int> held_keys() = 0;
  /// True when held keys come from the X keyboard state.
  virtual bool reads_keyboard_state() const = 0;
  /// The mouse motion since the last call (events arrive while pressed_keys waits).
  virtual MouseMotion mouse_motion() { return {}; }
  /// Reads the keyboard on a thread of its own (an X connection of its own), `rate_hz` times a second, however
  /// fast the window draws: `on_keys` gets each read with a key pressed or the held keys changed, on that thread.
  /// pressed_keys then gives only the Esc of a closed window or the timeout. False (and nothing started) when the
  /// X keyboard cannot be read; the window's own keys then stay with pressed_keys / held_keys.
  virtual bool sample_keys(std::function<void(const KeySample&)> on_keys, double rate_hz) {
    (void)on_keys;
    (void)rate_hz;
    return false;
  }
};

/// A HighGUI window titled `title`; closes (Esc) after `max_wall_s`. Records the texts shown when `shown_texts`.
std::unique_ptr<LiveWindow> make_live_window(const std::string& title, double max_wall_s,
                                             std::vector<std::vector<std::string>>* shown_texts = nullptr);
}  // namespace eti::render
