#include "eti/scoring/pipeline.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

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

// The fits whose robust Wald tests drive screening and selection.
FitOptions selection_fit_options(const PipelineOptions& options) {
  FitOptions fit_options;
  fit_options.covariance = options.covariance;
  fit_options.reference = options.reference;
  return fit_options;
}

std::string small_sample_warning(int subjects, const PipelineOptions& options) {
  if (subjects >= kFewSubjects) return "";
  if (options.covariance == Covariance::cr0 && options.reference == Reference::normal)
    return fmt::format(
        "only {} subjects: with fewer than {} the cluster-robust (sandwich) SEs are optimistic and the p-values too "
        "small; --covariance CR1 --reference t (or CR2) applies a small-sample correction",
        subjects, kFewSubjects);
  return fmt::format(
      "only {} subjects: SEs use the small-sample correction {} with a {} reference; with fewer than {} subjects "
      "they remain approximate",
      subjects, covariance_name(options.covariance), options.reference == Reference::t ? "t" : "normal", kFewSubjects);
}

std::string empty_model_reason(const PipelineResult& result, const PipelineOptions& options) {
  if (!result.models[static_cast<std::size_t>(result.best)].terms.empty()) return "";
  if (result.significant.empty()) {
    const ScreeningResult* smallest = nullptr;
    for (const ScreeningResult& s : result.screening)
      if (s.fitted && (!smallest || s.p < smallest->p)) smallest = &s;
    if (!smallest)
      return result.screening.empty() ? "no feature is significant: there are no features"
                                      : "no feature is significant: every marginal screening fit failed";
    return fmt::format("no feature is significant: the smallest marginal screening p is {:.4g} ('{}') > --alpha {}",
                       smallest->p, smallest->feature, options.screening_alpha);
  }
  if (result.models.size() == 1)
    return fmt::format("no candidate term entered forward selection ({})", result.stop_reason);
  const CandidateModel* best_with_terms = &result.models[1];
  for (const CandidateModel& m : result.models)
    if (!m.terms.empty() && m.correct > best_with_terms->correct) best_with_terms = &m;
  return fmt::format(
      "the intercept-only model has the best LOSO accuracy ({:.1f} %; the best model with terms has {:.1f} %)",
      100 * result.models.front().accuracy, 100 * best_with_terms->accuracy);
}

// Warm start for a model with one more term: the current estimates and a zero coefficient.
VectorXd extended_start(const OrdinalFit& current) {
  VectorXd start(current.parameter_count() + 1);
  start << current.parameters(), 0.0;
  return start;
}

void report_progress(const PipelineOptions& options, std::string stage, const char* unit, std::size_t done,
                     std::size_t total) {
  if (options.progress) options.progress({std::move(stage), unit, static_cast<int>(done), static_cast<int>(total)});
}
}  // namespace

std::vector<Term> PipelineResult::best_terms() const {
  std::vector<Term> terms;
  for (int c : models[static_cast<std::size_t>(best)].terms) terms.push_back(candidates[static_cast<std::size_t>(c)]);
  return terms;
}

namespace {
std::vector<std::vector<int>> subject_members(const TrainingData& data) {
  std::vector<std::vector<int>> members(static_cast<std::size_t>(data.subjects()));
  for (int i = 0; i < data.trials(); ++i)
    members[static_cast<std::size_t>(data.cluster[static_cast<std::size_t>(i)])].push_back(i);
  return members;
}

// Held-out trials whose most probable level is the observed one; `present[k]` is the level of the fold's k-th
// modelled level (levels absent from the fold get probability 0).
int correct_predictions(const MatrixXd& design, const TrainingData& data, const std::vector<int>& held_out,
                        const OrdinalFit& fold_fit, const std::vector<int>& present, double tie_tolerance) {
  const int levels = data.levels();
  std::vector<double> probs(static_cast<std::size_t>(levels)), fold_probs(present.size());
  int correct = 0;
  for (int i : held_out) {
    const double eta = design.cols() ? design.row(i).dot(fold_fit.coefficients) : 0.0;
    category_probabilities(fold_fit.thresholds, eta, fold_probs.data());
    std::fill(probs.begin(), probs.end(), 0.0);
    for (std::size_t k = 0; k < present.size(); ++k) probs[static_cast<std::size_t>(present[k])] = fold_probs[k];
    if (most_probable(probs.data(), levels, tie_tolerance) == data.category[static_cast<std::size_t>(i)]) ++correct;
  }
  return correct;
}

// The smallest distance of a comparison in most_probable() from flipping: each p[c] - p[best] - tolerance it
// tests. Moving every probability by at most d changes no decision when this exceeds 2 d.
double decision_margin(const double* probabilities, int levels, double tie_tolerance) {
  int best = 0;
  double margin = std::numeric_limits<double>::infinity();
  for (int c = 1; c < levels; ++c) {
    const double gap = probabilities[c] - probabilities[best] - tie_tolerance;
    margin = std::min(margin, std::fabs(gap));
    if (gap > 0) best = c;
  }
  return margin;
}

// A one-step fold estimate may replace the converged one when no held-out prediction can differ: a logistic CDF
// moves by at most a quarter of its argument's change, so a category probability moves by at most half the logit
// error and a difference of two by at most the logit error.
FoldCheck same_predictions(const MatrixXd& design, const TrainingData& data,
                           const std::vector<std::vector<int>>& members, double tie_tolerance) {
  return [&design, &data, &members, tie_tolerance](int g, const VectorXd& parameters, double logit_error) {
    const int levels = data.levels();
    const VectorXd thresholds = parameters.head(levels - 1);
    const VectorXd coefficients = parameters.tail(design.cols());
    std::vector<double> probs(static_cast<std::size_t>(levels));
    for (int i : members[static_cast<std::size_t>(g)]) {
      const double eta = design.cols() ? design.row(i).dot(coefficients) : 0.0;
      category_probabilities(thresholds, eta, probs.data());
      if (!(decision_margin(probs.data(), levels, tie_tolerance) > logit_error + 1e-12)) return false;
    }
    return true;
  };
}

// A fold lacking a level is fitted on the levels present (recoded to 0..); returns those levels.
std::vector<int> refit_on_present_levels(const MatrixXd& design, const TrainingData& data, int g, OrdinalFit* fit) {
  const int n_train = data.trials() - static_cast<int>(std::count(data.cluster.begin(), data.cluster.end(), g));
  MatrixXd x(n_train, design.cols());
  std::vector<int> category, cluster, counts(static_cast<std::size_t>(data.levels()), 0);
  int row = 0;
  for (int i = 0; i < data.trials(); ++i) {
    const int c = data.cluster[static_cast<std::size_t>(i)];
    if (c == g) continue;
    x.row(row++) = design.row(i);
    category.push_back(data.category[static_cast<std::size_t>(i)]);
    cluster.push_back(c < g ? c : c - 1);
    ++counts[static_cast<std::size_t>(category.back())];
  }
  std::vector<int> present, recode(static_cast<std::size_t>(data.levels()), -1);
  for (int c = 0; c < data.levels(); ++c)
    if (counts[static_cast<std::size_t>(c)] > 0) {
      recode[static_cast<std::size_t>(c)] = static_cast<int>(present.size());
      present.push_back(c);
    }
  if (present.size() < 2) throw FitError("fewer than two score levels in the fold");
  for (int& c : category) c = recode[static_cast<std::size_t>(c)];
  FitOptions fit_options;
  fit_options.compute_covariance = false;
  *fit = fit_ordinal(x, category, static_cast<int>(present.size()), cluster, fit_options);
  return present;
}
}  // namespace

LosoResult leave_one_subject_out(const MatrixXd& design, const TrainingData& data, const OrdinalFit& full_fit,
                                 const PipelineOptions& options) {
  const std::vector<std::vector<int>> members = subject_members(data);
  LosoResult result;
  std::vector<ClusterRefit> refits;
  try {
    refits = leave_one_cluster_out(design, data.category, data.levels(), data.cluster, full_fit,
                                   same_predictions(design, data, members, options.tie_tolerance));
  } catch (const FitError& error) {
    for (int g = 0; g < data.subjects(); ++g)
      result.failed_folds.push_back({g, static_cast<int>(members[static_cast<std::size_t>(g)].size()), error.what()});
    return result;
  }
  std::vector<int> all_levels(static_cast<std::size_t>(data.levels()));
  std::iota(all_levels.begin(), all_levels.end(), 0);
  for (int g = 0; g < data.subjects(); ++g) {
    const ClusterRefit& refit = refits[static_cast<std::size_t>(g)];
    const std::vector<int>& held_out = members[static_cast<std::size_t>(g)];
    result.exact_refits += !refit.free_step;
    try {
      OrdinalFit fold_fit;
      std::vector<int> present = all_levels;
      if (refit.levels_missing) {
        present = refit_on_present_levels(design, data, g, &fold_fit);
      } else if (refit.parameters) {
        fold_fit.thresholds = refit.parameters->head(data.levels() - 1);
        fold_fit.coefficients = refit.parameters->tail(design.cols());
      } else {
        throw FitError(refit.failure);
      }
      result.correct += correct_predictions(design, data, held_out, fold_fit, present, options.tie_tolerance);
    } catch (const FitError& error) {
      result.failed_folds.push_back({g, static_cast<int>(held_out.size()), error.what()});
    }
  }
  return result;
}

namespace {
// What a forward-selection step fits: the trials, every candidate's column and the current model's columns.
struct TrialsAndDesign {
  const TrainingData& data;
  const MatrixXd& candidate_matrix;
  const MatrixXd& design;
};

// 1. Marginal screening: intercepts + one feature, robust Wald test.
void screen_features(const TrainingData& data, const PipelineOptions& options, PipelineResult* result) {
  FitOptions fit_options = selection_fit_options(options);
  const std::size_t features = data.feature_names.size();
  report_progress(options, "screening", "features", 0, features);
  for (std::size_t f = 0; f < features; ++f) {
    ScreeningResult row;
    row.feature = data.feature_names[f];
    const std::vector<std::string> names = {row.feature};
    fit_options.column_names = &names;
    try {
      const OrdinalFit fit =
          fit_ordinal(data.x.col(static_cast<Index>(f)), data.category, data.levels(), data.cluster, fit_options);
      row.fitted = true;
      row.coefficient = fit.coefficients[0];
      row.se = fit.coefficient_se(0);
      row.chi2 = fit.coefficient_chi2(0);
      row.p = fit.coefficient_p(0);
      row.significant = row.p <= options.screening_alpha;
    } catch (const FitError& error) {
      row.error = error.what();
    }
    if (row.significant) result->significant.push_back(row.feature);
    result->screening.push_back(row);
    report_progress(options, "screening", "features", f + 1, features);
  }
}

// 2. Collinearity: visit the significant features by descending chi-square (ties: column order); returns the kept
// column indices in column order.
std::vector<int> drop_collinear(const TrainingData& data, const PipelineOptions& options, PipelineResult* result) {
  std::vector<int> order;
  for (std::size_t f = 0; f < result->screening.size(); ++f)
    if (result->screening[f].significant) order.push_back(static_cast<int>(f));
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return result->screening[static_cast<std::size_t>(a)].chi2 > result->screening[static_cast<std::size_t>(b)].chi2;
  });
  std::vector<int> kept;
  for (int f : order) {
    bool keep = true;
    for (int k : kept) {
      const double r = pearson(data.x.col(f), data.x.col(k));
      if (std::fabs(r) > options.max_correlation) {
        result->collinear_drops.push_back(
            {data.feature_names[static_cast<std::size_t>(f)], data.feature_names[static_cast<std::size_t>(k)], r});
        keep = false;
        break;
      }
    }
    if (keep) kept.push_back(f);
  }
  std::sort(kept.begin(), kept.end());
  for (int f : kept) result->kept.push_back(data.feature_names[static_cast<std::size_t>(f)]);
  return kept;
}

// 3-4. Tree on the kept features, then the candidate terms: linear terms of non-tree features, pieces of tree
// features, their two-way interactions (not two pieces of one feature), constant columns dropped. Returns the
// candidate columns (trials x candidates).
MatrixXd candidate_terms(const TrainingData& data, const PipelineOptions& options, const std::vector<int>& kept,
                         PipelineResult* result) {
  std::vector<std::vector<double>> cuts;
  if (!kept.empty()) {
    result->tree = grow_tree(columns(data.x, kept), data.category, data.levels(), result->kept, options.tree);
    result->tree.class_scores = data.level_scores;
    cuts = result->tree.breakpoints();
  }
  std::vector<Term> base;
  for (std::size_t k = 0; k < kept.size(); ++k)
    if (cuts[k].empty()) base.push_back(Term{{TermFactor{result->kept[k], std::nullopt, std::nullopt}}});
  for (std::size_t k = 0; k < kept.size(); ++k)
    if (!cuts[k].empty()) {
      result->tree_features.push_back(result->kept[k]);
      for (Term& piece : piece_terms(result->kept[k], cuts[k])) base.push_back(std::move(piece));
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
    if (data.trials() == 0 || column.maxCoeff() == column.minCoeff()) {
      result->constant_candidates.push_back(term.name());
      continue;
    }
    result->candidates.push_back(std::move(term));
    candidate_columns.push_back(std::move(column));
  }
  MatrixXd matrix(data.trials(), static_cast<Index>(candidate_columns.size()));
  for (Index k = 0; k < matrix.cols(); ++k) matrix.col(k) = candidate_columns[static_cast<std::size_t>(k)];
  return matrix;
}

// Fits the current model plus candidate `k` from `start`; the new term's chi-square and p go into `eval`.
void evaluate_candidate(const TrialsAndDesign& in, Index k, const FitOptions& fit_options, CandidateEvaluation* eval,
                        OrdinalFit* fit) {
  const TrainingData& data = in.data;
  eval->candidate = static_cast<int>(k);
  MatrixXd trial_design(data.x.rows(), in.design.cols() + 1);
  trial_design.leftCols(in.design.cols()) = in.design;
  trial_design.col(in.design.cols()) = in.candidate_matrix.col(k);
  try {
    *fit = fit_ordinal(trial_design, data.category, data.levels(), data.cluster, fit_options);
    const int last = static_cast<int>(fit->coefficients.size()) - 1;
    eval->fitted = true;
    eval->chi2 = fit->coefficient_chi2(last);
    eval->p = fit->coefficient_p(last);
  } catch (const FitError& error) {
    eval->error = error.what();
  }
}

// One forward-selection step: every unused candidate added to the current model, fitted from the current
// estimates; the chosen candidate has the largest chi-square of the new term (ties: the first candidate). With a
// progress sink the candidates are fitted in twenty batches, each reported (every fit stays in its own slot, so the
// result is the same).
SelectionStep selection_step(const TrialsAndDesign& in, const std::vector<bool>& used, const CandidateModel& current,
                             FitOptions fit_options, const PipelineOptions& options, OrdinalFit* best_fit) {
  const VectorXd start = extended_start(current.fit);
  fit_options.start = &start;
  std::vector<Index> remaining;
  for (Index k = 0; k < in.candidate_matrix.cols(); ++k)
    if (!used[static_cast<std::size_t>(k)]) remaining.push_back(k);
  SelectionStep step;
  step.evaluations.resize(remaining.size());
  std::vector<OrdinalFit> fits(remaining.size());
  const std::string stage = fmt::format("selection step {}", current.terms.size() + 1);
  const std::size_t batch =
      std::max<std::size_t>(1, options.progress ? (remaining.size() + 19) / 20 : remaining.size());
  report_progress(options, stage, "candidate terms", 0, remaining.size());
  for (std::size_t begin = 0; begin < remaining.size(); begin += batch) {
    const std::size_t end = std::min(remaining.size(), begin + batch);
#pragma omp parallel for schedule(dynamic) if (in.data.x.rows() >= kMinParallelTrials)
    for (std::size_t r = begin; r < end; ++r)
      evaluate_candidate(in, remaining[r], fit_options, &step.evaluations[r], &fits[r]);
    report_progress(options, stage, "candidate terms", end, remaining.size());
  }
  for (std::size_t r = 0; r < remaining.size(); ++r) {
    const CandidateEvaluation& eval = step.evaluations[r];
    if (eval.fitted && (step.chosen < 0 || eval.chi2 > step.chi2)) {
      step.chosen = eval.candidate;
      step.chi2 = eval.chi2;
      step.p = eval.p;
      *best_fit = std::move(fits[r]);
    }
  }
  return step;
}

// 5. Forward selection (seed Algorithm 1) from the intercept-only model; fills the candidate set S.
void forward_selection(const TrainingData& data, const PipelineOptions& options, const MatrixXd& candidate_matrix,
                       PipelineResult* result) {
  const Index n = data.x.rows();
  const FitOptions fit_options = selection_fit_options(options);
  CandidateModel current;
  try {
    current.fit = fit_ordinal(MatrixXd(n, 0), data.category, data.levels(), data.cluster, fit_options);
  } catch (const FitError& error) {
    throw FitError(fmt::format("the intercept-only model cannot be fitted: {}", error.what()));
  }
  result->models.push_back(current);
  std::vector<bool> used(static_cast<std::size_t>(candidate_matrix.cols()), false);
  MatrixXd design(n, 0);
  while (true) {
    if (options.max_terms > 0 && static_cast<int>(current.terms.size()) >= options.max_terms) {
      result->stop_reason = fmt::format("reached --max-terms {}", options.max_terms);
      break;
    }
    OrdinalFit best_fit;
    SelectionStep step =
        selection_step({data, candidate_matrix, design}, used, current, fit_options, options, &best_fit);
    const int best = step.chosen;
    if (step.evaluations.empty())
      result->stop_reason = "no candidate terms left";
    else if (best < 0)
      result->stop_reason = "every candidate fit failed";
    else if (step.p > options.entry_alpha)
      result->stop_reason = fmt::format("smallest p {:.4g} > {}", step.p, options.entry_alpha);
    if (!result->stop_reason.empty()) {
      step.chosen = -1;
      result->steps.push_back(std::move(step));
      break;
    }
    result->steps.push_back(std::move(step));
    used[static_cast<std::size_t>(best)] = true;
    design.conservativeResize(Eigen::NoChange, design.cols() + 1);
    design.col(design.cols() - 1) = candidate_matrix.col(best);
    current.terms.push_back(best);
    current.fit = std::move(best_fit);
    result->models.push_back(current);
  }
}

// 6. Leave-one-subject-out CV of every model in S; the best has the most correct trials (ties: fewest terms).
void cross_validate(const TrainingData& data, const PipelineOptions& options, const MatrixXd& candidate_matrix,
                    PipelineResult* result) {
  const std::size_t models = result->models.size();
  report_progress(options, "cross-validation", "models", 0, models);
  for (std::size_t k = 0; k < models; ++k) {
    CandidateModel& model = result->models[k];
    LosoResult loso = leave_one_subject_out(columns(candidate_matrix, model.terms), data, model.fit, options);
    model.correct = loso.correct;
    model.failed_folds = std::move(loso.failed_folds);
    model.accuracy = data.trials() ? static_cast<double>(model.correct) / data.trials() : 0.0;
    report_progress(options, "cross-validation", "models", k + 1, models);
  }
  result->best = 0;
  for (std::size_t k = 1; k < result->models.size(); ++k)
    if (result->models[k].correct > result->models[static_cast<std::size_t>(result->best)].correct)
      result->best = static_cast<int>(k);
}
}  // namespace

PipelineResult run_pipeline(const TrainingData& data, const PipelineOptions& options) {
  PipelineResult result;
  result.warnings = data.warnings;
  if (const std::string caution = small_sample_warning(data.subjects(), options); !caution.empty())
    result.warnings.push_back(caution);
  screen_features(data, options, &result);
  const std::vector<int> kept = drop_collinear(data, options, &result);
  const MatrixXd candidate_matrix = candidate_terms(data, options, kept, &result);
  forward_selection(data, options, candidate_matrix, &result);
  cross_validate(data, options, candidate_matrix, &result);
  result.empty_reason = empty_model_reason(result, options);
  return result;
}
}  // namespace eti::scoring
