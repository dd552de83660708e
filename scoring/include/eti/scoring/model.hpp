#pragma once
// The scoring-model file (data-schema/scoring-model-v1.md and .json): terms with names and breakpoints,
// coefficients with robust SEs and p-values, scale, convention, training summary and versions.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "eti/scoring/terms.hpp"

namespace eti::scoring {

inline constexpr const char* kModelSchemaName = "eti-scoring-model";
inline constexpr const char* kModelSchemaVersion = "1.0";
inline constexpr const char* kModelConvention =
    "logit P(score <= level_j) = intercept_j + sum_k coefficient_k * term_k(features), j = 1..K-1; a positive "
    "coefficient pushes toward lower scores. R's ordinal::clm writes theta_j - beta'x: intercept_j = theta_j, "
    "coefficient = -beta.";

struct Estimate {
  double estimate = 0;
  std::optional<double> se;  // robust (sandwich) standard error
  std::optional<double> p;   // robust Wald p-value
};

struct ModelTerm {
  Term term;
  Estimate coefficient;
};

struct FeatureRange {
  std::string name;
  std::optional<double> min, max;  // training range (absent when unknown, e.g. a published model)
};

struct TrainingSummary {
  int trials = 0;
  int subjects = 0;
  std::optional<double> loocv_accuracy;  // leave-one-subject-out accuracy of the chosen model
  std::string source;                    // where the model came from
  std::string rater;
  std::string covariance = "CR0";
  std::string reference = "normal";   // distribution of the Wald statistics: "normal" or "t(G-1)"
  std::vector<std::string> warnings;  // cautions a user of the model should know (small sample, empty model)
};

struct ScoringModel {
  int scale = 0;                     // points of the rating scale
  std::vector<int> level_scores;     // the K modelled scores (observed levels), ascending
  std::vector<Estimate> intercepts;  // K-1, increasing
  std::vector<ModelTerm> terms;
  std::vector<FeatureRange> features;  // every feature a term uses
  TrainingSummary training;
  std::string features_version;
  std::string tool_version;
  std::string tool_git;
  std::string pipeline_options_json = "{}";  // the training options, a JSON object

  int levels() const { return static_cast<int>(level_scores.size()); }
  /// Checks internal consistency (levels vs intercepts, increasing intercepts, features of terms listed).
  void validate(const std::string& source) const;
};

/// The model file's JSON text (two-space indent).
std::string model_to_json(const ScoringModel& model);
/// Parses and validates JSON text; every problem is one eti::Error naming `source` and the JSON path.
ScoringModel model_from_json(std::string_view text, const std::string& source);
ScoringModel load_model(const std::filesystem::path& path);
/// Writes atomically (temp file + rename).
void save_model(const std::filesystem::path& path, const ScoringModel& model);
}  // namespace eti::scoring
