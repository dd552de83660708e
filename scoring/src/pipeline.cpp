#include "eti/scoring/pipeline.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <optional>

namespace eti::scoring {
namespace {
using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

double pearson(const VectorXd& a, const VectorXd& b) {
  const VectorXd da = a.array() - a.mean();
  const VectorXd db = b.array() - b.mean();
  const double denom = std::sqrt(da.squaredNorm() * db.squaredNorm());
  return denom > 0 ? da.dot(db) / denom : 0.0;
}

MatrixXd columns(const MatrixXd& all, const std::vector<int>& which) {
  MatrixXd out(all.rows(), static_cast<Index>(which.size()));
  for (std::size_t k = 0; k < which.size(); ++k) out.col(static_cast<Index>(k)) = all.col(which[k]);
  return out;
}

// Warm start for a model with one more term: the current estimates and a zero coefficient.
VectorXd extended_start(const OrdinalFit& current) {
  VectorXd start(current.parameter_count() + 1);
  start << current.parameters(), 0.0;
  return start;
}
}  // namespace

std::vector<Term> PipelineResult::best_terms() const {
  std::vector<Term> terms;
  for (int c : models[static_cast<std::size_t>(best)].terms) terms.push_back(candidates[static_cast<std::size_t>(c)]);
  return terms;
}

std::pair<int, int> leave_one_subject_out(const MatrixXd& design, const TrainingData& data, const OrdinalFit& full_fit,
                                          const PipelineOptions& options) {
  const int levels = data.levels();
  const int subjects = data.subjects();
  std::vector<std::vector<int>> members(static_cast<std::size_t>(subjects));
  for (int i = 0; i < data.trials(); ++i)
    members[static_cast<std::size_t>(data.cluster[static_cast<std::size_t>(i)])].push_back(i);
  int correct = 0, failed = 0;
  FitOptions fit_options;
  fit_options.compute_covariance = false;
  const VectorXd full_start = full_fit.parameters();
  std::vector<double> probs(static_cast<std::size_t>(levels));
  // Folds with every level present: fast exact refits from the full fit.
  std::vector<int> level_counts(static_cast<std::size_t>(levels), 0);
  for (int c : data.category) ++level_counts[static_cast<std::size_t>(c)];
  const std::vector<std::optional<VectorXd>> fast =
      leave_one_cluster_out(design, data.category, levels, data.cluster, full_fit);
  for (int g = 0; g < subjects; ++g) {
    const auto& held_out = members[static_cast<std::size_t>(g)];
    std::vector<int> fold_counts = level_counts;
    for (int i : held_out) --fold_counts[static_cast<std::size_t>(data.category[static_cast<std::size_t>(i)])];
    if (std::all_of(fold_counts.begin(), fold_counts.end(), [](int c) { return c > 0; })) {
      const auto& estimate = fast[static_cast<std::size_t>(g)];
      if (!estimate) {
        ++failed;
        continue;
      }
      const VectorXd thresholds = estimate->head(levels - 1);
      const VectorXd coefficients = estimate->tail(design.cols());
      for (int i : held_out) {
        const double eta = design.cols() ? design.row(i).dot(coefficients) : 0.0;
        category_probabilities(thresholds, eta, probs.data());
        if (most_probable(probs.data(), levels, options.tie_tolerance) == data.category[static_cast<std::size_t>(i)])
          ++correct;
      }
      continue;
    }
    const int n_train = data.trials() - static_cast<int>(held_out.size());
    MatrixXd x(n_train, design.cols());
    std::vector<int> category, cluster;
    category.reserve(static_cast<std::size_t>(n_train));
    cluster.reserve(static_cast<std::size_t>(n_train));
    std::vector<int> counts(static_cast<std::size_t>(levels), 0);
    int row = 0;
    for (int i = 0; i < data.trials(); ++i) {
      const int c = data.cluster[static_cast<std::size_t>(i)];
      if (c == g) continue;
      x.row(row++) = design.row(i);
      category.push_back(data.category[static_cast<std::size_t>(i)]);
      cluster.push_back(c < g ? c : c - 1);
      ++counts[static_cast<std::size_t>(category.back())];
    }
    // A fold lacking a level is fitted on the levels present; absent levels get probability 0.
    std::vector<int> present;
    for (int c = 0; c < levels; ++c)
      if (counts[static_cast<std::size_t>(c)] > 0) present.push_back(c);
    const bool all_levels = static_cast<int>(present.size()) == levels;
    if (!all_levels) {
      std::vector<int> recode(static_cast<std::size_t>(levels), -1);
      for (std::size_t k = 0; k < present.size(); ++k)
        recode[static_cast<std::size_t>(present[k])] = static_cast<int>(k);
      for (int& c : category) c = recode[static_cast<std::size_t>(c)];
    }
    fit_options.start = all_levels ? &full_start : nullptr;
    try {
      if (present.size() < 2) throw FitError("fewer than two levels in the fold");
      const OrdinalFit fit = fit_ordinal(x, category, static_cast<int>(present.size()), cluster, fit_options);
      std::vector<double> fold_probs(present.size());
      for (int i : held_out) {
        const double eta = design.cols() ? design.row(i).dot(fit.coefficients) : 0.0;
        category_probabilities(fit.thresholds, eta, fold_probs.data());
        std::fill(probs.begin(), probs.end(), 0.0);
        for (std::size_t k = 0; k < present.size(); ++k) probs[static_cast<std::size_t>(present[k])] = fold_probs[k];
        if (most_probable(probs.data(), levels, options.tie_tolerance) == data.category[static_cast<std::size_t>(i)])
          ++correct;
      }
    } catch (const FitError&) {
      ++failed;  // its trials count as wrong
    }
  }
  return {correct, failed};
}

PipelineResult run_pipeline(const TrainingData& data, const PipelineOptions& options) {
  PipelineResult result;
  result.warnings = data.warnings;
  const int levels = data.levels();
  const Index n = data.x.rows();
  FitOptions fit_options;
  fit_options.covariance = options.covariance;

  // 1. Marginal screening.
  for (std::size_t f = 0; f < data.feature_names.size(); ++f) {
    ScreeningResult row;
    row.feature = data.feature_names[f];
    try {
      const std::vector<std::string> names = {row.feature};
      fit_options.column_names = &names;
      const OrdinalFit fit =
          fit_ordinal(data.x.col(static_cast<Index>(f)), data.category, levels, data.cluster, fit_options);
      fit_options.column_names = nullptr;
      row.fitted = true;
      row.coefficient = fit.coefficients[0];
      row.se = fit.coefficient_se(0);
      row.chi2 = fit.coefficient_chi2(0);
      row.p = fit.coefficient_p(0);
      row.significant = row.p <= options.screening_alpha;
    } catch (const FitError& error) {
      fit_options.column_names = nullptr;
      row.error = error.what();
    }
    if (row.significant) result.significant.push_back(row.feature);
    result.screening.push_back(row);
  }

  // 2. Collinearity: visit by descending chi-square (ties: column order).
  std::vector<int> order;
  for (std::size_t f = 0; f < result.screening.size(); ++f)
    if (result.screening[f].significant) order.push_back(static_cast<int>(f));
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return result.screening[static_cast<std::size_t>(a)].chi2 > result.screening[static_cast<std::size_t>(b)].chi2;
  });
  std::vector<int> kept;
  for (int f : order) {
    bool keep = true;
    for (int k : kept) {
      const double r = pearson(data.x.col(f), data.x.col(k));
      if (std::fabs(r) > options.max_correlation) {
        result.collinear_drops.push_back(
            {data.feature_names[static_cast<std::size_t>(f)], data.feature_names[static_cast<std::size_t>(k)], r});
        keep = false;
        break;
      }
    }
    if (keep) kept.push_back(f);
  }
  std::sort(kept.begin(), kept.end());
  for (int f : kept) result.kept.push_back(data.feature_names[static_cast<std::size_t>(f)]);

  // 3. Tree on the kept features (column order).
  std::vector<std::vector<double>> cuts;
  if (!kept.empty()) {
    result.tree = grow_tree(columns(data.x, kept), data.category, levels, result.kept, options.tree);
    result.tree.class_scores = data.level_scores;
    cuts = result.tree.breakpoints();
  }

  // 4. Candidate terms.
  std::vector<Term> base;
  for (std::size_t k = 0; k < kept.size(); ++k)
    if (cuts[k].empty()) base.push_back(Term{{TermFactor{result.kept[k], std::nullopt, std::nullopt}}});
  for (std::size_t k = 0; k < kept.size(); ++k)
    if (!cuts[k].empty()) {
      result.tree_features.push_back(result.kept[k]);
      for (Term& piece : piece_terms(result.kept[k], cuts[k])) base.push_back(std::move(piece));
    }
  std::vector<Term> all_terms = base;
  for (std::size_t a = 0; a < base.size(); ++a)
    for (std::size_t b = a + 1; b < base.size(); ++b) {
      const TermFactor& fa = base[a].factors[0];
      const TermFactor& fb = base[b].factors[0];
      if (fa.feature == fb.feature && fa.is_piece() && fb.is_piece()) continue;
      all_terms.push_back(Term{{fa, fb}});
    }
  std::vector<VectorXd> candidate_columns;
  for (Term& term : all_terms) {
    VectorXd column = term_column(term, data.x, data.feature_names);
    if (n == 0 || column.maxCoeff() == column.minCoeff()) {
      result.constant_candidates.push_back(term.name());
      continue;
    }
    result.candidates.push_back(std::move(term));
    candidate_columns.push_back(std::move(column));
  }
  const Index m = static_cast<Index>(candidate_columns.size());
  MatrixXd candidate_matrix(n, m);
  for (Index k = 0; k < m; ++k) candidate_matrix.col(k) = candidate_columns[static_cast<std::size_t>(k)];

  // 5. Forward selection from the intercept-only model.
  CandidateModel current;
  current.fit = fit_ordinal(MatrixXd(n, 0), data.category, levels, data.cluster, fit_options);
  result.models.push_back(current);
  std::vector<bool> used(static_cast<std::size_t>(m), false);
  MatrixXd design(n, 0);
  while (true) {
    if (options.max_terms > 0 && static_cast<int>(current.terms.size()) >= options.max_terms) {
      result.stop_reason = fmt::format("reached --max-terms {}", options.max_terms);
      break;
    }
    SelectionStep step;
    int best = -1;
    OrdinalFit best_fit;
    const VectorXd start = extended_start(current.fit);
    fit_options.start = &start;
    std::vector<Index> remaining;
    for (Index k = 0; k < m; ++k)
      if (!used[static_cast<std::size_t>(k)]) remaining.push_back(k);
    std::vector<CandidateEvaluation> evaluations(remaining.size());
    std::vector<OrdinalFit> fits(remaining.size());
#pragma omp parallel for schedule(dynamic)
    for (std::size_t r = 0; r < remaining.size(); ++r) {
      const Index k = remaining[r];
      CandidateEvaluation& eval = evaluations[r];
      eval.candidate = static_cast<int>(k);
      MatrixXd trial_design(n, design.cols() + 1);
      trial_design.leftCols(design.cols()) = design;
      trial_design.col(design.cols()) = candidate_matrix.col(k);
      try {
        fits[r] = fit_ordinal(trial_design, data.category, levels, data.cluster, fit_options);
        const int last = static_cast<int>(fits[r].coefficients.size()) - 1;
        eval.fitted = true;
        eval.chi2 = fits[r].coefficient_chi2(last);
        eval.p = fits[r].coefficient_p(last);
      } catch (const FitError& error) {
        eval.error = error.what();
      }
    }
    // Largest chi-square of the new term; ties go to the first candidate.
    for (std::size_t r = 0; r < remaining.size(); ++r) {
      const CandidateEvaluation& eval = evaluations[r];
      if (eval.fitted && (best < 0 || eval.chi2 > step.chi2)) {
        best = eval.candidate;
        step.chi2 = eval.chi2;
        step.p = eval.p;
        best_fit = std::move(fits[r]);
      }
    }
    step.evaluations = std::move(evaluations);
    fit_options.start = nullptr;
    if (step.evaluations.empty()) {
      result.stop_reason = "no candidate terms left";
      result.steps.push_back(step);
      break;
    }
    if (best < 0) {
      result.stop_reason = "every candidate fit failed";
      result.steps.push_back(step);
      break;
    }
    if (step.p > options.entry_alpha) {
      result.stop_reason = fmt::format("smallest p {:.4g} > {}", step.p, options.entry_alpha);
      result.steps.push_back(step);
      break;
    }
    step.chosen = best;
    result.steps.push_back(step);
    used[static_cast<std::size_t>(best)] = true;
    design.conservativeResize(Eigen::NoChange, design.cols() + 1);
    design.col(design.cols() - 1) = candidate_matrix.col(best);
    current.terms.push_back(best);
    current.fit = std::move(best_fit);
    result.models.push_back(current);
  }

  // 6. Leave-one-subject-out CV of every model in S.
  for (CandidateModel& model : result.models) {
    const MatrixXd model_design = columns(candidate_matrix, model.terms);
    const auto [correct, failed] = leave_one_subject_out(model_design, data, model.fit, options);
    model.correct = correct;
    model.failed_folds = failed;
    model.accuracy = n ? static_cast<double>(correct) / static_cast<double>(n) : 0.0;
  }
  result.best = 0;
  for (std::size_t k = 1; k < result.models.size(); ++k)
    if (result.models[k].correct > result.models[static_cast<std::size_t>(result.best)].correct)
      result.best = static_cast<int>(k);
  return result;
}
}  // namespace eti::scoring
