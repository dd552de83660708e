#include "eti/replay/replay_viewer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "eti/common/error.hpp"
#include "eti/schema/log_enums.hpp"

namespace eti::render {
namespace {
// The timeline under the view: the bar with the event marks and the playhead, the time axis, the legend.
constexpr int kBarHeight = 14;
constexpr int kAxisHeight = 14;
constexpr int kLegendHeight = 16;
constexpr int kTimelineHeight = kBarHeight + kAxisHeight + kLegendHeight;

// Event marks by what they are about; `other` (head, jaw and table adjustments, epiglottis contact) is drawn small
// and is not a jump target.
enum class Mark { blade, tube, suction, outcome, other };
constexpr const char* kMarkNames[] = {"blade", "tube", "suction", "outcome", "other"};

Mark mark_of(int logged_code) {
  using schema::EventKind;
  switch (schema::event_kind_from_code(logged_code).value_or(EventKind::trial_start)) {
    case EventKind::blade_insertion:
    case EventKind::blade_withdrawal:
      return Mark::blade;
    case EventKind::ett_insertion:
    case EventKind::ett_withdrawal:
    case EventKind::ett_placed:
      return Mark::tube;
    case EventKind::suction_start:
    case EventKind::suction_stop:
      return Mark::suction;
    case EventKind::outcome:
    case EventKind::trial_end:
      return Mark::outcome;
    default:
      return Mark::other;
  }
}

// RGBA, written straight into the image.
cv::Scalar mark_colour(Mark mark) {
  switch (mark) {
    case Mark::blade:
      return cv::Scalar(80, 200, 255, 255);
    case Mark::tube:
      return cv::Scalar(255, 255, 255, 255);
    case Mark::suction:
      return cv::Scalar(120, 255, 120, 255);
    case Mark::outcome:
      return cv::Scalar(255, 220, 40, 255);
    default:
      return cv::Scalar(150, 150, 150, 255);
  }
}

// A 1-2-5 tick step giving at most `max_ticks` intervals over `span_s`.
double nice_step(double span_s, int max_ticks) {
  const double raw = span_s / std::max(1, max_ticks);
  if (!(raw > 0)) return 1.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double share = raw / magnitude;
  return (share <= 1 ? 1 : share <= 2 ? 2 : share <= 5 ? 5 : 10) * magnitude;
}

double parse_number(const std::string& text, const std::string& source) {
  try {
    size_t used = 0;
    const double value = std::stod(text, &used);
    if (used == text.size() && std::isfinite(value)) return value;
  } catch (const std::exception&) {
  }
  throw Error(fmt::format("{}: '{}' is not a number", source, text));
}

// An escape after a backslash: Enter, Esc, Tab, Backspace, or the character itself.
int escaped(char c) {
  switch (c) {
    case 'r':
      return '\r';
    case 'e':
      return 27;
    case 't':
      return '\t';
    case 'b':
      return 8;
    default:
      return static_cast<unsigned char>(c);
  }
}

// "@wait MS;", "@click P;" or "@drag P Q;" (the text between '@' and ';').
void parse_directive(const std::string& directive, const std::string& source, std::vector<ScriptTurn>& turns) {
  std::vector<std::string> words;
  for (size_t at = 0; at < directive.size();) {
    const size_t end = std::min(directive.find(' ', at), directive.size());
    if (end > at) words.push_back(directive.substr(at, end - at));
    at = end + 1;
  }
  auto percent = [&](const std::string& word) {
    const double value = parse_number(word, source);
    if (value < 0 || value > 100) throw Error(fmt::format("{}: {} % is outside 0..100", source, word));
    return value;
  };
  using Kind = InputEvent::Kind;
  if (words.size() == 2 && words[0] == "wait") {
    const double ms = parse_number(words[1], source);
    if (ms < 0) throw Error(fmt::format("{}: @wait {} is negative", source, words[1]));
    turns.push_back({{}, ms / 1000.0});
  } else if (words.size() == 2 && words[0] == "click") {
    const double at = percent(words[1]);
    turns.push_back({{{InputEvent::pointer(Kind::press, 0, 0), at}, {InputEvent::pointer(Kind::release, 0, 0), at}}});
  } else if (words.size() == 3 && words[0] == "drag") {
    const double from = percent(words[1]), to = percent(words[2]);
    turns.push_back({{{InputEvent::pointer(Kind::press, 0, 0), from}}});
    for (int step = 1; step <= 10; ++step)
      turns.push_back({{{InputEvent::pointer(Kind::drag, 0, 0), from + (to - from) * step / 10.0}}});
    turns.push_back({{{InputEvent::pointer(Kind::release, 0, 0), to}}});
  } else {
    throw Error(fmt::format("{}: unknown directive '@{};' (@wait MS; @click P; @drag P Q;)", source, directive));
  }
}
}  // namespace

ScriptedFrontEnd::ScriptedFrontEnd(const std::vector<int>& keys, double turn_s) : turn_s_(turn_s) {
  for (int key : keys) turns_.push_back({{{InputEvent::of_key(key)}}});
}

std::vector<ScriptTurn> ScriptedFrontEnd::parse(const std::string& text, const std::string& source) {
  std::vector<ScriptTurn> turns;
  ScriptTurn burst;
  bool in_burst = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    int key = static_cast<unsigned char>(c);
    if (c == '{' && !in_burst) {
      in_burst = true;
      burst = {};
      continue;
    }
    if (c == '}' && in_burst) {
      turns.push_back(burst);
      in_burst = false;
      continue;
    }
    if (c == '@' && !in_burst) {
      const size_t end = text.find(';', i);
      if (end == std::string::npos) throw Error(fmt::format("{}: '@' without its closing ';'", source));
      parse_directive(text.substr(i + 1, end - i - 1), source, turns);
      i = end;
      continue;
    }
    if (c == '\\') {
      if (i + 1 == text.size()) throw Error(fmt::format("{}: a lone '\\' at the end", source));
      key = escaped(text[++i]);
    }
    if (in_burst)
      burst.events.push_back({InputEvent::of_key(key)});
    else
      turns.push_back({{{InputEvent::of_key(key)}}});
  }
  if (in_burst) throw Error(fmt::format("{}: a burst '{{' without its closing '}}'", source));
  return turns;
}

void ScriptedFrontEnd::show(const ShownFrame& frame) {
  shown_texts_.push_back(frame.texts);
  shown_times_.push_back(frame.time_s);
  shown_wall_s_.push_back(now_s());
  shown_playing_.push_back(frame.playing);
  timeline_ = frame.timeline;
  last_image_ = frame.image;
}

std::vector<InputEvent> ScriptedFrontEnd::events(int wait_ms) {
  if (turn_s_ > 0) simulated_now_s_ += turn_s_;
  for (;;) {
    if (wait_until_s_ >= 0) {  // inside a wait: no input until its end; a turn lasts at most `wait_ms`
      const double left_s = wait_until_s_ - now_s();
      if (left_s > 1e-12) {
        if (turn_s_ <= 0)
          std::this_thread::sleep_for(std::chrono::duration<double>(std::min(left_s, std::max(1, wait_ms) / 1e3)));
        return {};
      }
      wait_until_s_ = -1;
    }
    if (next_ >= turns_.size()) return {InputEvent::closing()};
    const ScriptTurn& turn = turns_[next_++];
    if (turn.wait_s > 0) {  // counted from the turn before it
      wait_until_s_ = delivered_s_ + turn.wait_s;
      continue;
    }
    delivered_s_ = now_s();
    std::vector<InputEvent> out;
    for (const ScriptEvent& scripted : turn.events) {
      InputEvent event = scripted.event;
      if (scripted.timeline_pct >= 0) {
        const int span_px = std::max(0, timeline_.width_px - 1);
        event.x_px = timeline_.x_px + static_cast<int>(std::lround(scripted.timeline_pct / 100.0 * span_px));
        event.y_px = timeline_.y_px + timeline_.height_px / 2;
      }
      out.push_back(event);
    }
    return out;
  }
}

ReplayViewer::ReplayViewer(const OffscreenContext& context, const LoggedTrial& trial, int width, int height,
                           std::vector<std::string> captions, StateSource* states)
    : trial_(trial),
      renderer_(std::make_unique<Renderer>(context, width, height - kTimelineHeight)),
      scene_(std::make_unique<TrialScene>(trial, *renderer_, 0.002, states)),
      settings_(scene_->default_settings()),
      captions_(std::move(captions)),
      time_s_(trial.time_s.front()) {}

void ReplayViewer::seek(double time_s) {
  time_s_ = std::clamp(time_s, trial_.time_s.front(), trial_.time_s.back());
  anchor_wall_s_ = std::numeric_limits<double>::quiet_NaN();
}

void ReplayViewer::jump_to_event(bool forward) {
  constexpr double kTolerance_s = 1e-6;
  std::optional<double> target;
  for (const LoggedEvent& event : trial_.events) {
    if (mark_of(event.kind) == Mark::other) continue;
    if (forward && event.time_s > time_s_ + kTolerance_s && (!target || event.time_s < *target)) target = event.time_s;
    if (!forward && event.time_s < time_s_ - kTolerance_s && (!target || event.time_s > *target)) target = event.time_s;
  }
  if (target) seek(*target);
}

void ReplayViewer::edit_comment(int key) {
  if (key == '\r' || key == '\n' || key == 27)
    editing_comment_ = false;
  else if ((key == 8 || key == 127) && !comment_.empty())
    comment_.pop_back();
  else if (key >= 32 && key < 127 && comment_.size() < 200)
    comment_ += static_cast<char>(key);
}

bool ReplayViewer::handle_view_key(int key) {
  switch (key) {
    case 'v':
      layout_ = static_cast<ViewKind>((static_cast<int>(layout_) + 1) % 4);
      return true;
    case 'o':
      overlays_on_ = !overlays_on_;
      return true;
    case 'a':
      settings_.orbit.azimuth_deg -= 10;
      return true;
    case 'd':
      settings_.orbit.azimuth_deg += 10;
      return true;
    case 'w':
      settings_.orbit.elevation_deg = std::min(89.0, settings_.orbit.elevation_deg + 10);
      return true;
    case 's':
      settings_.orbit.elevation_deg = std::max(-89.0, settings_.orbit.elevation_deg - 10);
      return true;
    case 'z':
      settings_.orbit.distance_m = std::max(0.03, settings_.orbit.distance_m / 1.2);
      return true;
    case 'x':
      settings_.orbit.distance_m = std::min(2.0, settings_.orbit.distance_m * 1.2);
      return true;
    default:
      return false;
  }
}

int ReplayViewer::handle_key(int key, int scale) {
  if (editing_comment_) {
    edit_comment(key);
    return 0;
  }
  if (handle_view_key(key)) return 0;
  const double frame_s = trial_.dt_s > 0 ? trial_.dt_s : 1.0 / 60.0;
  const double start = trial_.time_s.front(), end = trial_.time_s.back();
  switch (key) {
    case ' ':
      playing_ = !playing_;
      if (playing_ && time_s_ >= end) time_s_ = start;
      anchor_wall_s_ = std::numeric_limits<double>::quiet_NaN();
      break;
    case '.':
    case ',':
      playing_ = false;
      seek(time_s_ + (key == '.' ? frame_s : -frame_s));
      break;
    case ']':
    case kKeyRight:
      seek(time_s_ + 1.0);
      break;
    case '[':
    case kKeyLeft:
      seek(time_s_ - 1.0);
      break;
    case '>':
    case kKeyEnd:
      seek(end);
      break;
    case '<':
    case kKeyHome:
      seek(start);
      break;
    case 'n':
    case 'p':
      jump_to_event(key == 'n');
      break;
    case '+':
    case '-':
      speed_ = key == '+' ? std::min(8.0, speed_ * 2) : std::max(0.125, speed_ / 2);
      anchor_wall_s_ = std::numeric_limits<double>::quiet_NaN();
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

void ReplayViewer::handle_pointer(const InputEvent& event) {
  using Kind = InputEvent::Kind;
  const TimelineArea& area = timeline_;
  const bool on_timeline = area.width_px > 1 && event.x_px >= area.x_px && event.x_px < area.x_px + area.width_px &&
                           event.y_px >= area.y_px && event.y_px < area.y_px + area.height_px;
  if (event.kind == Kind::press) scrubbing_ = on_timeline;
  if (event.kind == Kind::release && !scrubbing_) return;
  if (!scrubbing_ || event.kind == Kind::key || event.kind == Kind::close) return;
  const double share = std::clamp(static_cast<double>(event.x_px - area.x_px) / (area.width_px - 1), 0.0, 1.0);
  seek(trial_.time_s.front() + share * (trial_.time_s.back() - trial_.time_s.front()));
  if (event.kind == Kind::release) scrubbing_ = false;
}

void ReplayViewer::advance_to(double wall_s) {
  if (playing_ && std::isfinite(last_wall_s_)) played_wall_s_ += wall_s - last_wall_s_;
  last_wall_s_ = wall_s;
  if (!playing_) {
    anchor_wall_s_ = std::numeric_limits<double>::quiet_NaN();
    shown_wall_s_.clear();
    return;
  }
  if (!std::isfinite(anchor_wall_s_)) {
    anchor_wall_s_ = wall_s;
    anchor_time_s_ = time_s_;
  }
  const double before = time_s_;
  time_s_ = anchor_time_s_ + (wall_s - anchor_wall_s_) * speed_;
  if (time_s_ >= trial_.time_s.back()) {
    time_s_ = trial_.time_s.back();
    playing_ = false;
  }
  played_trial_s_ += time_s_ - before;
}

std::string ReplayViewer::play_caption() const {
  std::string state = fmt::format("{} x{:g}", playing_ ? "playing" : "paused", speed_);
  // Frames shown in the last second against the frames the log has for that much trial time.
  if (playing_ && shown_wall_s_.size() >= 3 && trial_.dt_s > 0) {
    const double span_s = shown_wall_s_.back() - shown_wall_s_.front();
    const double shown_per_s = span_s > 0.5 ? (shown_wall_s_.size() - 1) / span_s : 0.0;
    const double needed_per_s = speed_ / trial_.dt_s;
    if (shown_per_s > 0 && shown_per_s < 0.9 * needed_per_s)
      state += fmt::format(" (dropping: {:.0f} of {:.0f} frames/s shown)", shown_per_s, needed_per_s);
  }
  return fmt::format("{}  [{}]", state, view_kind_name(layout_));
}

ShownFrame ReplayViewer::compose(double wall_s) {
  if (playing_) {
    ++played_frames_;
    shown_wall_s_.push_back(wall_s);
    while (shown_wall_s_.size() > 2 && shown_wall_s_.back() - shown_wall_s_.front() > 1.0)
      shown_wall_s_.erase(shown_wall_s_.begin());
  }
  const size_t frame = trial_.frame_at(time_s_);
  const std::vector<ViewPane> panes = draw_view(*renderer_, scene_->frame_scene(frame), layout_, settings_);
  Image view = renderer_->read_pixels();
  OverlayFrame overlay = scene_->overlay_frame(frame);
  overlay.time_s = time_s_ - trial_.time_s.front();
  overlay.captions = captions_;
  overlay.captions.push_back(play_caption());
  overlay.captions.push_back(
      trial_.outcome.empty()
          ? std::string("outcome: not in the log")
          : fmt::format("outcome: {}{}", trial_.outcome,
                        trial_.outcome_time_s
                            ? fmt::format(" at {:.1f} s", *trial_.outcome_time_s - trial_.time_s.front())
                            : std::string()));
  if (!status_.empty()) overlay.captions.push_back(status_);
  if (editing_comment_ || !comment_.empty())
    overlay.captions.push_back(fmt::format("comment: {}{}", comment_, editing_comment_ ? "_" : ""));
  OverlayToggles toggles;
  if (!overlays_on_) toggles = parse_overlay_toggles("timer,captions");
  ShownFrame shown;
  for (const DrawnText& text : draw_overlays(view, panes, overlay, toggles)) shown.texts.push_back(text.text);
  // Stack the view over the timeline.
  shown.image.width = view.width;
  shown.image.height = view.height + kTimelineHeight;
  shown.image.rgba = std::move(view.rgba);
  shown.image.rgba.resize(static_cast<size_t>(shown.image.width) * shown.image.height * 4, 0);
  draw_timeline(shown, view.height);
  shown.time_s = time_s_;
  shown.playing = playing_;
  return shown;
}

void ReplayViewer::draw_timeline(ShownFrame& shown, int view_height) {
  const int width = shown.image.width;
  timeline_ = {0, view_height, width, kTimelineHeight};
  shown.timeline = timeline_;
  cv::Mat canvas(shown.image.height, width, CV_8UC4, shown.image.rgba.data());
  canvas(cv::Rect(0, view_height, width, kTimelineHeight)).setTo(cv::Scalar(30, 30, 30, 255));
  const double start = trial_.time_s.front(), span = std::max(1e-9, trial_.time_s.back() - start);
  auto x_of = [&](double t) { return static_cast<int>(std::lround((t - start) / span * (width - 1))); };
  auto label = [&](const std::string& text, int x, int baseline, const cv::Scalar& colour) {
    cv::putText(canvas, text, cv::Point(x, baseline), cv::FONT_HERSHEY_SIMPLEX, 0.33, colour, 1, cv::LINE_AA);
    shown.texts.push_back(text);
  };
  const int bar = view_height, axis = bar + kBarHeight, legend = axis + kAxisHeight;
  cv::rectangle(canvas, cv::Point(0, bar + 5), cv::Point(x_of(time_s_), bar + 8), cv::Scalar(90, 140, 230, 255),
                cv::FILLED);
  bool present[5] = {false, false, false, false, false};
  for (const LoggedEvent& event : trial_.events) {
    const Mark mark = mark_of(event.kind);
    present[static_cast<int>(mark)] = true;
    const int x = x_of(event.time_s);
    if (mark == Mark::other)
      cv::line(canvas, cv::Point(x, bar + 9), cv::Point(x, bar + kBarHeight - 2), mark_colour(mark), 1);
    else
      cv::line(canvas, cv::Point(x, bar + 1), cv::Point(x, bar + kBarHeight - 2), mark_colour(mark), 2);
  }
  // The time axis: 1-2-5 ticks, labelled in s from the trial's start.
  const cv::Scalar grey(190, 190, 190, 255);
  const double step = nice_step(span, std::max(1, width / 55));
  for (int k = 0; k * step <= span + 1e-9; ++k) {
    const int x = x_of(start + k * step);
    cv::line(canvas, cv::Point(x, axis), cv::Point(x, axis + 3), grey, 1);
    const std::string text = fmt::format("{:g} s", k * step);
    if (x + 6 * static_cast<int>(text.size()) < width) label(text, std::max(0, x - 3), axis + 12, grey);
  }
  // The legend of the marks this trial has.
  int x = 4;
  for (int mark = 0; mark < 5; ++mark) {
    if (!present[mark]) continue;
    const cv::Scalar colour = mark_colour(static_cast<Mark>(mark));
    cv::rectangle(canvas, cv::Point(x, legend + 4), cv::Point(x + 7, legend + 11), colour, cv::FILLED);
    label(kMarkNames[mark], x + 10, legend + 12, colour);
    x += 18 + 6 * static_cast<int>(std::string(kMarkNames[mark]).size());
  }
  const int playhead = x_of(time_s_);
  cv::line(canvas, cv::Point(playhead, bar), cv::Point(playhead, axis - 1), cv::Scalar(255, 255, 255, 255), 1);
}

namespace {
struct Applied {
  bool quit = false;
  int score = 0;
};

// Applies the queued events in order, up to and including the first that quits or rates.
Applied apply_queued(ReplayViewer& viewer, std::deque<InputEvent>& queue, int scale) {
  while (!queue.empty()) {
    const InputEvent event = queue.front();
    queue.pop_front();
    if (event.kind == InputEvent::Kind::close) return {true, 0};
    if (event.kind != InputEvent::Kind::key) {
      viewer.handle_pointer(event);
      continue;
    }
    if (!viewer.editing_comment() && (event.key == 'q' || event.key == 27)) return {true, 0};
    if (const int score = viewer.handle_key(event.key, scale); score > 0) return {false, score};
  }
  return {};
}

// One turn of a viewer loop: the playhead to the wall clock, the frame shown (paused and with nothing new, the
// shown frame stays), then every event since the last turn queued. A playing turn takes at least `frame_ms`;
// paused, it waits up to 30 ms for input. Returns whether any event came.
bool viewer_turn(ReplayViewer& viewer, FrontEnd& front_end, std::deque<InputEvent>& queue, int frame_ms, bool redraw) {
  const double begin_s = front_end.now_s();
  viewer.advance_to(begin_s);
  int wait_ms = 30;
  if (viewer.playing() || redraw) front_end.show(viewer.compose(begin_s));
  if (viewer.playing())
    wait_ms = std::max(1, frame_ms - static_cast<int>(std::lround((front_end.now_s() - begin_s) * 1000)));
  const std::vector<InputEvent> events = front_end.events(wait_ms);
  viewer.advance_to(front_end.now_s());  // the events act at the time they came
  queue.insert(queue.end(), events.begin(), events.end());
  return !events.empty();
}
}  // namespace

ViewRunResult run_viewer(ReplayViewer& viewer, FrontEnd& front_end, const std::optional<ViewRating>& rating,
                         int frame_ms) {
  ViewRunResult result;
  const int scale = rating ? rating->scale : 0;  // no rating target: number keys do nothing
  std::deque<InputEvent> queue;
  bool redraw = true, quit = false;
  while (!quit) {
    redraw = viewer_turn(viewer, front_end, queue, frame_ms, redraw);
    while (!queue.empty() && !quit) {
      const Applied applied = apply_queued(viewer, queue, scale);
      quit = applied.quit;
      if (applied.score > 0) {
        append_rating(rating->ratings_csv,
                      {rating->rater_id, rating->trial_id, applied.score, scale, "", viewer.comment()});
        viewer.clear_comment();
        ++result.ratings_given;
        result.last_score = applied.score;
        viewer.set_status(
            fmt::format("rated {} of {} -> {}", applied.score, scale, rating->ratings_csv.filename().string()));
      }
    }
  }
  result.frame = viewer.frame();
  result.time_s = viewer.time_s();
  result.layout = viewer.layout();
  result.played_trial_s = viewer.played_trial_s();
  result.played_wall_s = viewer.played_wall_s();
  result.played_frames = viewer.played_frames();
  return result;
}

RatingRunResult run_rating_session(RatingSession& session, FrontEnd& front_end, const OffscreenContext& context,
                                   int width, int height, int frame_ms, const StateSourceFactory& states) {
  RatingRunResult result;
  const int scale = session.options().scale;
  std::deque<InputEvent> queue;  // events after a rating in the same turn belong to the next trial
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
    bool redraw = true;
    int score = 0;
    while (score == 0) {
      if (queue.empty()) redraw = viewer_turn(viewer, front_end, queue, frame_ms, redraw);
      const Applied applied = apply_queued(viewer, queue, scale);
      if (applied.quit) return result;
      score = applied.score;
    }
    session.rate(score, viewer.comment());
    ++result.rated_now;
  }
  result.completed = true;
  return result;
}
}  // namespace eti::render
