#include "eti/features/plot.hpp"

#include <cairo.h>
#include <fmt/format.h>
#include <fontconfig/fontconfig.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <optional>

#include "eti/common/error.hpp"
#include "eti/schema/log_enums.hpp"
#include "plot_canvas.hpp"

namespace eti::features {
namespace fs = std::filesystem;
namespace {
constexpr plot::Color kRaw{0.12, 0.47, 0.71}, kDenoised{1.0, 0.50, 0.05}, kPeak{0.84, 0.15, 0.16},
    kForce{0.58, 0.40, 0.74}, kAttempt{0.17, 0.63, 0.17}, kEvent{0.35, 0.35, 0.35}, kContact{0.85, 0.45, 0.1};

const char* event_label(std::int32_t logged_code) {
  const std::optional<schema::EventKind> kind = schema::event_kind_from_code(logged_code);
  if (!kind) return nullptr;
  switch (*kind) {
    case schema::EventKind::blade_insertion:
      return "blade in";
    case schema::EventKind::blade_withdrawal:
      return "blade out";
    case schema::EventKind::ett_insertion:
      return "ETT in";
    case schema::EventKind::ett_withdrawal:
      return "ETT out";
    case schema::EventKind::head_adjust:
      return "head";
    case schema::EventKind::ett_placed:
      return "ETT placed";
    default:
      return nullptr;  // trial start/end and the rest would only clutter the plot; epiglottis contact is a band
  }
}

std::string value_text(const std::optional<double>& v, const char* unit) {
  return v ? fmt::format("{:.2f}{}", *v, unit) : std::string("NA");
}

void angle_panel(const plot::Canvas& canvas, double y, const TrialStreams& trial, const TrialAnalysis& analysis,
                 const AngleAnalysis& angle, const char* name, const std::optional<double>& peaks,
                 const std::optional<double>& rocking, const std::string& reason, double prominence_deg) {
  const double left = 80, width = 1100 - 80 - 30, height = 250;
  if (angle.angle_deg.empty()) {
    plot::Panel panel(canvas, left, y, width, height, {0, 1}, {0, 1});
    panel.axes("time (s)", fmt::format("{} (deg)", name), fmt::format("{}: NA ({})", name, reason));
    return;
  }
  std::vector<double> t(angle.angle_deg.size());
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = trial.time_s[analysis.span->first + i];
  double lo = *std::min_element(angle.angle_deg.begin(), angle.angle_deg.end());
  double hi = *std::max_element(angle.angle_deg.begin(), angle.angle_deg.end());
  hi += 0.12 * (hi - lo + 1.0);  // room for the peak markers
  plot::Panel panel(canvas, left, y, width, height, {t.front(), t.back()}, plot::padded_range(lo, hi));
  panel.axes("time (s)", fmt::format("{} (deg)", name),
             fmt::format("{}: {} peaks (prominence >= {:g} deg), rocking {}", name,
                         peaks ? fmt::format("{:.0f}", *peaks) : "NA", prominence_deg, value_text(rocking, " deg")));
  for (const FrameRun& run : analysis.attempts) panel.shade(trial.time_s[run.first], trial.time_s[run.last], kAttempt);
  panel.curve(t, angle.angle_deg, kRaw, 1.0);
  std::vector<plot::LegendEntry> legend = {{"blade angle", kRaw}};
  if (!angle.denoised_deg.empty()) {
    panel.curve(t, angle.denoised_deg, kDenoised, 1.8);
    legend.push_back({"wavelet-denoised (db4)", kDenoised});
  }
  std::vector<double> px, py;
  for (const Peak& peak : angle.peaks) {
    px.push_back(t[peak.index]);
    py.push_back(angle.angle_deg[peak.index]);
  }
  panel.triangle_markers(px, py, kPeak);
  legend.push_back({"peak", kPeak, true});
  legend.push_back({"laryngoscope attempt", kAttempt, false, true});
  panel.legend(legend);
}

void series_panel(const plot::Canvas& canvas, double y, const TrialStreams& trial, const TrialAnalysis& analysis,
                  const Stream<double>& stream, double scale, const std::string& y_label, const std::string& heading,
                  const std::string& legend_label, plot::Color color) {
  const double left = 80, width = 1100 - 80 - 30, height = 250;
  const plot::Range time_range{trial.time_s.front(), std::max(trial.time_s.back(), trial.time_s.front() + 1e-3)};
  if (!stream.available()) {
    plot::Panel panel(canvas, left, y, width, height, time_range, {0, 1});
    panel.axes("time (s)", y_label, fmt::format("{}: NA ({})", heading, stream.missing_reason));
    return;
  }
  std::vector<double> v(stream.values.size());
  std::transform(stream.values.begin(), stream.values.end(), v.begin(), [scale](double x) { return x * scale; });
  const double lo = std::min(0.0, *std::min_element(v.begin(), v.end()));
  const double hi = *std::max_element(v.begin(), v.end());
  plot::Panel panel(canvas, left, y, width, height, time_range, plot::padded_range(lo, hi + 0.25 * (hi - lo)));
  panel.axes("time (s)", y_label, heading);
  for (const FrameRun& run : analysis.attempts) panel.shade(trial.time_s[run.first], trial.time_s[run.last], kAttempt);
  const EventMarks marks = event_marks(trial.events, time_range.lo, time_range.hi, width);
  for (const auto& [start, end] : marks.epiglottis_contact_s) panel.band(start, end, kContact);
  for (const EventMarks::Line& line : marks.lines)
    panel.vertical_line(line.time_s, kEvent, line.row >= 0 ? line.label : std::string(), std::max(0, line.row));
  panel.curve(trial.time_s, v, color, 1.3);
  panel.legend({{legend_label, color},
                {"laryngoscope attempt", kAttempt, false, true},
                {"epiglottis contact", kContact, false, true},
                {"event", kEvent}});
}
}  // namespace

EventMarks event_marks(const std::vector<TimedEvent>& events, double t0_s, double t1_s, double width_px) {
  constexpr double kLabelSpacing_px = 14;
  const double room_s = kLabelSpacing_px * (t1_s - t0_s) / std::max(1.0, width_px);
  EventMarks marks;
  double contact_start = NAN;  // NaN: not in contact
  std::array<double, 3> last_label_s{-INFINITY, -INFINITY, -INFINITY};
  for (const TimedEvent& event : events) {
    const auto kind = schema::event_kind_from_code(event.kind);
    if (kind == schema::EventKind::epiglottis_contact_start && std::isnan(contact_start)) contact_start = event.time_s;
    if (kind == schema::EventKind::epiglottis_contact_end && !std::isnan(contact_start)) {
      marks.epiglottis_contact_s.emplace_back(contact_start, event.time_s);
      contact_start = NAN;
    }
    const char* label = event_label(event.kind);
    if (label == nullptr) continue;
    EventMarks::Line line{event.time_s, label, -1};
    for (int row = 0; row < 3 && line.row < 0; ++row)
      if (event.time_s - last_label_s[static_cast<std::size_t>(row)] >= room_s) line.row = row;
    if (line.row >= 0) last_label_s[static_cast<std::size_t>(line.row)] = event.time_s;
    marks.lines.push_back(std::move(line));
  }
  if (!std::isnan(contact_start)) marks.epiglottis_contact_s.emplace_back(contact_start, t1_s);
  return marks;
}

std::vector<fs::path> write_trial_plots(const fs::path& log, const fs::path& out_dir, const FeatureParameters& params) {
  const TrialStreams trial = read_trial_streams(log);
  const TrialAnalysis analysis = analyze_trial(trial, params);
  const FeatureRow& row = analysis.row;
  std::error_code error;
  fs::create_directories(out_dir, error);
  if (error) throw Error(fmt::format("{}: cannot create directory ({})", out_dir.string(), error.message()));
  const std::string stem = log.stem().string();
  const std::string ids =
      fmt::format("trial {} / subject {} / session {} / {} — outcome {}, features {}", trial.trial_id, trial.subject_id,
                  trial.session_id, trial.condition, trial.outcome, kFeaturesVersion);
  std::vector<fs::path> written;

  {
    plot::Canvas canvas(1100, 700);
    canvas.title("Blade angles — " + ids);
    angle_panel(canvas, 70, trial, analysis, analysis.pitch, "pitch", row[Feature::pitch_peaks],
                row[Feature::pitch_rocking_deg], row.reason(Feature::pitch_peaks), params.peak_prominence_deg);
    angle_panel(canvas, 390, trial, analysis, analysis.yaw, "yaw", row[Feature::yaw_peaks],
                row[Feature::yaw_rocking_deg], row.reason(Feature::yaw_peaks), params.peak_prominence_deg);
    written.push_back(out_dir / (stem + "_angles.png"));
    canvas.save_png(written.back());
  }
  {
    plot::Canvas canvas(1100, 700);
    canvas.title("Depth and gum force — " + ids);
    series_panel(canvas, 70, trial, analysis, trial.insertion_depth_m, 100.0, "depth (cm)",
                 fmt::format("insertion depth: max {}, mean {}", value_text(row[Feature::depth_max_cm], " cm"),
                             value_text(row[Feature::depth_mean_cm], " cm")),
                 "depth", kRaw);
    series_panel(canvas, 390, trial, analysis, trial.gum_force_N, 1.0, "gum force (N)",
                 fmt::format("force on gum: max {}, mean {}", value_text(row[Feature::gum_force_max_N], " N"),
                             value_text(row[Feature::gum_force_mean_N], " N")),
                 "gum force", kForce);
    written.push_back(out_dir / (stem + "_depth_force.png"));
    canvas.save_png(written.back());
  }
  return written;
}
void release_plot_caches() {
  cairo_debug_reset_static_data();
  FcFini();
}
}  // namespace eti::features
