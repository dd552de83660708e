#pragma once
// The performance features of one trial (seed tables 5.2 / 6.1), version kFeaturesVersion. Every definition is
// written down in data-schema/features-v1.md and data-schema/features-v1.json; the column names and order are the
// features CSV contract shared with scoring/.
#include <array>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "eti/features/intervals.hpp"
#include "eti/features/peaks.hpp"
#include "eti/features/trial_streams.hpp"
#include "eti/features/wavelet_denoise.hpp"

namespace eti::features {

inline constexpr std::string_view kFeaturesVersion = "1.0";

enum class Feature : std::size_t {
  gum_force_max_N,
  gum_force_mean_N,
  depth_max_cm,
  depth_mean_cm,
  pitch_peaks,
  yaw_peaks,
  pitch_rocking_deg,
  yaw_rocking_deg,
  attempts,
  trial_time_s,
  glottic_open_max_pct,
  glottic_open_mean_pct,
  ett_velocity_max_cm_per_s,
  ett_velocity_mean_cm_per_s,
  head_angle_deg,
  ett_attempts,
  blade_slips,
};
inline constexpr std::size_t kFeatureCount = 17;

struct FeatureColumn {
  std::string_view name;
  std::string_view unit;  // display unit ("1" for counts)
};
inline constexpr std::array<FeatureColumn, kFeatureCount> kFeatureColumns = {{
    {"gum_force_max_N", "N"},
    {"gum_force_mean_N", "N"},
    {"depth_max_cm", "cm"},
    {"depth_mean_cm", "cm"},
    {"pitch_peaks", "1"},
    {"yaw_peaks", "1"},
    {"pitch_rocking_deg", "deg"},
    {"yaw_rocking_deg", "deg"},
    {"attempts", "1"},
    {"trial_time_s", "s"},
    {"glottic_open_max_pct", "%"},
    {"glottic_open_mean_pct", "%"},
    {"ett_velocity_max_cm_per_s", "cm/s"},
    {"ett_velocity_mean_cm_per_s", "cm/s"},
    {"head_angle_deg", "deg"},
    {"ett_attempts", "1"},
    {"blade_slips", "1"},
}};
inline constexpr std::array<std::string_view, 6> kIdColumns = {"trial_id",  "subject_id", "session_id",
                                                               "condition", "outcome",    "features_version"};

constexpr std::string_view feature_name(Feature f) { return kFeatureColumns[static_cast<std::size_t>(f)].name; }
/// The feature with this column name, or nullopt.
std::optional<Feature> feature_by_name(std::string_view name);

/// The parameters of the definitions (documented defaults; data-schema/features-v1.json lists the same values).
struct FeatureParameters {
  double peak_prominence_deg = 5.0;
  WaveletDenoising wavelet;                 // GSL daubechies k=8 (= pywt 'db4')
  double attempt_min_duration_s = 0.5;      // shorter blade-in-mouth runs are not attempts
  double attempt_min_gap_s = 1.0;           // shorter out-of-mouth gaps do not end an attempt
  double ett_attempt_min_duration_s = 0.5;  // the same for the ETT
  double ett_attempt_min_gap_s = 1.0;
  double slip_debounce_s = 0.2;  // epiglottis contact must be lost this long (blade still in the mouth) to count
};

/// One output row: ids, outcome, the features (nullopt = NA) and why each NA is NA.
struct FeatureRow {
  std::string source;  // the log path (not part of the CSV)
  std::string trial_id, subject_id, session_id, condition;
  std::string outcome = "none";
  std::string features_version = std::string(kFeaturesVersion);
  std::array<std::optional<double>, kFeatureCount> values{};
  std::array<std::string, kFeatureCount> na_reasons{};  // nonempty exactly where values[i] is NA
  std::string log_error;                                // nonempty when the log could not be read at all

  std::optional<double>& operator[](Feature f) { return values[static_cast<std::size_t>(f)]; }
  const std::optional<double>& operator[](Feature f) const { return values[static_cast<std::size_t>(f)]; }
  const std::string& reason(Feature f) const { return na_reasons[static_cast<std::size_t>(f)]; }
  void set(Feature f, double value);
  void set_na(Feature f, std::string reason);
  /// The CSV's na_reasons text: "feature: reason; feature: reason", or log_error.
  std::string na_reasons_text() const;
  bool operator==(const FeatureRow&) const = default;
};

/// A row for a log that could not be read: every feature NA, the error as the reason.
FeatureRow unreadable_row(const std::filesystem::path& source, std::string error);

/// The intermediate results behind the numbers (for plots and tests).
struct AngleAnalysis {
  std::vector<double> angle_deg;     // over the laryngoscopy span
  std::vector<double> denoised_deg;  // empty when rocking is NA
  std::vector<Peak> peaks;           // indices into angle_deg
};
struct TrialAnalysis {
  FeatureRow row;
  std::vector<FrameRun> attempts;        // debounced laryngoscope attempts
  std::vector<FrameRun> ett_attempts;    // debounced ETT attempts
  std::vector<std::size_t> slip_frames;  // first frame of each counted contact loss
  std::optional<FrameRun> span;          // first to last frame of the laryngoscope attempts
  AngleAnalysis pitch, yaw;
};

TrialAnalysis analyze_trial(const TrialStreams& trial, const FeatureParameters& params = {});

/// Reads one log and computes its row; never throws for a bad log (the row carries log_error instead).
FeatureRow extract_features(const std::filesystem::path& log, const FeatureParameters& params = {});
}  // namespace eti::features
