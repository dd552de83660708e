#pragma once
// The instructor's replay viewer and the rating loop, independent of any window system: a front end shows composed
// frames and returns keys. Keys (ASCII, the same in every front end):
//   space play/pause   . , step a frame   ] [ seek +-1 s   + - speed   v layout   o overlays on/off
//   a d orbit azimuth   w s elevation   z x zoom   c comment (type, Enter ends)   1..scale rate   q / Esc quit
// The timeline at the bottom marks the events (insertions, suction, outcome).
#include <filesystem>
#include <functional>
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

/// A shown frame: the pixels and every text drawn on them (what a test reads from the screen).
struct ShownFrame {
  Image image;
  std::vector<std::string> texts;
  double time_s = 0;
  bool playing = false;
};

class FrontEnd {
 public:
  virtual ~FrontEnd() = default;
  virtual void show(const ShownFrame& frame) = 0;
  /// The next key (ASCII), or -1 when none came within `wait_ms`; a front end that closes returns 'q'.
  virtual int next_key(int wait_ms) = 0;
};

/// A scripted front end for tests and batch use: returns `keys` in order (then Esc, which ends a comment being typed
/// and then quits, so a script never hangs), records every shown frame's
/// texts, and keeps the last image.
class ScriptedFrontEnd : public FrontEnd {
 public:
  explicit ScriptedFrontEnd(std::vector<int> keys) : keys_(std::move(keys)) {}
  void show(const ShownFrame& frame) override;
  int next_key(int wait_ms) override;
  const std::vector<std::vector<std::string>>& shown_texts() const { return shown_texts_; }
  const std::vector<double>& shown_times() const { return shown_times_; }
  const Image& last_image() const { return last_image_; }

 private:
  std::vector<int> keys_;
  size_t next_ = 0;
  std::vector<std::vector<std::string>> shown_texts_;
  std::vector<double> shown_times_;
  Image last_image_;
};

/// An OpenCV HighGUI window (Debian's OpenCV 4.6 is built with Qt 5); needs a display. Records the texts it shows
/// (the same list the test reads) and quits after `max_wall_s` seconds as a safety net.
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
  /// Moves the playhead by `wall_dt_s` times the speed while playing (stops at the end).
  void advance(double wall_dt_s);
  ShownFrame compose();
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

 private:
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
  std::string comment_;
  std::string status_;
};

/// Where `eti view` writes a rating given in the viewer.
struct ViewRating {
  std::filesystem::path ratings_csv;
  std::string rater_id, trial_id;
  int scale = 5;
};
struct ViewRunResult {
  size_t frame = 0;  // the frame shown when the viewer closed
  double time_s = 0;
  ViewKind layout = ViewKind::split;
  int ratings_given = 0;
  int last_score = 0;
};
/// One trial in the viewer until 'q' / Esc (or the front end closes). With `rating`, each number key 1..scale
/// appends a rating (with the comment typed so far) to the ratings CSV durably the moment it is given, and the
/// viewer stays open (the last rating given is the rater's final word). `frame_ms` is the wait per frame.
ViewRunResult run_viewer(ReplayViewer& viewer, FrontEnd& front_end, const std::optional<ViewRating>& rating,
                         int frame_ms = 33);

struct RatingRunResult {
  size_t rated_now = 0;
  bool completed = false;  // every trial rated
};

/// Walks the rater through the session's unrated trials with `front_end`: one viewer per trial, rating keys
/// append the rating (durably) and move on. `frame_ms` is the wait per frame while playing. With `states`, each
/// trial is drawn from its re-simulated State (as eti view and eti render do); a trial the factory cannot open
/// (eti::Error) is drawn from its log alone, and the viewer says so.
RatingRunResult run_rating_session(RatingSession& session, FrontEnd& front_end, const OffscreenContext& context,
                                   int width, int height, int frame_ms = 33, const StateSourceFactory& states = {});
}  // namespace eti::render
