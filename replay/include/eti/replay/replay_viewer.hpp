#pragma once
// The instructor's replay viewer and the rating loop, independent of any window system: a front end shows composed
// frames and hands over every input event since the last turn (keys in the order pressed, clicks and drags); the
// loop applies all of them, in order, before it composes the next frame, so no key press and no typed character is
// lost however slow a frame is. Keys (ASCII, the same in every front end):
//   space play/pause   . , step a frame   ] [ seek +-1 s (also the right / left arrows)   + - speed
//   n p jump to the next / previous event (blade, tube, suction, outcome)   > < jump to the end / start (End, Home)
//   v layout   o overlays on/off   a d orbit azimuth   w s elevation   z x zoom
//   c comment (type, Enter ends; the comment goes with the next rating and is then cleared)   1..scale rate
//   q / Esc quit
// Mouse: a left click on the timeline seeks there; dragging along it scrubs. Playback runs on the wall clock: at x1
// one second of trial per second; when drawing is slower than the log's frame rate frames are dropped (never the
// pace) and the panel says how many frames a second are shown. The timeline at the bottom marks the events with a
// legend and has a time axis in seconds.
//
// Scripts (eti view --keys / --script, eti rate --keys, ScriptedFrontEnd::parse): each byte is one key in its own
// turn (one composed frame each), except
//   {...}        a burst: every key inside is delivered in one turn (as keys typed while a frame renders)
//   \r \e \t \b  Enter, Esc, Tab, Backspace;  \\ \{ \} \@ the characters themselves (inside bursts too)
//   @wait MS;    no input for MS milliseconds of wall time (playback runs meanwhile)
//   @click P;    a left click on the timeline at P % of its width (0..100)
//   @drag P Q;   left button down at P %, moved to Q % in ten turns, released there
// The script ends with the front end closing (so a script that ends inside a comment still closes the viewer).
#include <chrono>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "eti/replay/logged_trial.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/overlays.hpp"
#include "eti/replay/rating_session.hpp"
#include "eti/replay/renderer.hpp"
#include "eti/replay/state_source.hpp"
#include "eti/replay/trial_scene.hpp"

namespace eti::render {

/// Keys without an ASCII code, as a window delivers them.
constexpr int kKeyLeft = 0x10001;
constexpr int kKeyRight = 0x10002;
constexpr int kKeyHome = 0x10003;
constexpr int kKeyEnd = 0x10004;

/// Where the timeline is in a shown frame (image pixels).
struct TimelineArea {
  int x_px = 0, y_px = 0, width_px = 0, height_px = 0;
};

/// A shown frame: the pixels and every text drawn on them (what a test reads from the screen).
struct ShownFrame {
  Image image;
  std::vector<std::string> texts;
  double time_s = 0;
  bool playing = false;
  TimelineArea timeline;
};

/// One input event: a key press (ASCII or kKey*), the left mouse button going down / moving while down / going up
/// at an image pixel, or the front end closing (its window closed, a script ended, the safety timeout).
struct InputEvent {
  enum class Kind { key, press, drag, release, close };
  Kind kind = Kind::key;
  int key = 0;
  int x_px = 0, y_px = 0;
  static InputEvent of_key(int key) { return {Kind::key, key, 0, 0}; }
  static InputEvent pointer(Kind kind, int x_px, int y_px) { return {kind, 0, x_px, y_px}; }
  static InputEvent closing() { return {Kind::close, 0, 0, 0}; }
};

class FrontEnd {
 public:
  virtual ~FrontEnd() = default;
  virtual void show(const ShownFrame& frame) = 0;
  /// Every event since the last call, in order (never only the last), waiting at most `wait_ms` for the first.
  virtual std::vector<InputEvent> events(int wait_ms) = 0;
  /// The wall clock playback runs on, s.
  virtual double now_s() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
};

/// One turn of a script: its events (resolved against the last shown frame: `timeline_pct` >= 0 puts a pointer
/// event at that share of the timeline) or a wait.
struct ScriptEvent {
  InputEvent event;
  double timeline_pct = -1;
};
struct ScriptTurn {
  std::vector<ScriptEvent> events;
  double wait_s = 0;
};

/// A scripted front end for tests and batch use: plays the turns in order (then closes), records every shown
/// frame's texts, time and wall time, and keeps the last image. Its clock is the steady clock, or with `turn_s` > 0
/// a simulated one that every turn moves on by `turn_s` (deterministic playback; waits then take no real time).
class ScriptedFrontEnd : public FrontEnd {
 public:
  /// One key per turn.
  explicit ScriptedFrontEnd(const std::vector<int>& keys, double turn_s = 0);
  explicit ScriptedFrontEnd(std::vector<ScriptTurn> turns, double turn_s = 0)
      : turns_(std::move(turns)), turn_s_(turn_s) {}
  /// The script syntax of the header comment; throws eti::Error (naming `source`) for a malformed directive.
  static std::vector<ScriptTurn> parse(const std::string& text, const std::string& source = "script");
  void show(const ShownFrame& frame) override;
  std::vector<InputEvent> events(int wait_ms) override;
  double now_s() const override { return turn_s_ > 0 ? simulated_now_s_ : FrontEnd::now_s(); }
  const std::vector<std::vector<std::string>>& shown_texts() const { return shown_texts_; }
  const std::vector<double>& shown_times() const { return shown_times_; }
  const std::vector<double>& shown_wall_s() const { return shown_wall_s_; }
  const std::vector<bool>& shown_playing() const { return shown_playing_; }
  const Image& last_image() const { return last_image_; }

 private:
  std::vector<ScriptTurn> turns_;
  double turn_s_ = 0, simulated_now_s_ = 0;
  size_t next_ = 0;
  double wait_until_s_ = -1, delivered_s_ = 0;
  TimelineArea timeline_;
  std::vector<std::vector<std::string>> shown_texts_;
  std::vector<double> shown_times_, shown_wall_s_;
  std::vector<bool> shown_playing_;
  Image last_image_;
};

/// An OpenCV HighGUI window without toolbar or status bar (Debian's OpenCV 4.6 is built with Qt 5); needs a
/// display. Key presses come from the X server (every one, in order; see x_keyboard.hpp) when it can be reached,
/// otherwise from HighGUI's waitKey; mouse events from HighGUI's callback. Records the texts it shows (the same
/// list the test reads) and closes after `max_wall_s` seconds as a safety net.
std::unique_ptr<FrontEnd> make_window_front_end(const std::string& title, double max_wall_s,
                                                std::vector<std::vector<std::string>>* shown_texts = nullptr);

/// One trial in the viewer: play state, camera, layout, overlays; composes frames.
class ReplayViewer {
 public:
  /// `states` (may be null; must outlive the viewer): frames draw the re-simulated State (see TrialScene).
  ReplayViewer(const OffscreenContext& context, const LoggedTrial& trial, int width, int height,
               std::vector<std::string> captions, StateSource* states = nullptr);
  /// Applies a key; returns the score when the key rates (1..scale), 0 otherwise.
  int handle_key(int key, int scale);
  /// Applies a pointer event: a press or drag on the timeline seeks to the time under it (a press elsewhere does
  /// nothing, and neither do the drags that follow it).
  void handle_pointer(const InputEvent& event);
  /// While playing, puts the playhead where the wall clock says: the time when playback (re)started plus the wall
  /// time since then times the speed; stops at the end. A seek, a speed change or a pause restarts the clock.
  void advance_to(double wall_s);
  /// Composes the frame at the playhead; `wall_s` (when playing) counts the frames shown per second.
  ShownFrame compose(double wall_s = 0);
  double time_s() const { return time_s_; }
  /// The log frame shown at the playhead.
  size_t frame() const { return trial_.frame_at(time_s_); }
  ViewKind layout() const { return layout_; }
  double speed() const { return speed_; }
  /// A line shown under the captions (e.g. "rated 4"); empty hides it.
  void set_status(std::string status) { status_ = std::move(status); }
  bool playing() const { return playing_; }
  bool editing_comment() const { return editing_comment_; }
  const std::string& comment() const { return comment_; }
  /// Ends and empties the comment (after a rating took it).
  void clear_comment() {
    comment_.clear();
    editing_comment_ = false;
  }
  /// Trial time and wall time played so far (for the achieved rate).
  double played_trial_s() const { return played_trial_s_; }
  double played_wall_s() const { return played_wall_s_; }
  /// Frames composed while playing.
  size_t played_frames() const { return played_frames_; }

 private:
  void seek(double time_s);
  void jump_to_event(bool forward);
  void edit_comment(int key);
  bool handle_view_key(int key);  // layout, overlays, camera; false for other keys
  void draw_timeline(ShownFrame& shown, int view_height);
  std::string play_caption() const;
  const LoggedTrial& trial_;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<TrialScene> scene_;
  ViewSettings settings_;
  std::vector<std::string> captions_;
  double time_s_ = 0;
  bool playing_ = false;
  double speed_ = 1.0;
  ViewKind layout_ = ViewKind::split;
  bool overlays_on_ = true;
  bool editing_comment_ = false;
  bool scrubbing_ = false;
  std::string comment_;
  std::string status_;
  // The playback clock: wall and trial time when playback (re)started; NaN: restart at the next advance_to.
  double anchor_wall_s_ = std::numeric_limits<double>::quiet_NaN();
  double anchor_time_s_ = 0;
  double last_wall_s_ = std::numeric_limits<double>::quiet_NaN();
  double played_trial_s_ = 0, played_wall_s_ = 0;
  size_t played_frames_ = 0;
  std::vector<double> shown_wall_s_;  // composes of the last second while playing
  TimelineArea timeline_;
};

/// Where `eti view` writes a rating given in the viewer.
struct ViewRating {
  std::filesystem::path ratings_csv;
  std::string rater_id, trial_id;
  int scale = 3;
};
struct ViewRunResult {
  size_t frame = 0;  // the frame shown when the viewer closed
  double time_s = 0;
  ViewKind layout = ViewKind::split;
  int ratings_given = 0;
  int last_score = 0;
  double played_trial_s = 0, played_wall_s = 0;  // playback: trial time shown against the wall time it took
  size_t played_frames = 0;                      // frames shown while playing
};
/// One trial in the viewer until 'q' / Esc (or the front end closes). With `rating`, each number key 1..scale
/// appends a rating (with the comment typed so far, which is then cleared) to the ratings CSV durably the moment it
/// is given, and the viewer stays open (the last rating given is the rater's final word). `frame_ms` is the
/// shortest wall time per frame while playing.
ViewRunResult run_viewer(ReplayViewer& viewer, FrontEnd& front_end, const std::optional<ViewRating>& rating,
                         int frame_ms = 15);

struct RatingRunResult {
  size_t rated_now = 0;
  bool completed = false;  // every trial rated
};

/// Walks the rater through the session's unrated trials with `front_end`: one viewer per trial, rating keys
/// append the rating (durably) and move on; keys that came after the rating in the same turn go to the next trial.
/// `frame_ms` is the shortest wall time per frame while playing. With `states`, each trial is drawn from its
/// re-simulated State (as eti view and eti render do); a trial the factory cannot open (eti::Error) is drawn from
/// its log alone, and the viewer says so.
RatingRunResult run_rating_session(RatingSession& session, FrontEnd& front_end, const OffscreenContext& context,
                                   int width, int height, int frame_ms = 15, const StateSourceFactory& states = {});
}  // namespace eti::render
