#pragma once
// Reading the features CSV and ratings CSV (contract: /work/notes/features_csv_contract.md, documented in
// data-schema/ratings-v1.md) into one training table: one row per rated trial.
#include <Eigen/Dense>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "eti/common/csv.hpp"
#include "eti/scoring/outcome.hpp"

namespace eti::scoring {

/// The seventeen feature columns of the features CSV contract, in contract order.
const std::vector<std::string>& contract_feature_names();

/// The features CSV as numbers: one row per trial, NaN where the file says NA.
struct FeatureTable {
  std::string source;
  std::vector<std::string> trial_ids;
  std::vector<std::string> subject_ids;
  std::vector<TrialOutcome> outcomes;  // per trial; all unknown without an outcome column (empty: all unknown)
  std::vector<std::string> feature_names;
  Eigen::MatrixXd values;        // trials x features
  std::string features_version;  // the common value of the features_version column ("" if absent)
};

/// Reads the named feature columns (selected by name; extra columns ignored) and the outcome column when present.
/// Rejects missing or duplicated columns, duplicated or empty trial ids, unparsable numbers, an outcome the
/// trial-log schema does not declare (empty and NA are unknown) and mixed features_version values.
FeatureTable read_feature_table(const CsvTable& csv, const std::vector<std::string>& feature_names);

enum class MissingFeaturePolicy { error, drop_trial, drop_feature };

struct TrainingOptions {
  int scale = 0;                     // number of points of the rating scale (required)
  std::optional<std::string> rater;  // which rater's scores to use when the file has several
  MissingFeaturePolicy missing = MissingFeaturePolicy::error;
  bool allow_single_trial_subjects = false;
  std::vector<std::string> features = contract_feature_names();
};

/// One row per rated trial, with the score recoded to consecutive categories of the observed levels.
struct TrainingData {
  std::vector<std::string> trial_ids;
  std::vector<int> cluster;                // subject index per trial
  std::vector<std::string> subject_names;  // per subject index, in order of first appearance
  std::vector<std::string> feature_names;
  Eigen::MatrixXd x;              // trials x features
  std::vector<int> category;      // 0 .. levels-1
  std::vector<int> level_scores;  // the score of each category (observed levels of the scale)
  int scale = 0;
  std::string features_version;
  std::vector<std::string> warnings;  // documented handlings (dropped levels, dropped NA trials/features)

  int levels() const { return static_cast<int>(level_scores.size()); }
  int subjects() const { return static_cast<int>(subject_names.size()); }
  int trials() const { return static_cast<int>(trial_ids.size()); }
};

/// Joins features and ratings by trial_id and checks everything the issue lists as bad input; every failure
/// is one eti::Error naming the file, rows, columns, trials or subjects.
TrainingData make_training_data(const CsvTable& features_csv, const CsvTable& ratings_csv,
                                const TrainingOptions& options);
TrainingData load_training_data(const std::filesystem::path& features_csv, const std::filesystem::path& ratings_csv,
                                const TrainingOptions& options);
}  // namespace eti::scoring
