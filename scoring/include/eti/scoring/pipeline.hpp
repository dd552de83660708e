#pragma once
// The whole fitting pipeline of seed section 3.9.2, every rule explicit and overridable:
// marginal screening, collinearity filter, classification tree, candidate terms, forward selection (seed
// Algorithm 1), leave-one-subject-out CV of every model in the candidate set S.
#include <functional>
#include <string>
#include <vector>

#include "eti/scoring/dataset.hpp"
#include "eti/scoring/ordinal.hpp"
#include "eti/scoring/terms.hpp"
#include "eti/scoring/tree.hpp"

namespace eti::scoring {

/// How far run_pipeline is, for progress lines: the stage ("screening", "selection step 2", "cross-validation") has
/// done `done` of its `total` units (`unit`: "features", "candidate terms", "models"). Reported on the calling thread
/// as each stage starts (done 0), as its units finish and when it ends (done == total).
struct PipelineProgress {
  std::string stage, unit;
  int done = 0, total = 0;
};
using PipelineProgressSink = std::function<void(const PipelineProgress&)>;

struct PipelineOptions {
  double screening_alpha = 0.05;  // keep a feature when its marginal robust Wald p <= this
  double entry_alpha = 0.05;      // forward selection stops when the best new term has p > this
  double max_correlation = 0.8;   // drop a feature whose |Pearson r| with a kept one exceeds this
  TreeOptions tree;
  Covariance covariance = Covariance::cr0;
  Reference reference = Reference::normal;  // of the Wald tests; t: G-1 df
  double tie_tolerance = 1e-7;              // CV prediction: probabilities this close count as tied (lowest level wins)
  int max_terms = 0;                        // 0: no limit on forward-selection steps
  PipelineProgressSink progress;            // optional; never changes a result
};

/// Below this many subjects the cluster-robust SEs are optimistic (Cameron & Miller 2015: ~30-50 clusters); the
/// pipeline warns and names the small-sample correction.
inline constexpr int kFewSubjects = 30;

struct ScreeningResult {
  std::string feature;
  bool fitted = false;
  std::string error;  // why the fit failed
  double coefficient = 0, se = 0, chi2 = 0, p = 1;
  bool significant = false;
};

struct CollinearDrop {
  std::string feature;
  std::string kept_feature;
  double correlation = 0;
};

struct CandidateEvaluation {
  int candidate = -1;  // index into PipelineResult::candidates
  bool fitted = false;
  std::string error;
  double chi2 = 0, p = 1;
};

struct SelectionStep {
  std::vector<CandidateEvaluation> evaluations;
  int chosen = -1;  // candidate index, -1 when the step stopped the selection
  double chi2 = 0, p = 1;
};

/// A leave-one-subject-out fold whose refit failed: its trials count as wrong predictions.
struct FoldFailure {
  int subject = -1;  // index into TrainingData::subject_names
  int trials = 0;    // held-out trials, all counted as wrong
  std::string reason;
};

struct CandidateModel {
  std::vector<int> terms;  // candidate indices in order of entry
  OrdinalFit fit;          // on all trials
  int correct = 0;         // LOSO-CV correctly predicted trials
  std::vector<FoldFailure> failed_folds;
  double accuracy = 0;
};

struct PipelineResult {
  std::vector<ScreeningResult> screening;  // one per feature, column order
  std::vector<std::string> significant;    // in screening order
  std::vector<std::string> kept;           // after the collinearity filter, column order
  std::vector<CollinearDrop> collinear_drops;
  ClassificationTree tree;                 // on the kept features
  std::vector<std::string> tree_features;  // kept features that appear in the tree
  std::vector<Term> candidates;
  std::vector<std::string> constant_candidates;  // dropped as constant columns
  std::vector<SelectionStep> steps;
  std::string stop_reason;
  std::vector<CandidateModel> models;  // the candidate set S, intercept-only first
  int best = 0;                        // index into models
  std::string empty_reason;            // why the best model has no terms ("" when it has terms)
  std::vector<std::string> warnings;

  std::vector<Term> best_terms() const;
};

PipelineResult run_pipeline(const TrainingData& data, const PipelineOptions& options);

struct LosoResult {
  int correct = 0;  // correctly predicted held-out trials
  std::vector<FoldFailure> failed_folds;
  int exact_refits = 0;  // folds refitted to convergence; the others use a one-step estimate whose predictions
                         // provably equal the converged ones' (see leave_one_cluster_out)
};

/// LOSO-CV of a model with fixed term columns; a fold that cannot be refitted is a FoldFailure, never an exception.
LosoResult leave_one_subject_out(const Eigen::MatrixXd& design, const TrainingData& data, const OrdinalFit& full_fit,
                                 const PipelineOptions& options);
}  // namespace eti::scoring
