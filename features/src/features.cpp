#include "eti/features/features.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "eti/common/error.hpp"
#include "eti/schema/log_enums.hpp"

namespace eti::features {
namespace {
constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// Reasons go into a ';'-separated list, so they must not contain ';' or line breaks.
std::string clean_reason(std::string reason) {
  for (char& c : reason)
    if (c == ';' || c == '\n' || c == '\r') c = ',';
  return reason;
}

using schema::EventKind;

bool has_event(const TrialStreams& trial, EventKind kind) {
  return std::any_of(trial.events.begin(), trial.events.end(),
                     [kind](const TimedEvent& e) { return e.kind == code(kind); });
}

// A per-frame 0/1 state from its probe, or from its start/stop events when the probe is absent but such events
// were logged. nullopt (with a reason) when neither exists.
std::optional<std::vector<std::uint8_t>> state_mask(const TrialStreams& trial, const Stream<std::uint8_t>& probe,
                                                    EventKind start_kind, EventKind stop_kind, std::string& reason) {
  if (probe.available()) return probe.values;
  if (has_event(trial, start_kind) || has_event(trial, stop_kind))
    return mask_from_events(trial.events, code(start_kind), code(stop_kind), trial.time_s);
  reason = fmt::format("{} and no {}/{} events (kinds {}/{})", probe.missing_reason, schema::name(start_kind),
                       schema::name(stop_kind), schema::code(start_kind), schema::code(stop_kind));
  return std::nullopt;
}

struct MaxMean {
  double max = 0.0;
  double mean = 0.0;
};
// Max and mean of scale * value over the frames where window is 1 (frames are uniform in time, so the frame mean
// is the time average). `width` 3 takes the Euclidean norm of each row.
MaxMean max_mean(const std::vector<double>& values, std::size_t width, const std::vector<std::uint8_t>& window,
                 double scale) {
  MaxMean result{-INFINITY, 0.0};
  std::size_t count = 0;
  for (std::size_t i = 0; i < window.size(); ++i) {
    if (!window[i]) continue;
    double v = values[i * width];
    if (width == 3)
      v = std::sqrt(v * v + values[i * 3 + 1] * values[i * 3 + 1] + values[i * 3 + 2] * values[i * 3 + 2]);
    v *= scale;
    result.max = std::max(result.max, v);
    result.mean += v;
    ++count;
  }
  result.mean /= static_cast<double>(count);
  return result;
}

void window_feature(FeatureRow& row, Feature max_feature, Feature mean_feature, const Stream<double>& stream,
                    std::size_t width, const std::vector<std::uint8_t>* window, const std::string& window_reason,
                    double scale) {
  std::string reason;
  if (!stream.available())
    reason = stream.missing_reason;
  else if (window == nullptr)
    reason = window_reason;
  if (!reason.empty()) {
    row.set_na(max_feature, reason);
    row.set_na(mean_feature, reason);
    return;
  }
  const MaxMean stats = max_mean(stream.values, width, *window, scale);
  row.set(max_feature, stats.max);
  row.set(mean_feature, stats.mean);
}

void angle_features(FeatureRow& row, AngleAnalysis& analysis, Feature peaks_feature, Feature rocking_feature,
                    const Stream<double>& angle_rad, const std::optional<FrameRun>& span,
                    const std::string& span_reason, const FeatureParameters& params) {
  std::string reason = !angle_rad.available() ? angle_rad.missing_reason : !span ? span_reason : "";
  if (!reason.empty()) {
    row.set_na(peaks_feature, reason);
    row.set_na(rocking_feature, reason);
    return;
  }
  for (std::size_t i = span->first; i <= span->last; ++i)
    analysis.angle_deg.push_back(angle_rad.values[i] * kDegPerRad);
  analysis.peaks = find_prominent_peaks(analysis.angle_deg, params.peak_prominence_deg);
  row.set(peaks_feature, static_cast<double>(analysis.peaks.size()));
  const std::size_t needed = minimum_denoise_length(params.wavelet);
  if (analysis.angle_deg.size() < needed) {
    row.set_na(rocking_feature, fmt::format("laryngoscopy span has {} frames, rocking needs at least {}",
                                            analysis.angle_deg.size(), needed));
    return;
  }
  analysis.denoised_deg = wavelet_denoise(analysis.angle_deg, params.wavelet).denoised;
  row.set(rocking_feature, max_abs_residual(analysis.angle_deg, analysis.denoised_deg));
}

// Contact losses (1 -> 0 of the epiglottis contact, after merging losses shorter than the debounce) that last at
// least the debounce while the blade is in the mouth for the whole debounce.
std::vector<std::size_t> slip_frames(const std::vector<std::uint8_t>& contact,
                                     const std::vector<std::uint8_t>& in_mouth, const std::vector<double>& t,
                                     double dt_s, double debounce_s) {
  const std::vector<FrameRun> contacts = debounce(runs_of(contact), t, dt_s, 0.0, debounce_s);
  std::vector<std::size_t> slips;
  const std::size_t n = t.size();
  for (std::size_t r = 0; r < contacts.size(); ++r) {
    const std::size_t loss = contacts[r].last + 1;
    if (loss >= n) continue;
    const double loss_duration = r + 1 < contacts.size() ? gap_duration_s(contacts[r], contacts[r + 1], t, dt_s)
                                                         : t[n - 1] - t[contacts[r].last];
    if (loss_duration < debounce_s - kDurationTolerance_s) continue;
    bool blade_stays_in = true;
    for (std::size_t i = loss; i < n && t[i] - t[loss] < debounce_s - kDurationTolerance_s; ++i)
      blade_stays_in = blade_stays_in && in_mouth[i] != 0;
    if (blade_stays_in) slips.push_back(loss);
  }
  return slips;
}

std::optional<double> first_event_time(const TrialStreams& trial, EventKind kind) {
  for (const TimedEvent& e : trial.events)
    if (e.kind == code(kind)) return e.time_s;
  return std::nullopt;
}
}  // namespace

std::optional<Feature> feature_by_name(std::string_view name) {
  for (std::size_t i = 0; i < kFeatureCount; ++i)
    if (kFeatureColumns[i].name == name) return static_cast<Feature>(i);
  return std::nullopt;
}

void FeatureRow::set(Feature f, double value) {
  if (!std::isfinite(value)) {
    set_na(f, "value is not finite");
    return;
  }
  values[static_cast<std::size_t>(f)] = value;
  na_reasons[static_cast<std::size_t>(f)].clear();
}

void FeatureRow::set_na(Feature f, std::string reason) {
  values[static_cast<std::size_t>(f)].reset();
  na_reasons[static_cast<std::size_t>(f)] = reason.empty() ? "NA" : clean_reason(std::move(reason));
}

std::string FeatureRow::na_reasons_text() const {
  if (!log_error.empty()) return log_error;
  std::string text;
  for (std::size_t i = 0; i < kFeatureCount; ++i) {
    if (values[i]) continue;
    if (!text.empty()) text += "; ";
    text += fmt::format("{}: {}", kFeatureColumns[i].name, na_reasons[i]);
  }
  return text;
}

FeatureRow unreadable_row(const std::filesystem::path& source, std::string error) {
  FeatureRow row;
  row.source = source.string();
  row.trial_id = source.stem().string();
  row.subject_id = row.session_id = row.condition = "NA";
  for (char& c : error)
    if (c == '\n' || c == '\r') c = ' ';
  row.log_error = error.empty() ? "unreadable log" : error;
  for (std::size_t i = 0; i < kFeatureCount; ++i) row.na_reasons[i] = "log unreadable";
  return row;
}

namespace {
using FrameMask = std::vector<std::uint8_t>;

// Where a probe (blade or ETT in the mouth) is: its state mask, the debounced attempts' frames, and why either is
// missing.
struct AttemptWindow {
  std::optional<FrameMask> mask;
  std::string mask_reason;
  std::optional<FrameMask> window;
  std::string window_reason;
  const FrameMask* window_or_null() const { return window ? &*window : nullptr; }
};

// Laryngoscope attempts and the laryngoscopy window.
AttemptWindow laryngoscopy_window(const TrialStreams& trial, const FeatureParameters& params, TrialAnalysis& analysis) {
  AttemptWindow blade;
  blade.mask = state_mask(trial, trial.blade_in_mouth, EventKind::blade_insertion, EventKind::blade_withdrawal,
                          blade.mask_reason);
  if (blade.mask) {
    analysis.attempts = debounce(runs_of(*blade.mask), trial.time_s, trial.dt_s, params.attempt_min_duration_s,
                                 params.attempt_min_gap_s);
    analysis.row.set(Feature::attempts, static_cast<double>(analysis.attempts.size()));
    if (analysis.attempts.empty()) {
      blade.window_reason = "blade never in the mouth (no laryngoscope attempt)";
    } else {
      blade.window = mask_of_runs(analysis.attempts, trial.frame_count());
      analysis.span = FrameRun{analysis.attempts.front().first, analysis.attempts.back().last};
    }
  } else {
    analysis.row.set_na(Feature::attempts, blade.mask_reason);
    blade.window_reason = "no laryngoscopy window: " + blade.mask_reason;
  }
  return blade;
}

void laryngoscopy_features(const TrialStreams& trial, const FeatureParameters& params, const AttemptWindow& blade,
                           TrialAnalysis& analysis) {
  FeatureRow& row = analysis.row;
  window_feature(row, Feature::gum_force_max_N, Feature::gum_force_mean_N, trial.gum_force_N, 1, blade.window_or_null(),
                 blade.window_reason, 1.0);
  window_feature(row, Feature::depth_max_cm, Feature::depth_mean_cm, trial.insertion_depth_m, 1, blade.window_or_null(),
                 blade.window_reason, 100.0);
  window_feature(row, Feature::glottic_open_max_pct, Feature::glottic_open_mean_pct, trial.glottic_opening_frac, 1,
                 blade.window_or_null(), blade.window_reason, 100.0);
  angle_features(row, analysis.pitch, Feature::pitch_peaks, Feature::pitch_rocking_deg, trial.blade_pitch_rad,
                 analysis.span, blade.window_reason, params);
  angle_features(row, analysis.yaw, Feature::yaw_peaks, Feature::yaw_rocking_deg, trial.blade_yaw_rad, analysis.span,
                 blade.window_reason, params);
}

// Trial time: first blade insertion to ETT placement, or to the end of the trial.
void trial_time(const TrialStreams& trial, const AttemptWindow& blade, TrialAnalysis& analysis) {
  FeatureRow& row = analysis.row;
  if (!analysis.span) {
    row.set_na(Feature::trial_time_s, blade.window_reason);
    return;
  }
  const std::vector<double>& t = trial.time_s;
  const double start = t[analysis.span->first];
  std::optional<double> end = first_event_time(trial, EventKind::ett_placed);
  if (!end) end = trial.placement_time_s;
  if (!end) end = first_event_time(trial, EventKind::trial_end);
  if (!end) end = trial.end_time_s;
  if (!end) end = t.back();
  if (*end < start)
    row.set_na(Feature::trial_time_s,
               fmt::format("trial ends ({} s) before the first blade insertion ({} s)", *end, start));
  else
    row.set(Feature::trial_time_s, *end - start);
}

// ETT attempts and the ETT tip velocity while the ETT is in the mouth.
void ett_features(const TrialStreams& trial, const FeatureParameters& params, TrialAnalysis& analysis) {
  FeatureRow& row = analysis.row;
  AttemptWindow ett;
  ett.mask =
      state_mask(trial, trial.ett_in_mouth, EventKind::ett_insertion, EventKind::ett_withdrawal, ett.mask_reason);
  if (ett.mask) {
    analysis.ett_attempts = debounce(runs_of(*ett.mask), trial.time_s, trial.dt_s, params.ett_attempt_min_duration_s,
                                     params.ett_attempt_min_gap_s);
    row.set(Feature::ett_attempts, static_cast<double>(analysis.ett_attempts.size()));
    if (analysis.ett_attempts.empty())
      ett.window_reason = "ETT never in the mouth (no ETT attempt)";
    else
      ett.window = mask_of_runs(analysis.ett_attempts, trial.frame_count());
  } else {
    row.set_na(Feature::ett_attempts, ett.mask_reason);
    ett.window_reason = "no ETT window: " + ett.mask_reason;
  }
  window_feature(row, Feature::ett_velocity_max_cm_per_s, Feature::ett_velocity_mean_cm_per_s,
                 trial.ett_tip_velocity_m_per_s, 3, ett.window_or_null(), ett.window_reason, 100.0);
}

// Head angle at the first ETT insertion (else at the end of the last laryngoscope attempt).
void head_angle(const TrialStreams& trial, TrialAnalysis& analysis) {
  FeatureRow& row = analysis.row;
  if (!trial.head_angle_rad.available()) {
    row.set_na(Feature::head_angle_deg, trial.head_angle_rad.missing_reason);
  } else if (!analysis.ett_attempts.empty()) {
    row.set(Feature::head_angle_deg, trial.head_angle_rad.values[analysis.ett_attempts.front().first] * kDegPerRad);
  } else if (!analysis.attempts.empty()) {
    row.set(Feature::head_angle_deg, trial.head_angle_rad.values[analysis.attempts.back().last] * kDegPerRad);
  } else {
    row.set_na(Feature::head_angle_deg, "neither an ETT nor a laryngoscope attempt");
  }
}

void blade_slips(const TrialStreams& trial, const FeatureParameters& params, const AttemptWindow& blade,
                 TrialAnalysis& analysis) {
  FeatureRow& row = analysis.row;
  std::string contact_reason;
  const auto contact_mask = state_mask(trial, trial.blade_on_epiglottis, EventKind::epiglottis_contact_start,
                                       EventKind::epiglottis_contact_end, contact_reason);
  if (!contact_mask) {
    row.set_na(Feature::blade_slips, contact_reason);
  } else if (!blade.mask) {
    row.set_na(Feature::blade_slips, blade.mask_reason);
  } else {
    analysis.slip_frames = slip_frames(*contact_mask, *blade.mask, trial.time_s, trial.dt_s, params.slip_debounce_s);
    row.set(Feature::blade_slips, static_cast<double>(analysis.slip_frames.size()));
  }
}
}  // namespace

TrialAnalysis analyze_trial(const TrialStreams& trial, const FeatureParameters& params) {
  TrialAnalysis analysis;
  FeatureRow& row = analysis.row;
  row.trial_id = trial.trial_id;
  row.subject_id = trial.subject_id;
  row.session_id = trial.session_id;
  row.condition = trial.condition;
  row.outcome = trial.outcome;
  const AttemptWindow blade = laryngoscopy_window(trial, params, analysis);
  laryngoscopy_features(trial, params, blade, analysis);
  trial_time(trial, blade, analysis);
  ett_features(trial, params, analysis);
  head_angle(trial, analysis);
  blade_slips(trial, params, blade, analysis);
  return analysis;
}

FeatureRow extract_features(const std::filesystem::path& log, const FeatureParameters& params) {
  try {
    FeatureRow row = analyze_trial(read_trial_streams(log), params).row;
    row.source = log.string();
    return row;
  } catch (const std::exception& e) {
    return unreadable_row(log, e.what());
  }
}
}  // namespace eti::features
