#pragma once
// Applying a scoring model to trials: predicted score, category probabilities, each term's contribution to the
// linear predictor, and warnings for features outside the training range. The model does not see the outcome; the
// outcome travels beside the score (eti/scoring/outcome.hpp).
#include <string>
#include <vector>

#include "eti/scoring/dataset.hpp"
#include "eti/scoring/model.hpp"
#include "eti/scoring/outcome.hpp"
#include "eti/scoring/pipeline.hpp"

namespace eti::scoring {

struct TrialScore {
  std::string trial_id;
  std::string subject_id;
  TrialOutcome outcome;               // the features' outcome (unknown when they give none); the model ignores it
  bool scored = false;                // false when a feature the model needs is NA
  int predicted_score = 0;            // a value of model.level_scores
  std::vector<double> probabilities;  // per model level
  double linear_predictor = 0;        // sum of contributions (b'x)
  std::vector<double> contributions;  // per model term: coefficient * term value
  std::string explanation;            // the outcome caveat, then the largest contributions in words (when requested)
  std::vector<std::string> warnings;
};

/// The features a model needs (in model order).
std::vector<std::string> model_feature_names(const ScoringModel& model);

std::vector<TrialScore> score_trials(const ScoringModel& model, const FeatureTable& features,
                                     bool with_explanation = true, double tie_tolerance = 1e-7);

/// The scores CSV (data-schema/scores-v1.md): trial_id, subject_id, predicted_score, outcome, p_score_<s> per
/// level, linear_predictor, one "contribution: <term>" column per term, explanation, warnings. Probabilities and
/// contributions are written with 9 significant digits.
std::string scores_to_csv(const ScoringModel& model, const std::vector<TrialScore>& scores);

/// The `count` largest contributions in plain words, the largest first ("A trial time of 30 s cost the most: 17.8 on
/// the logit scale, toward a lower score (term trial_time_s*I(24<=trial_time_s<36)). Then ..."), each feature named by
/// its label in data-schema/features-v1.json; after outcome_caveat(score.outcome) when the tube is not known to be in
/// the trachea.
std::string explain(const ScoringModel& model, const TrialScore& score, const FeatureTable& features, std::size_t row,
                    std::size_t count = 3);

/// Builds the model file content from a pipeline run (the chosen model of S).
ScoringModel model_from_pipeline(const PipelineResult& result, const TrainingData& data, const PipelineOptions& options,
                                 const std::string& rater, const std::string& source);
}  // namespace eti::scoring
