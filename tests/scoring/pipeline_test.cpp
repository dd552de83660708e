// The pipeline on a simulated cohort, leave-one-subject-out refits against explicit refits, and the model file
// round trip.
#include "eti/scoring/pipeline.hpp"

#include <gtest/gtest.h>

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
    ASSERT_TRUE(fast[static_cast<std::size_t>(g)].has_value()) << g;
    const Eigen::VectorXd diff = *fast[static_cast<std::size_t>(g)] - refit.parameters();
    EXPECT_LT(diff.cwiseAbs().maxCoeff(), 1e-7) << "fold " << g;
  }
}

class PipelineOnSimulatedCohort : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const SimulatedCohort cohort = simulate_cohort(400, 40, 3, 4242);
    TrainingOptions training;
    training.scale = 3;
    data_ = std::make_unique<TrainingData>(
        make_training_data(parse_csv(cohort.features_csv, "f.csv"), parse_csv(cohort.ratings_csv, "r.csv"), training));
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
