#pragma once
// The analysis of a cohort's feature rows with a model: scores, per-trainee summary, flags, rater agreement.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "eti/cohort/compare.hpp"
#include "eti/features/features.hpp"
#include "eti/scoring/model.hpp"
#include "eti/scoring/score.hpp"

namespace eti::cohort {

struct TraineeSummary {
  std::string subject_id;
  int trials = 0, scored = 0, successes = 0;  // success: outcome "trachea"
  double success_rate = 0;
  std::optional<double> mean_score, first_score, last_score;
  std::optional<double> score_slope_per_trial;  // least-squares slope of the predicted score over trial number
  std::vector<std::pair<std::string, double>> top_costs;  // terms with the largest mean positive contribution
  std::vector<int> rows;                                  // indices into the cohort rows, in trial order
};

struct Flag {
  std::size_t row = 0;
  // kind: esophageal_placement, tube_not_placed, trial_aborted, outcome_unknown (the tube is not known to be in the
  // trachea), excessive_gum_force, extrapolated, unreadable_log, not_scored
  std::string trial_id, subject_id, kind, detail;
};

struct AgreementRow {
  std::string statistic;  // weighted_kappa_quadratic, icc_2_1, krippendorff_alpha_interval, exact_agreement
  std::string raters;     // "R1|R2" or "automated|R1"
  int items = 0;
  std::optional<double> value;
  std::string note;  // why value is absent
};

struct CohortAnalysis {
  std::vector<scoring::TrialScore> scores;  // one per row, same order
  std::vector<TraineeSummary> trainees;     // sorted by subject_id
  std::vector<Flag> flags;
  std::vector<AgreementRow> agreement;
  std::vector<std::string> raters;
  std::size_t rated_trials = 0;                               // trials the ratings name, in this cohort or not
  std::map<std::string, std::map<std::string, int>> ratings;  // trial_id -> rater_id -> score, as given
  std::optional<std::vector<FeatureComparison>> comparison;
  std::vector<std::string> warnings;  // cohort_warnings(): one line each
};

/// Ratings from any number of ratings CSVs: trial_id -> rater_id -> score. A rater rating a trial twice, bad
/// scores or a scale other than the model's are one-line eti::Error naming the file and row.
std::map<std::string, std::map<std::string, int>> read_ratings(const std::vector<std::string>& files, int scale);

CohortAnalysis analyse_cohort(const std::vector<features::FeatureRow>& rows, const scoring::ScoringModel& model,
                              const std::map<std::string, std::map<std::string, int>>& ratings,
                              double gum_force_limit_N, const std::optional<CompareOptions>& compare);

std::string trainees_csv(const CohortAnalysis& analysis);
std::string flags_csv(const CohortAnalysis& analysis);
std::string agreement_csv(const CohortAnalysis& analysis);
}  // namespace eti::cohort
