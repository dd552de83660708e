#include "eti/replay/live_view.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "eti/common/error.hpp"
#include "eti/replay/overlays.hpp"
#include "eti/replay/trial_scene.hpp"
#include "eti/schema/log_enums.hpp"

namespace eti::render {
namespace {
// The simulation's State of the newest frame, for the TrialScene (which asks only for the frame it draws).
class LiveStates : public StateSource {
 public:
  void set(const sim::State& state, size_t frame) {
    state_ = &state;
    frame_ = frame;
  }
  const sim::State& state_at(std::size_t frame) override {
    if (state_ == nullptr || frame != frame_)
      throw Error(fmt::format("live view: frame {} asked, the simulation is at frame {}", frame, frame_));
    return *state_;
  }

 private:
  const sim::State* state_ = nullptr;
  size_t frame_ = 0;
};

// The seed's guidance beside the view, in words and its colours (BGRA of the panel's cv::Mat is RGBA here).
struct GuidanceLine {
  std::string text;
  cv::Scalar colour;
};

cv::Scalar panel_colour(const Eigen::Vector3f& linear) {
  auto g = [](float c) { return 255.0 * std::pow(std::clamp(static_cast<double>(c), 0.0, 1.0), 1 / 2.2); };
  return cv::Scalar(g(linear.x()), g(linear.y()), g(linear.z()), 255);
}

std::vector<GuidanceLine> guidance_lines(const OverlayFrame& overlay, const LoggedTrial& trial) {
  const cv::Scalar white(235, 235, 235, 255);
  int blade = 0, tube = 0;
  for (const LoggedEvent& event : trial.events) {
    blade += event.kind == schema::code(schema::EventKind::blade_insertion);
    tube += event.kind == schema::code(schema::EventKind::ett_insertion);
  }
  std::vector<GuidanceLine> lines;
  lines.push_back({fmt::format("trial time {:.1f} s", overlay.time_s), white});
  lines.push_back({fmt::format("attempts: blade {}, tube {}", blade, tube), white});
  lines.push_back({overlay.glottic_opening_frac
                       ? fmt::format("glottic opening {:.0f} %", 100.0 * *overlay.glottic_opening_frac)
                       : std::string("glottic opening: not in view"),
                   white});
  const std::string dot = overlay.sightline_label.empty() ? "nothing named" : overlay.sightline_label;
  lines.push_back({fmt::format("laser dot: {} ({})", overlay.sightline_label == "glottis" ? "green" : "red", dot),
                   panel_colour(laser_dot_rgb(overlay.sightline_label))});
  if (overlay.gum_force_N) {
    const double share = std::clamp(*overlay.gum_force_N / overlay.gum_force_excessive_N, 0.0, 1.0);
    lines.push_back({fmt::format("gum force {:.1f} N ({})", *overlay.gum_force_N,
                                 share < 0.34   ? "green"
                                 : share < 0.67 ? "amber"
                                                : "red"),
                     panel_colour(gum_force_rgb(*overlay.gum_force_N, overlay.gum_force_excessive_N))});
  }
  if (!overlay.outcome_message.empty()) lines.push_back({overlay.outcome_message, white});
  return lines;
}

LoggedTrial empty_trial(std::string scene_text, double dt_s, std::vector<std::string> labels) {
  LoggedTrial trial;
  trial.trial_id = "live";
  trial.scene_text = std::move(scene_text);
  trial.dt_s = dt_s;
  trial.labels = std::move(labels);
  return trial;
}
}  // namespace

void FrameMailbox::publish(const LiveFrame& frame, const sim::State& state, std::int64_t tick, bool scope_active) {
  spare_.frame = frame;  // the copies, outside the lock
  spare_.state = state;
  spare_.tick = tick;
  spare_.scope_active = scope_active;
  const std::lock_guard lock(mutex_);
  std::swap(spare_, slot_);
  if (fresh_)  // the renderer skipped the frame now in spare_: its events go with the newer one
    slot_.frame.events.insert(slot_.frame.events.begin(), spare_.frame.events.begin(), spare_.frame.events.end());
  fresh_ = true;
  ++published_;
}

void FrameMailbox::close() {
  const std::lock_guard lock(mutex_);
  closed_ = true;
}

bool FrameMailbox::take(PublishedFrame& out) {
  const std::lock_guard lock(mutex_);
  if (!fresh_) return false;
  std::swap(out, slot_);
  fresh_ = false;
  ++taken_;
  return true;
}

bool FrameMailbox::closed() const {
  const std::lock_guard lock(mutex_);
  return closed_;
}

std::int64_t FrameMailbox::published() const {
  const std::lock_guard lock(mutex_);
  return published_;
}

std::int64_t FrameMailbox::taken() const {
  const std::lock_guard lock(mutex_);
  return taken_;
}

struct LiveView::Impl {
  Impl(const OffscreenContext& context, std::string scene_text, double dt_s, std::vector<std::string> labels, int width,
       int height, std::vector<std::string> help)
      : trial(empty_trial(std::move(scene_text), dt_s, std::move(labels))),
        renderer(context, width, height),
        scene(trial, renderer, 0.002, &states),
        settings(scene.default_settings()),
        help_lines(std::move(help)) {}
  LoggedTrial trial;  // grows by a frame per push; the TrialScene reads it by reference
  LiveStates states;
  Renderer renderer;
  TrialScene scene;
  ViewSettings settings;
  std::vector<std::string> help_lines;
  std::string final_outcome;
};

LiveView::LiveView(const OffscreenContext& context, std::string scene_text, double dt_s,
                   std::vector<std::string> labels, int width, int height, std::vector<std::string> help_lines)
    : impl_(std::make_unique<Impl>(context, std::move(scene_text), dt_s, std::move(labels), width, height,
                                   std::move(help_lines))) {
  if (!impl_->scene.draws_state())
    throw Error(fmt::format("live view: the scene cannot be drawn ({})", impl_->scene.anatomy_note()));
}

LiveView::~LiveView() = default;

size_t LiveView::frame_count() const { return impl_->trial.frame_count(); }

void LiveView::push(const LiveFrame& frame, const sim::State& state) {
  LoggedTrial& trial = impl_->trial;
  const size_t index = trial.time_s.size();
  trial.time_s.push_back(frame.time_s);
  trial.head_angle_rad.push_back(frame.controls_rad[0]);
  trial.jaw_angle_rad.push_back(frame.controls_rad[1]);
  trial.table_angle_rad.push_back(frame.controls_rad[2]);
  // An instrument not yet seen stays where it was (at the origin before its first pose).
  for (const auto& [name, pose] : {std::pair{"laryngoscope", frame.laryngoscope}, std::pair{"ett", frame.ett}}) {
    std::vector<geometry::Pose>& poses = trial.instruments[name].poses;
    poses.push_back(pose ? *pose : (poses.empty() ? geometry::Pose{} : poses.back()));
  }
  trial.gum_force_N.push_back(frame.gum_force_N);
  trial.glottic_opening_frac.push_back(frame.glottic_opening_frac);
  trial.insertion_depth_m.push_back(frame.insertion_depth_m);
  trial.blade_tip_m.push_back(frame.blade_tip_m);
  trial.sightline_hit_m.push_back(frame.sightline_hit_m);
  trial.sightline_label.push_back(frame.sightline_label);
  for (const LoggedEvent& event : frame.events) trial.events.push_back(event);
  if (trial.outcome.empty() && !frame.outcome.empty()) {
    trial.outcome = frame.outcome;
    trial.outcome_time_s = frame.time_s;
  }
  impl_->states.set(state, index);
}

void LiveView::set_outcome(const std::string& result) {
  LoggedTrial& trial = impl_->trial;
  if (trial.time_s.empty()) return;
  trial.outcome = result;
  trial.outcome_time_s = trial.time_s.back();
}

bool LiveView::is_view_key(int key) {
  return key == 'v' || key == 'o' || key == '[' || key == ']' || key == '-' || key == '=' || key == 'z' || key == 'x';
}

bool LiveView::handle_key(int key) {
  OrbitCamera& orbit = impl_->settings.orbit;
  switch (key) {
    case 'v':
      layout_ = static_cast<ViewKind>((static_cast<int>(layout_) + 1) % 4);
      return true;
    case 'o':
      overlays_on_ = !overlays_on_;
      return true;
    case '[':
      orbit.azimuth_deg -= 10;
      return true;
    case ']':
      orbit.azimuth_deg += 10;
      return true;
    case '-':
      orbit.elevation_deg = std::max(-89.0, orbit.elevation_deg - 10);
      return true;
    case '=':
      orbit.elevation_deg = std::min(89.0, orbit.elevation_deg + 10);
      return true;
    case 'z':
      orbit.distance_m = std::max(0.03, orbit.distance_m / 1.2);
      return true;
    case 'x':
      orbit.distance_m = std::min(2.0, orbit.distance_m * 1.2);
      return true;
    default:
      return false;
  }
}

ShownFrame LiveView::compose(const std::vector<std::string>& status) {
  Impl& impl = *impl_;
  if (impl.trial.time_s.empty()) throw Error("live view: no frame pushed yet");
  const size_t frame = impl.trial.time_s.size() - 1;
  const std::vector<ViewPane> panes = draw_view(impl.renderer, impl.scene.frame_scene(frame), layout_, impl.settings);
  Image view = impl.renderer.read_pixels();
  OverlayFrame overlay = impl.scene.overlay_frame(frame);
  overlay.trajectory_m.clear();  // a post-trial review aid, not live guidance
  overlay.captions = {fmt::format("[{}]", view_kind_name(layout_))};
  OverlayToggles toggles;
  toggles.trajectory = false;
  if (!overlays_on_) toggles = parse_overlay_toggles("timer,outcome,captions");
  ShownFrame shown;
  for (const DrawnText& text : draw_overlays(view, panes, overlay, toggles)) shown.texts.push_back(text.text);
  // The view with the help panel at its right.
  shown.image.width = view.width + kLiveHelpPanelWidth;
  shown.image.height = view.height;
  shown.image.rgba.assign(static_cast<size_t>(shown.image.width) * shown.image.height * 4, 0);
  cv::Mat canvas(shown.image.height, shown.image.width, CV_8UC4, shown.image.rgba.data());
  const cv::Mat rendered(view.height, view.width, CV_8UC4, view.rgba.data());
  rendered.copyTo(canvas(cv::Rect(0, 0, view.width, view.height)));
  canvas(cv::Rect(view.width, 0, kLiveHelpPanelWidth, view.height)).setTo(cv::Scalar(24, 26, 32, 255));
  // The panel: the guidance and the status first, then the key help as far as it fits (every line is kept in
  // shown.texts; a line wider than the panel is drawn smaller).
  int y = 16;
  auto line = [&](const std::string& text, const cv::Scalar& colour) {
    double scale = 0.4;
    int baseline = 0;
    const int room_px = kLiveHelpPanelWidth - 12;
    const int width_px = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline).width;
    if (width_px > room_px) scale *= static_cast<double>(room_px) / width_px;
    if (y < view.height - 4)
      cv::putText(canvas, text, cv::Point(view.width + 6, y), cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
    y += 15;
    shown.texts.push_back(text);
  };
  for (const GuidanceLine& guidance : guidance_lines(overlay, impl.trial)) line(guidance.text, guidance.colour);
  for (const std::string& text : status) line(text, cv::Scalar(255, 220, 90, 255));
  y += 6;
  const int help_room = (view.height - 4 - y) / 15;
  if (help_room < static_cast<int>(impl.help_lines.size())) {
    for (int i = 0; i + 1 < help_room; ++i) line(impl.help_lines[i], cv::Scalar(200, 200, 200, 255));
    line("(all keys: replay/INTERACTIVE.md)", cv::Scalar(200, 200, 200, 255));
  } else {
    for (const std::string& text : impl.help_lines) line(text, cv::Scalar(200, 200, 200, 255));
  }
  shown.time_s = impl.trial.time_s.back();
  shown.playing = true;
  return shown;
}
}  // namespace eti::render
