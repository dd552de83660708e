#include "eti/scoring/score.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numeric>

#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/common/version.hpp"
#include "eti/schema/features_spec.hpp"
#include "eti/scoring/ordinal.hpp"

namespace eti::scoring {

std::vector<std::string> model_feature_names(const ScoringModel& model) {
  std::vector<std::string> names;
  for (const FeatureRange& f : model.features) names.push_back(f.name);
  return names;
}

std::vector<TrialScore> score_trials(const ScoringModel& model, const FeatureTable& features, bool with_explanation,
                                     double tie_tolerance) {
  // Resolve every factor to a column of the table once.
  auto column_of = [&](const std::string& name) {
    for (std::size_t k = 0; k < features.feature_names.size(); ++k)
      if (features.feature_names[k] == name) return static_cast<Eigen::Index>(k);
    throw Error(fmt::format("{}: missing column '{}' needed by the model", features.source, name));
  };
  std::vector<std::vector<Eigen::Index>> factor_columns;
  for (const ModelTerm& t : model.terms) {
    std::vector<Eigen::Index> cols;
    for (const TermFactor& f : t.term.factors) cols.push_back(column_of(f.feature));
    factor_columns.push_back(cols);
  }
  std::vector<Eigen::Index> range_columns;
  for (const FeatureRange& f : model.features) range_columns.push_back(column_of(f.name));
  Eigen::VectorXd thresholds(static_cast<Eigen::Index>(model.intercepts.size()));
  for (std::size_t j = 0; j < model.intercepts.size(); ++j)
    thresholds[static_cast<Eigen::Index>(j)] = model.intercepts[j].estimate;

  std::vector<TrialScore> scores(features.trial_ids.size());
  for (std::size_t r = 0; r < scores.size(); ++r) {
    TrialScore& s = scores[r];
    const auto row = static_cast<Eigen::Index>(r);
    s.trial_id = features.trial_ids[r];
    s.subject_id = features.subject_ids[r];
    if (features.outcomes.size() == scores.size()) s.outcome = features.outcomes[r];
    bool complete = true;
    for (std::size_t k = 0; k < model.features.size(); ++k) {
      const double v = features.values(row, range_columns[k]);
      const FeatureRange& range = model.features[k];
      if (!std::isfinite(v)) {
        s.warnings.push_back(fmt::format("{} is NA: not scored", range.name));
        complete = false;
      } else if ((range.min && v < *range.min) || (range.max && v > *range.max)) {
        s.warnings.push_back(fmt::format("{}={} outside the training range [{}, {}]", range.name, format_cut(v),
                                         range.min ? format_cut(*range.min) : "?",
                                         range.max ? format_cut(*range.max) : "?"));
      }
    }
    if (!complete) continue;
    s.contributions.resize(model.terms.size());
    double eta = 0;
    for (std::size_t t = 0; t < model.terms.size(); ++t) {
      double value = 1;
      const auto& factors = model.terms[t].term.factors;
      for (std::size_t f = 0; f < factors.size(); ++f)
        value *= factors[f].value(features.values(row, factor_columns[t][f]));
      s.contributions[t] = model.terms[t].coefficient.estimate * value;
      eta += s.contributions[t];
    }
    s.linear_predictor = eta;
    s.probabilities.resize(static_cast<std::size_t>(model.levels()));
    category_probabilities(thresholds, eta, s.probabilities.data());
    s.predicted_score = model.level_scores[static_cast<std::size_t>(
        most_probable(s.probabilities.data(), model.levels(), tie_tolerance))];
    s.scored = true;
    if (with_explanation) s.explanation = explain(model, s, features, r);
  }
  return scores;
}

namespace {
// "a trial time of 40 s"; an interaction's factors joined by " with ".
std::string term_values(const ModelTerm& term, const FeatureTable& features, std::size_t row) {
  std::string text;
  for (const TermFactor& f : term.term.factors) {
    Eigen::Index col = 0;
    for (std::size_t i = 0; i < features.feature_names.size(); ++i)
      if (features.feature_names[i] == f.feature) col = static_cast<Eigen::Index>(i);
    const std::string unit = schema::feature_unit(f.feature);
    text += fmt::format("{}{} of {:.4g}{}", text.empty() ? "" : " with ", schema::feature_label(f.feature),
                        features.values(static_cast<Eigen::Index>(row), col),
                        unit.empty() || unit == "1" ? "" : (unit == "%" ? " %" : " " + unit));
  }
  return text;
}

std::string capitalised(std::string text) {
  if (!text.empty()) text[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(text[0])));
  return text;
}
}  // namespace

// "A trial time of 40 s cost the most: 7.52 on the logit scale, toward a lower score (term trial_time_s). Then
// laryngoscopy attempts of 1 cost 4.05; the best glottic opening of 80 % gained 2.8." A positive contribution moves
// the trial toward a lower score.
std::string explain(const ScoringModel& model, const TrialScore& score, const FeatureTable& features, std::size_t row,
                    std::size_t count) {
  if (!score.scored) return "";
  std::vector<std::size_t> order(score.contributions.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return std::fabs(score.contributions[a]) > std::fabs(score.contributions[b]);
  });
  std::string first, then;
  for (std::size_t k = 0; k < order.size() && k < count; ++k) {
    const std::size_t t = order[k];
    const double c = score.contributions[t];
    if (c == 0) break;
    const std::string values = term_values(model.terms[t], features, row);
    if (k == 0)
      first =
          fmt::format("{} {} the most: {:.3g} on the logit scale, toward a {} score (term {}).", capitalised(values),
                      c > 0 ? "cost" : "gained", std::fabs(c), c > 0 ? "lower" : "higher", model.terms[t].term.name());
    else
      then += fmt::format("{}{} {} {:.3g}", then.empty() ? " Then " : "; ", values, c > 0 ? "cost" : "gained",
                          std::fabs(c));
  }
  const std::string text = first + (then.empty() ? "" : then + ".");
  const std::string caveat = outcome_caveat(score.outcome);
  if (caveat.empty()) return text;
  return text.empty() ? caveat : caveat + " " + text;
}

std::string scores_to_csv(const ScoringModel& model, const std::vector<TrialScore>& scores) {
  std::string out = "trial_id,subject_id,predicted_score,outcome";
  for (int level : model.level_scores) out += fmt::format(",p_score_{}", level);
  out += ",linear_predictor";
  for (const ModelTerm& t : model.terms) {
    out += ',';
    out += csv_field(fmt::format("contribution: {}", t.term.name()));
  }
  out += ",explanation,warnings\n";
  out.reserve(out.size() + scores.size() * (64 + 24 * (model.terms.size() + model.level_scores.size())));
  for (const TrialScore& s : scores) {
    out += csv_field(s.trial_id);
    out += ',';
    out += csv_field(s.subject_id);
    const std::string_view outcome = outcome_text(s.outcome);
    if (s.scored) {
      fmt::format_to(std::back_inserter(out), ",{},{}", s.predicted_score, outcome);
      for (double p : s.probabilities) fmt::format_to(std::back_inserter(out), ",{:.9g}", p);
      fmt::format_to(std::back_inserter(out), ",{:.9g}", s.linear_predictor);
      for (double c : s.contributions) fmt::format_to(std::back_inserter(out), ",{:.9g}", c + 0.0);  // no "-0"
    } else {
      fmt::format_to(std::back_inserter(out), ",NA,{}", outcome);
      for (std::size_t k = 0; k < model.level_scores.size() + 1 + model.terms.size(); ++k) out += ",NA";
    }
    out += ',';
    out += csv_field(s.explanation);
    std::string warnings;
    for (const std::string& w : s.warnings) {
      if (!warnings.empty()) warnings += "; ";
      warnings += w;
    }
    out += ',';
    out += csv_field(warnings);
    out += '\n';
  }
  return out;
}

ScoringModel model_from_pipeline(const PipelineResult& result, const TrainingData& data, const PipelineOptions& options,
                                 const std::string& rater, const std::string& source) {
  const CandidateModel& best = result.models[static_cast<std::size_t>(result.best)];
  ScoringModel model;
  model.scale = data.scale;
  model.level_scores = data.level_scores;
  for (int j = 0; j < best.fit.thresholds.size(); ++j)
    model.intercepts.push_back({best.fit.thresholds[j], best.fit.threshold_se(j), best.fit.threshold_p(j)});
  std::vector<std::string> used;
  for (std::size_t k = 0; k < best.terms.size(); ++k) {
    const Term& term = result.candidates[static_cast<std::size_t>(best.terms[k])];
    const int kk = static_cast<int>(k);
    model.terms.push_back({term, {best.fit.coefficients[kk], best.fit.coefficient_se(kk), best.fit.coefficient_p(kk)}});
    for (const TermFactor& f : term.factors)
      if (std::find(used.begin(), used.end(), f.feature) == used.end()) used.push_back(f.feature);
  }
  for (std::size_t c = 0; c < data.feature_names.size(); ++c)
    if (std::find(used.begin(), used.end(), data.feature_names[c]) != used.end()) {
      const auto col = data.x.col(static_cast<Eigen::Index>(c));
      model.features.push_back({data.feature_names[c], col.minCoeff(), col.maxCoeff()});
    }
  model.training.trials = data.trials();
  model.training.subjects = data.subjects();
  model.training.loocv_accuracy = best.accuracy;
  model.training.source = source;
  model.training.rater = rater;
  model.training.covariance = std::string(covariance_name(options.covariance));
  model.training.reference = best.fit.reference_name();
  model.training.warnings = result.warnings;
  if (!result.empty_reason.empty()) model.training.warnings.push_back("intercept-only model: " + result.empty_reason);
  if (!best.failed_folds.empty())
    model.training.warnings.push_back(fmt::format("{} of {} LOSO folds failed; their trials count as wrong",
                                                  best.failed_folds.size(), data.subjects()));
  model.features_version = data.features_version;
  model.tool_version = std::string(tool_version());
  model.tool_git = std::string(git_hash());
  model.pipeline_options_json = nlohmann::json{
      {"screening_alpha", options.screening_alpha},
      {"entry_alpha", options.entry_alpha},
      {"max_correlation", options.max_correlation},
      {"tree_depth", options.tree.max_depth},
      {"minsplit", options.tree.minsplit},
      {"minbucket", options.tree.minbucket},
      {"cp", options.tree.cp},
      {"covariance", std::string(covariance_name(options.covariance))},
      {"reference", options.reference == Reference::t ? "t" : "normal"},
      {"tie_tolerance", options.tie_tolerance},
      {"max_terms",
       options.max_terms}}.dump();
  return model;
}
}  // namespace eti::scoring
