// The pipeline on a simulated cohort, leave-one-subject-out refits against explicit refits, and the model file
// round trip.
#include "eti/scoring/pipeline.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <memory>

#include "eti/scoring/score.hpp"
#include "eti/scoring/simulate.hpp"

namespace {
using namespace eti::scoring;

TEST(LeaveOneClusterOut, EqualsExplicitRefitsOnTheOtherClusters) {
  Eigen::VectorXd thresholds(2), coefficients(3);
  thresholds << -0.6, 1.0;
  coefficients << 0.7, -0.4, 0.2;
  const auto sim = simulate_ordinal(15, 8, thresholds, coefficients, 0.4, 77);
  const OrdinalFit full = fit_ordinal(sim.x, sim.category, 3, sim.cluster);
  const auto fast = leave_one_cluster_out(sim.x, sim.category, 3, sim.cluster, full);
  ASSERT_EQ(fast.size(), 15u);
  for (int g = 0; g < 15; ++g) {
    Eigen::MatrixXd x(sim.x.rows() - 8, 3);
    std::vector<int> category, cluster;
    int row = 0;
    for (Eigen::Index i = 0; i < sim.x.rows(); ++i) {
      const int c = sim.cluster[static_cast<std::size_t>(i)];
      if (c == g) continue;
      x.row(row++) = sim.x.row(i);
      category.push_back(sim.category[static_cast<std::size_t>(i)]);
      cluster.push_back(c < g ? c : c - 1);
    }
    const OrdinalFit refit = fit_ordinal(x, category, 3, cluster);
    const ClusterRefit& fold = fast[static_cast<std::size_t>(g)];
    ASSERT_TRUE(fold.parameters.has_value()) << g << ": " << fold.failure;
    EXPECT_TRUE(fold.failure.empty());
    const Eigen::VectorXd diff = *fold.parameters - refit.parameters();
    EXPECT_LT(diff.cwiseAbs().maxCoeff(), 1e-7) << "fold " << g;
  }
}

// Ten subjects of six trials whose feature orders the scores perfectly, except subject 0, whose scores run the
// other way: the full data have a finite estimate, the fold without subject 0 is separated.
TrainingData separated_without_subject_zero() {
  TrainingData data;
  data.feature_names = {"x"};
  data.level_scores = {1, 2, 3};
  data.scale = 3;
  data.x.resize(60, 1);
  for (int s = 0; s < 10; ++s) {
    data.subject_names.push_back(fmt::format("S{}", s));
    for (int t = 0; t < 6; ++t) {
      const int i = 6 * s + t, c = t % 3;
      data.trial_ids.push_back(fmt::format("T{}", i));
      data.cluster.push_back(s);
      data.category.push_back(c);
      data.x(i, 0) = (s == 0 ? 2 - c : c) + 0.05 * (s + t % 2);
    }
  }
  return data;
}

TEST(LeaveOneSubjectOut, AFailedFoldCountsItsTrialsAsWrongAndNamesTheReason) {
  const TrainingData data = separated_without_subject_zero();
  const OrdinalFit full = fit_ordinal(data.x, data.category, 3, data.cluster);
  const LosoResult loso = leave_one_subject_out(data.x, data, full, PipelineOptions{});
  ASSERT_EQ(loso.failed_folds.size(), 1u);
  EXPECT_EQ(loso.failed_folds[0].subject, 0);
  EXPECT_EQ(loso.failed_folds[0].trials, 6);
  EXPECT_THAT(loso.failed_folds[0].reason, ::testing::HasSubstr("separation"));
  // The other nine folds keep subject 0's contrary trials, so they predict; at most their 54 trials are right.
  EXPECT_GT(loso.correct, 0);
  EXPECT_LE(loso.correct, 54);
  // The same count from explicit refits of the nine folds that succeed.
  int correct = 0;
  for (int g = 1; g < 10; ++g) {
    Eigen::MatrixXd x(54, 1);
    std::vector<int> category, cluster;
    for (int i = 0, row = 0; i < 60; ++i)
      if (data.cluster[static_cast<std::size_t>(i)] != g) {
        x(row++, 0) = data.x(i, 0);
        category.push_back(data.category[static_cast<std::size_t>(i)]);
        cluster.push_back(data.cluster[static_cast<std::size_t>(i)] < g
                              ? data.cluster[static_cast<std::size_t>(i)]
                              : data.cluster[static_cast<std::size_t>(i)] - 1);
      }
    const OrdinalFit fold = fit_ordinal(x, category, 3, cluster);
    for (int i = 6 * g; i < 6 * g + 6; ++i) {
      double probs[3];
      category_probabilities(fold.thresholds, data.x(i, 0) * fold.coefficients[0], probs);
      correct += most_probable(probs, 3) == data.category[static_cast<std::size_t>(i)];
    }
  }
  EXPECT_EQ(loso.correct, correct);
}

TEST(LeaveOneSubjectOut, OneStepFoldsPredictExactlyLikeConvergedRefits) {
  Eigen::VectorXd thresholds(2), coefficients(3);
  thresholds << -0.6, 1.0;
  coefficients << 0.7, -0.4, 0.2;
  const auto sim = simulate_ordinal(400, 5, thresholds, coefficients, 0.4, 78);
  TrainingData data;
  data.x = sim.x;
  data.category = sim.category;
  data.cluster = sim.cluster;
  data.level_scores = {1, 2, 3};
  for (int s = 0; s < 400; ++s) data.subject_names.push_back(fmt::format("S{}", s));
  data.trial_ids.resize(2000);
  const OrdinalFit full = fit_ordinal(sim.x, sim.category, 3, sim.cluster);
  const LosoResult loso = leave_one_subject_out(sim.x, data, full, PipelineOptions{});
  EXPECT_TRUE(loso.failed_folds.empty());
  EXPECT_GE(loso.exact_refits, 8);   // the folds that measure the one-step error
  EXPECT_LT(loso.exact_refits, 40);  // most folds take the one-step estimate
  // Every fold refitted to convergence, predicted the same way.
  const auto refits = leave_one_cluster_out(sim.x, sim.category, 3, sim.cluster, full);
  int correct = 0;
  for (int g = 0; g < 400; ++g) {
    OrdinalFit fold;
    fold.thresholds = refits[static_cast<std::size_t>(g)].parameters->head(2);
    fold.coefficients = refits[static_cast<std::size_t>(g)].parameters->tail(3);
    for (int i = 5 * g; i < 5 * g + 5; ++i) {
      double probs[3];
      category_probabilities(fold.thresholds, sim.x.row(i).dot(fold.coefficients), probs);
      correct += most_probable(probs, 3) == sim.category[static_cast<std::size_t>(i)];
    }
  }
  EXPECT_EQ(loso.correct, correct);
}

TEST(Pipeline, NoSignificantFeatureIsAnExplicitEmptyResult) {
  const TrainingData data = separated_without_subject_zero();
  PipelineOptions options;
  options.screening_alpha = 1e-300;
  const PipelineResult result = run_pipeline(data, options);
  ASSERT_EQ(result.models.size(), 1u);
  EXPECT_THAT(result.empty_reason,
              ::testing::StartsWith("no feature is significant: the smallest marginal screening p"));
  EXPECT_THAT(result.empty_reason, ::testing::HasSubstr("('x') > --alpha 1e-300"));
  // Ten subjects: the report and the model carry the small-sample caution.
  ASSERT_FALSE(result.warnings.empty());
  EXPECT_THAT(result.warnings.back(), ::testing::HasSubstr("only 10 subjects"));
  const ScoringModel model = model_from_pipeline(result, data, options, "R1", "test");
  EXPECT_THAT(model.training.warnings, ::testing::Contains(::testing::HasSubstr("intercept-only model: no feature")));
  EXPECT_THAT(model.training.warnings, ::testing::Contains(::testing::HasSubstr("SEs are optimistic")));
}

class PipelineOnSimulatedCohort : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const SimulatedCohort cohort = simulate_cohort(400, 40, 3, 4242);
    TrainingOptions training;
    training.scale = 3;
    data_ = std::make_unique<TrainingData>(make_training_data(eti::parse_csv(cohort.features_csv, "f.csv"),
                                                              eti::parse_csv(cohort.ratings_csv, "r.csv"), training));
    result_ = std::make_unique<PipelineResult>(run_pipeline(*data_, PipelineOptions{}));
  }
  static void TearDownTestSuite() {
    result_.reset();
    data_.reset();
  }
  static std::unique_ptr<TrainingData> data_;
  static std::unique_ptr<PipelineResult> result_;
};
std::unique_ptr<TrainingData> PipelineOnSimulatedCohort::data_;
std::unique_ptr<PipelineResult> PipelineOnSimulatedCohort::result_;

TEST_F(PipelineOnSimulatedCohort, FindsTheTrueDriversAndObeysEveryRule) {
  const PipelineResult& r = *result_;
  ASSERT_EQ(r.screening.size(), 17u);
  // The simulated score depends on force, attempts, time, yaw rocking and glottic opening.
  for (const char* driver : {"gum_force_max_N", "trial_time_s", "attempts"}) {
    bool significant = false;
    for (const auto& s : r.screening)
      if (s.feature == driver) significant = s.significant;
    EXPECT_TRUE(significant) << driver;
  }
  // Collinearity: no two kept features correlate above 0.8; every drop names a kept feature.
  for (const auto& d : r.collinear_drops) {
    EXPECT_GT(std::fabs(d.correlation), 0.8);
    EXPECT_NE(std::find(r.kept.begin(), r.kept.end(), d.kept_feature), r.kept.end());
  }
  // Candidates: no interaction of two pieces of one feature, no constant columns.
  for (const Term& t : r.candidates)
    if (t.is_interaction()) {
      EXPECT_FALSE(t.factors[0].feature == t.factors[1].feature && t.factors[0].is_piece() && t.factors[1].is_piece())
          << t.name();
    }
  // Forward selection: every accepted term had p <= 0.05 and the largest chi-square of its step.
  ASSERT_GE(r.models.size(), 2u);
  for (const SelectionStep& step : r.steps) {
    if (step.chosen < 0) continue;
    EXPECT_LE(step.p, 0.05);
    for (const auto& e : step.evaluations)
      if (e.fitted) {
        EXPECT_LE(e.chi2, step.chi2);
      }
  }
  EXPECT_TRUE(r.models.front().terms.empty());  // S starts with the intercept-only model
  for (std::size_t k = 1; k < r.models.size(); ++k) EXPECT_EQ(r.models[k].terms.size(), k);
  // The best model has the highest LOSO accuracy, and beats the intercept-only model on this signal.
  for (const auto& m : r.models) EXPECT_LE(m.correct, r.models[static_cast<std::size_t>(r.best)].correct);
  EXPECT_GT(r.models[static_cast<std::size_t>(r.best)].accuracy, r.models.front().accuracy + 0.05);
}

// A sink that keeps every report, and checks as it goes that each stage starts at 0, counts up and ends at its total.
struct ProgressLog {
  std::vector<PipelineProgress> reports;
  std::vector<std::string> stages;  // in the order they started
  void operator()(const PipelineProgress& p) {
    if (p.done == 0) {
      EXPECT_TRUE(reports.empty() || reports.back().done == reports.back().total) << p.stage;
      stages.push_back(p.stage);
    } else {
      ASSERT_FALSE(reports.empty());
      EXPECT_EQ(p.stage, reports.back().stage);
      EXPECT_GT(p.done, reports.back().done) << p.stage;
      EXPECT_EQ(p.total, reports.back().total) << p.stage;
    }
    EXPECT_LE(p.done, p.total) << p.stage;
    reports.push_back(p);
  }
};

TEST(Pipeline, OneAndTwoThreadsAndAProgressSinkGiveTheSameResultBitForBit) {
  const SimulatedCohort cohort = simulate_cohort(kMinParallelTrials, 400, 3, 4343);  // large enough to run parallel
  TrainingOptions training;
  training.scale = 3;
  const TrainingData data = make_training_data(eti::parse_csv(cohort.features_csv, "f.csv"),
                                               eti::parse_csv(cohort.ratings_csv, "r.csv"), training);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const PipelineResult one = run_pipeline(data, PipelineOptions{});
  omp_set_num_threads(2);
  auto progress = std::make_shared<ProgressLog>();
  PipelineOptions reported;
  reported.progress = [progress](const PipelineProgress& p) { (*progress)(p); };
  const PipelineResult two = run_pipeline(data, reported);
  omp_set_num_threads(threads);
  // The stages as they ran: screening of the 17 features, each selection step over the candidates left, then the
  // cross-validation of every model in S.
  std::vector<std::string> expected_stages = {"screening"};
  for (std::size_t s = 0; s < two.steps.size(); ++s) expected_stages.push_back(fmt::format("selection step {}", s + 1));
  expected_stages.push_back("cross-validation");
  EXPECT_EQ(progress->stages, expected_stages);
  ASSERT_FALSE(progress->reports.empty());
  EXPECT_EQ(progress->reports.front().total, 17);
  EXPECT_EQ(progress->reports.back().unit, "models");
  EXPECT_EQ(progress->reports.back().done, static_cast<int>(two.models.size()));
  for (const PipelineProgress& p : progress->reports)
    if (p.stage == "selection step 2") {
      EXPECT_EQ(p.total, static_cast<int>(two.candidates.size()) - 1);
    }
  ASSERT_EQ(one.models.size(), two.models.size());
  ASSERT_GE(one.models.size(), 3u);
  EXPECT_EQ(one.best, two.best);
  for (std::size_t k = 0; k < one.models.size(); ++k) {
    EXPECT_EQ(one.models[k].terms, two.models[k].terms) << k;
    EXPECT_EQ(one.models[k].correct, two.models[k].correct) << k;
    EXPECT_EQ(one.models[k].fit.parameters(), two.models[k].fit.parameters()) << k;
    EXPECT_EQ(one.models[k].fit.robust_covariance, two.models[k].fit.robust_covariance) << k;
  }
  for (std::size_t s = 0; s < one.steps.size(); ++s)
    for (std::size_t e = 0; e < one.steps[s].evaluations.size(); ++e)
      EXPECT_EQ(one.steps[s].evaluations[e].chi2, two.steps[s].evaluations[e].chi2) << s << " " << e;
}

TEST_F(PipelineOnSimulatedCohort, ModelFileRoundTripsAndScoresTheTrainingDataConsistently) {
  const ScoringModel model = model_from_pipeline(*result_, *data_, PipelineOptions{}, "R1", "test");
  const ScoringModel back = model_from_json(model_to_json(model), "memory");
  ASSERT_EQ(back.terms.size(), model.terms.size());
  for (std::size_t k = 0; k < model.terms.size(); ++k) {
    EXPECT_EQ(back.terms[k].term.name(), model.terms[k].term.name());
    EXPECT_EQ(back.terms[k].coefficient.estimate, model.terms[k].coefficient.estimate);
    EXPECT_EQ(back.terms[k].coefficient.se, model.terms[k].coefficient.se);
  }
  EXPECT_EQ(back.training.trials, 400);
  EXPECT_EQ(back.training.subjects, 40);
  // Scoring the training table reproduces the fitted linear predictor of the chosen fit.
  FeatureTable table;
  table.source = "memory";
  table.trial_ids = data_->trial_ids;
  table.subject_ids.assign(data_->trial_ids.size(), "s");
  table.feature_names = data_->feature_names;
  table.values = data_->x;
  const auto scores = score_trials(model, table);
  const auto& best = result_->models[static_cast<std::size_t>(result_->best)];
  Eigen::MatrixXd design(data_->x.rows(), static_cast<Eigen::Index>(best.terms.size()));
  for (std::size_t k = 0; k < best.terms.size(); ++k)
    design.col(static_cast<Eigen::Index>(k)) =
        term_column(result_->candidates[static_cast<std::size_t>(best.terms[k])], data_->x, data_->feature_names);
  const Eigen::VectorXd eta = design * best.fit.coefficients;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    ASSERT_TRUE(scores[i].scored);
    EXPECT_NEAR(scores[i].linear_predictor, eta[static_cast<Eigen::Index>(i)],
                1e-9 * (1 + std::fabs(eta[static_cast<Eigen::Index>(i)])));
    double total = 0;
    for (double p : scores[i].probabilities) total += p;
    EXPECT_NEAR(total, 1.0, 1e-12);
    EXPECT_TRUE(scores[i].warnings.empty());  // training data lies inside the training range
  }
}
}  // namespace
