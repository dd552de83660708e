#include "eti/scoring/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <numeric>

namespace eti::scoring {
namespace {
std::string p_text(double p) { return p < 0.001 ? "<0.001" : fmt::format("{:.3f}", p); }
std::string num(double v) { return fmt::format("{:.4g}", v); }

std::string model_label(const PipelineResult& result, std::size_t k) {
  const std::size_t terms = result.models[k].terms.size();
  return terms ? fmt::format("model {} ({} term{})", k, terms, terms == 1 ? "" : "s")
               : fmt::format("model {} (intercepts only)", k);
}

// Every failed fold, by model: the subject, its trials (counted as wrong) and the reason.
std::string failed_folds_text(const PipelineResult& result, const TrainingData& data) {
  constexpr std::size_t kListedPerModel = 20;
  std::string md;
  for (std::size_t k = 0; k < result.models.size(); ++k) {
    const auto& failures = result.models[k].failed_folds;
    if (failures.empty()) continue;
    if (md.empty()) md = "\nFailed folds (their trials count as wrong predictions):\n\n";
    for (std::size_t f = 0; f < std::min(failures.size(), kListedPerModel); ++f)
      md += fmt::format("- {}, subject `{}` ({} trials): {}\n", model_label(result, k),
                        data.subject_names[static_cast<std::size_t>(failures[f].subject)], failures[f].trials,
                        failures[f].reason);
    if (failures.size() > kListedPerModel)
      md += fmt::format("- {}: {} more failed folds\n", model_label(result, k), failures.size() - kListedPerModel);
  }
  return md;
}

std::string summary(const PipelineResult& result, const TrainingData& data, const ScoringModel& model,
                    const PipelineOptions& options, const ReportInputs& inputs) {
  std::string md = "# eti fit report\n\n";
  md += fmt::format("- features: `{}`\n- ratings: `{}`\n- model: `{}`\n", inputs.features_path, inputs.ratings_path,
                    inputs.model_path);
  md += fmt::format("- {} trials, {} subjects, {}-point scale, modelled levels: {}\n", data.trials(), data.subjects(),
                    data.scale, fmt::join(data.level_scores, ", "));
  md += fmt::format(
      "- rules: screening p <= {}, |r| > {} drops, tree depth {} minsplit {} minbucket {} cp {}, entry p <= {}, "
      "covariance {} (subjects as clusters) with a {} reference, LOSO-CV ties within {} go to the lowest score\n",
      options.screening_alpha, options.max_correlation, options.tree.max_depth, options.tree.minsplit,
      options.tree.minbucket, options.tree.cp, options.entry_alpha, covariance_name(options.covariance),
      model.training.reference, options.tie_tolerance);
  md += "- convention: " + std::string(kModelConvention) + "\n";
  for (const std::string& w : result.warnings) md += "- **warning**: " + w + "\n";
  if (!result.empty_reason.empty())
    md += fmt::format("- **no model with terms**: {}{}\n", result.empty_reason,
                      inputs.model_written
                          ? "; the intercept-only model was written (--allow-empty)"
                          : "; no model file was written (--allow-empty writes the intercept-only model)");
  return md;
}

std::string screening_section(const PipelineResult& result) {
  std::string md = "\n## 1. Marginal screening (intercepts + one feature, robust Wald test)\n\n";
  md += "| feature | coefficient | robust SE | chi-square | p | significant |\n|---|---|---|---|---|---|\n";
  for (const ScreeningResult& s : result.screening) {
    if (s.fitted)
      md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", s.feature, num(s.coefficient), num(s.se), num(s.chi2),
                        p_text(s.p), s.significant ? "yes" : "no");
    else
      md += fmt::format("| {} | fit failed: {} | | | | no |\n", s.feature, s.error);
  }
  return md;
}

std::string collinearity_section(const PipelineResult& result) {
  std::string md = "\n## 2. Collinearity\n\n";
  if (result.collinear_drops.empty()) md += "No significant feature was dropped.\n";
  for (const CollinearDrop& d : result.collinear_drops)
    md += fmt::format("- dropped `{}`: r = {:.3f} with kept `{}`\n", d.feature, d.correlation, d.kept_feature);
  md +=
      fmt::format("\nKept: {}\n", result.kept.empty() ? "(none)" : fmt::format("`{}`", fmt::join(result.kept, "`, `")));
  return md;
}

std::string tree_section(const PipelineResult& result, const ReportInputs& inputs) {
  std::string md = "\n## 3. Classification tree (Gini, rpart conventions)\n\n";
  if (result.kept.empty()) return md + "No tree: no feature was kept.\n";
  md += "```\n" + result.tree.to_text() + "```\n\n";
  if (!inputs.tree_image.empty()) md += fmt::format("![classification tree]({})\n\n", inputs.tree_image);
  md += fmt::format("Tree features: {}\n", result.tree_features.empty()
                                               ? "(none)"
                                               : fmt::format("`{}`", fmt::join(result.tree_features, "`, `")));
  return md;
}

std::string candidates_section(const PipelineResult& result) {
  std::string md = "\n## 4. Candidate terms\n\n";
  for (std::size_t k = 0; k < result.candidates.size(); ++k)
    md += fmt::format("{}. `{}`\n", k + 1, result.candidates[k].name());
  for (const std::string& c : result.constant_candidates) md += fmt::format("- dropped (constant column): `{}`\n", c);
  return md;
}

// One forward-selection step: what it added (or why it stopped) and every candidate's test, fitted ones by chi-square.
std::string selection_step(const PipelineResult& result, std::size_t s) {
  const SelectionStep& step = result.steps[s];
  std::string md =
      fmt::format("### Step {}: {}\n\n", s + 1,
                  step.chosen >= 0 ? fmt::format("added `{}` (chi-square {}, p {})",
                                                 result.candidates[static_cast<std::size_t>(step.chosen)].name(),
                                                 num(step.chi2), p_text(step.p))
                                   : "stop: " + result.stop_reason);
  std::vector<std::size_t> order(step.evaluations.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto& ea = step.evaluations[a];
    const auto& eb = step.evaluations[b];
    if (ea.fitted != eb.fitted) return ea.fitted;
    return ea.chi2 > eb.chi2;
  });
  md += "| candidate | chi-square | p |\n|---|---|---|\n";
  for (std::size_t k : order) {
    const CandidateEvaluation& e = step.evaluations[k];
    const std::string& name = result.candidates[static_cast<std::size_t>(e.candidate)].name();
    if (e.fitted)
      md += fmt::format("| `{}` | {} | {} |\n", name, num(e.chi2), p_text(e.p));
    else
      md += fmt::format("| `{}` | fit failed: {} | |\n", name, e.error);
  }
  return md + "\n";
}

std::string selection_section(const PipelineResult& result) {
  std::string md = "\n## 5. Forward selection (seed Algorithm 1)\n\n";
  for (std::size_t s = 0; s < result.steps.size(); ++s) md += selection_step(result, s);
  if (result.steps.empty() || result.steps.back().chosen >= 0) md += "Stopped: " + result.stop_reason + "\n\n";
  return md;
}

std::string cross_validation_section(const PipelineResult& result, const TrainingData& data) {
  std::string md = "## 6. Leave-one-subject-out CV of the candidate set S\n\n";
  md += "| model | terms | LOSO accuracy | correct | failed folds |\n|---|---|---|---|---|\n";
  for (std::size_t k = 0; k < result.models.size(); ++k) {
    const CandidateModel& m = result.models[k];
    md += fmt::format("| {}{} | {} | {:.1f} % | {}/{} | {} |\n", k, static_cast<int>(k) == result.best ? " (best)" : "",
                      m.terms.empty() ? std::string("intercepts only") : fmt::format("{} terms", m.terms.size()),
                      100 * m.accuracy, m.correct, data.trials(), m.failed_folds.size());
  }
  return md + failed_folds_text(result, data);
}

std::string final_model_section(const ScoringModel& model) {
  std::string md = "\n## 7. Final model (as seed table 6.2)\n\n";
  md += "| term | coefficient | robust SE | p |\n|---|---|---|---|\n";
  for (std::size_t j = 0; j < model.intercepts.size(); ++j)
    md += fmt::format("| intercept (score <= {}) | {} | {} | {} |\n", model.level_scores[j],
                      num(model.intercepts[j].estimate), num(model.intercepts[j].se.value_or(0)),
                      p_text(model.intercepts[j].p.value_or(1)));
  for (const ModelTerm& t : model.terms)
    md += fmt::format("| `{}` | {} | {} | {} |\n", t.term.name(), num(t.coefficient.estimate),
                      num(t.coefficient.se.value_or(0)), p_text(t.coefficient.p.value_or(1)));
  md += fmt::format("\nLOSO accuracy {:.1f} % on {} trials of {} subjects.\n",
                    100 * model.training.loocv_accuracy.value_or(0), model.training.trials, model.training.subjects);
  return md;
}
}  // namespace

std::string render_report(const PipelineResult& result, const TrainingData& data, const ScoringModel& model,
                          const PipelineOptions& options, const ReportInputs& inputs) {
  std::string md = summary(result, data, model, options, inputs);
  md += screening_section(result);
  md += collinearity_section(result);
  md += tree_section(result, inputs);
  md += candidates_section(result);
  md += selection_section(result);
  md += cross_validation_section(result, data);
  md += final_model_section(model);
  return md;
}
}  // namespace eti::scoring
