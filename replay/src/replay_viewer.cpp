#include "eti/replay/replay_viewer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "eti/common/error.hpp"
#include "eti/schema/log_enums.hpp"

namespace eti::render {
namespace {
constexpr int kTimelineHeight = 18;

// Event colours on the timeline (BGR-free: RGBA written straight into the image).
cv::Scalar event_colour(int logged_code) {
  using schema::EventKind;
  switch (schema::event_kind_from_code(logged_code).value_or(EventKind::trial_start)) {
    case EventKind::blade_insertion:
    case EventKind::blade_withdrawal:
      return cv::Scalar(80, 200, 255, 255);
    case EventKind::ett_insertion:
    case EventKind::ett_withdrawal:
    case EventKind::ett_placed:
      return cv::Scalar(255, 255, 255, 255);
    case EventKind::suction_start:
    case EventKind::suction_stop:
      return cv::Scalar(120, 255, 120, 255);
    case EventKind::outcome:
    case EventKind::trial_end:
      return cv::Scalar(255, 220, 40, 255);
    default:
      return cv::Scalar(160, 160, 160, 255);
  }
}
}  // namespace

void ScriptedFrontEnd::show(const ShownFrame& frame) {
  shown_texts_.push_back(frame.texts);
  shown_times_.push_back(frame.time_s);
  last_image_ = frame.image;
}

int ScriptedFrontEnd::next_key(int /*wait_ms*/) { return next_ < keys_.size() ? keys_[next_++] : 27; }

ReplayViewer::ReplayViewer(const OffscreenContext& context, const LoggedTrial& trial, int width, int height,
                           std::vector<std::string> captions, StateSource* states)
    : trial_(trial),
      renderer_(std::make_unique<Renderer>(context, width, height - kTimelineHeight)),
      scene_(std::make_unique<TrialScene>(trial, *renderer_, 0.002, states)),
      settings_(scene_->default_settings()),
      captions_(std::move(captions)),
      time_s_(trial.time_s.front()) {}

int ReplayViewer::handle_key(int key, int scale) {
  if (editing_comment_) {
    if (key == '\r' || key == '\n' || key == 27)
      editing_comment_ = false;
    else if ((key == 8 || key == 127) && !comment_.empty())
      comment_.pop_back();
    else if (key >= 32 && key < 127 && comment_.size() < 200)
      comment_ += static_cast<char>(key);
    return 0;
  }
  const double frame_s = trial_.dt_s > 0 ? trial_.dt_s : 1.0 / 60.0;
  const double start = trial_.time_s.front(), end = trial_.time_s.back();
  auto seek = [&](double t) { time_s_ = std::clamp(t, start, end); };
  switch (key) {
    case ' ':
      playing_ = !playing_;
      if (playing_ && time_s_ >= end) time_s_ = start;
      break;
    case '.':
      playing_ = false;
      seek(time_s_ + frame_s);
      break;
    case ',':
      playing_ = false;
      seek(time_s_ - frame_s);
      break;
    case ']':
      seek(time_s_ + 1.0);
      break;
    case '[':
      seek(time_s_ - 1.0);
      break;
    case '+':
      speed_ = std::min(8.0, speed_ * 2);
      break;
    case '-':
      speed_ = std::max(0.125, speed_ / 2);
      break;
    case 'v':
      layout_ = static_cast<ViewKind>((static_cast<int>(layout_) + 1) % 4);
      break;
    case 'o':
      overlays_on_ = !overlays_on_;
      break;
    case 'a':
      settings_.orbit.azimuth_deg -= 10;
      break;
    case 'd':
      settings_.orbit.azimuth_deg += 10;
      break;
    case 'w':
      settings_.orbit.elevation_deg = std::min(89.0, settings_.orbit.elevation_deg + 10);
      break;
    case 's':
      settings_.orbit.elevation_deg = std::max(-89.0, settings_.orbit.elevation_deg - 10);
      break;
    case 'z':
      settings_.orbit.distance_m = std::max(0.03, settings_.orbit.distance_m / 1.2);
      break;
    case 'x':
      settings_.orbit.distance_m = std::min(2.0, settings_.orbit.distance_m * 1.2);
      break;
    case 'c':
      editing_comment_ = true;
      break;
    default:
      if (key >= '1' && key <= '9' && key - '0' <= scale) return key - '0';
      break;
  }
  return 0;
}

void ReplayViewer::advance(double wall_dt_s) {
  if (!playing_) return;
  time_s_ += wall_dt_s * speed_;
  if (time_s_ >= trial_.time_s.back()) {
    time_s_ = trial_.time_s.back();
    playing_ = false;
  }
}

ShownFrame ReplayViewer::compose() {
  const size_t frame = trial_.frame_at(time_s_);
  const std::vector<ViewPane> panes = draw_view(*renderer_, scene_->frame_scene(frame), layout_, settings_);
  Image view = renderer_->read_pixels();
  OverlayFrame overlay = scene_->overlay_frame(frame);
  overlay.time_s = time_s_ - trial_.time_s.front();
  overlay.captions = captions_;
  overlay.captions.push_back(
      fmt::format("{} x{:g}  [{}]", playing_ ? "playing" : "paused", speed_, view_kind_name(layout_)));
  if (!status_.empty()) overlay.captions.push_back(status_);
  if (editing_comment_ || !comment_.empty())
    overlay.captions.push_back(fmt::format("comment: {}{}", comment_, editing_comment_ ? "_" : ""));
  OverlayToggles toggles;
  if (!overlays_on_) {
    toggles = parse_overlay_toggles("timer,captions");
  }
  ShownFrame shown;
  for (const DrawnText& text : draw_overlays(view, panes, overlay, toggles)) shown.texts.push_back(text.text);
  // Stack the view over the timeline.
  shown.image.width = view.width;
  shown.image.height = view.height + kTimelineHeight;
  shown.image.rgba = view.rgba;
  shown.image.rgba.resize(static_cast<size_t>(shown.image.width) * shown.image.height * 4, 0);
  cv::Mat canvas(shown.image.height, shown.image.width, CV_8UC4, shown.image.rgba.data());
  const cv::Rect bar(0, view.height, view.width, kTimelineHeight);
  canvas(bar).setTo(cv::Scalar(30, 30, 30, 255));
  const double start = trial_.time_s.front(), span = std::max(1e-9, trial_.time_s.back() - start);
  auto x_of = [&](double t) { return static_cast<int>(std::lround((t - start) / span * (view.width - 1))); };
  cv::rectangle(canvas, cv::Point(0, view.height + 7), cv::Point(x_of(time_s_), view.height + 11),
                cv::Scalar(90, 140, 230, 255), cv::FILLED);
  for (const LoggedEvent& event : trial_.events)
    cv::line(canvas, cv::Point(x_of(event.time_s), view.height + 2),
             cv::Point(x_of(event.time_s), view.height + kTimelineHeight - 3), event_colour(event.kind), 2);
  cv::line(canvas, cv::Point(x_of(time_s_), view.height), cv::Point(x_of(time_s_), shown.image.height - 1),
           cv::Scalar(255, 255, 255, 255), 1);
  shown.time_s = time_s_;
  shown.playing = playing_;
  return shown;
}

ViewRunResult run_viewer(ReplayViewer& viewer, FrontEnd& front_end, const std::optional<ViewRating>& rating,
                         int frame_ms) {
  ViewRunResult result;
  const int scale = rating ? rating->scale : 0;  // no rating target: number keys do nothing
  for (;;) {
    front_end.show(viewer.compose());
    const int key = front_end.next_key(viewer.playing() ? frame_ms : 100);
    if (!viewer.editing_comment() && (key == 'q' || key == 27)) break;
    if (key >= 0) {
      if (const int score = viewer.handle_key(key, scale); score > 0) {
        append_rating(rating->ratings_csv, {rating->rater_id, rating->trial_id, score, scale, "", viewer.comment()});
        ++result.ratings_given;
        result.last_score = score;
        viewer.set_status(fmt::format("rated {} of {} -> {}", score, scale, rating->ratings_csv.filename().string()));
      }
    }
    viewer.advance(frame_ms / 1000.0);
  }
  result.frame = viewer.frame();
  result.time_s = viewer.time_s();
  result.layout = viewer.layout();
  return result;
}

RatingRunResult run_rating_session(RatingSession& session, FrontEnd& front_end, const OffscreenContext& context,
                                   int width, int height, int frame_ms, const StateSourceFactory& states) {
  RatingRunResult result;
  const int scale = session.options().scale;
  while (const std::optional<SessionTrial> trial = session.current()) {
    const LoggedTrial log = read_logged_trial(trial->log);
    std::unique_ptr<StateSource> source;
    std::string drawn_from_log;
    if (states) {
      try {
        source = states(trial->log);
      } catch (const Error&) {  // its reason names the log's path, which blind mode must not show
        drawn_from_log = "drawn from the log (no re-simulation)";
      }
    }
    ReplayViewer viewer(context, log, width, height,
                        {trial->display_name(session.options().blind),
                         fmt::format("rate 1-{} with the number keys, c: comment", scale)},
                        source.get());
    viewer.set_status(drawn_from_log);
    for (;;) {
      front_end.show(viewer.compose());
      const int key = front_end.next_key(viewer.playing() ? frame_ms : 100);
      if (!viewer.editing_comment() && (key == 'q' || key == 27)) return result;
      if (key < 0) {
        viewer.advance(frame_ms / 1000.0);
        continue;
      }
      const int score = viewer.handle_key(key, scale);
      if (score > 0) {
        session.rate(score, viewer.comment());
        ++result.rated_now;
        break;
      }
      viewer.advance(frame_ms / 1000.0);
    }
  }
  result.completed = true;
  return result;
}
}  // namespace eti::render
