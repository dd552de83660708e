// The shipped seed model (table 6.2) applied to hand-computed examples.
#include <gtest/gtest.h>

#include <cmath>

#include "eti/common/csv.hpp"
#include "eti/scoring/score.hpp"

namespace {
using namespace eti::scoring;
double logistic(double z) { return 1 / (1 + std::exp(-z)); }

TEST(SeedModel, HandComputedProbabilities) {
  const ScoringModel model = load_model(std::string(ETI_SOURCE_DIR) + "/models/seed-table-6.2.json");
  ASSERT_EQ(model.terms.size(), 14u);
  EXPECT_EQ(model.training.trials, 81);
  EXPECT_EQ(model.training.subjects, 20);
  EXPECT_DOUBLE_EQ(*model.training.loocv_accuracy, 0.80);
  const std::string csv =
      "trial_id,subject_id,gum_force_max_N,attempts,glottic_open_max_pct,yaw_rocking_deg,head_angle_deg,trial_time_s\n"
      "A,s,5,1,60,3,20,30\n"
      "B,s,3,2,50,6,10,20\n"
      "C,s,2,1,80,2,25,40\n";
  const FeatureTable table = read_feature_table(eti::parse_csv(csv, "hand.csv"), model_feature_names(model));
  const auto scores = score_trials(model, table);
  // A: force 5, attempts 1, glottic 60, yaw rocking 3 (< 4.6), head angle 20 (>= 18), time 30 (24..36):
  //    0.733*5 + 4.055*1 - 0.035*60 + 0.593*30 - 0.029*30*5 = 19.06
  // B: force 3, attempts 2, glottic 50, yaw rocking 6 (>= 4.6), head angle 10 (< 18), time 20 (< 24):
  //    0.733*3 + 4.055*2 - 0.035*50 + 0.668*6 - 0.101*10 + 0.426*20 - 0.027*6*20 + 0.004*10*50 = 18.837
  // C: force 2, attempts 1, glottic 80, yaw rocking 2, head angle 25, time 40 (>= 36):
  //    0.733*2 + 4.055 - 0.035*80 + 0.188*40 + 0.023*40*2 = 12.081
  const double eta[3] = {
      0.733 * 5 + 4.055 - 0.035 * 60 + 0.593 * 30 - 0.029 * 30 * 5,
      0.733 * 3 + 4.055 * 2 - 0.035 * 50 + 0.668 * 6 - 0.101 * 10 + 0.426 * 20 - 0.027 * 6 * 20 + 0.004 * 10 * 50,
      0.733 * 2 + 4.055 - 0.035 * 80 + 0.188 * 40 + 0.023 * 40 * 2};
  EXPECT_NEAR(eta[0], 19.06, 1e-12);
  EXPECT_NEAR(eta[1], 18.837, 1e-12);
  EXPECT_NEAR(eta[2], 12.081, 1e-12);
  const int expected_score[3] = {1, 1, 2};
  for (int t = 0; t < 3; ++t) {
    const TrialScore& s = scores[static_cast<std::size_t>(t)];
    ASSERT_TRUE(s.scored);
    EXPECT_NEAR(s.linear_predictor, eta[t], 1e-12);
    const double le1 = logistic(-16.313 + eta[t]), le2 = logistic(-11.496 + eta[t]);
    EXPECT_NEAR(s.probabilities[0], le1, 1e-12) << t;
    EXPECT_NEAR(s.probabilities[1], le2 - le1, 1e-12) << t;
    EXPECT_NEAR(s.probabilities[2], 1 - le2, 1e-12) << t;
    EXPECT_EQ(s.predicted_score, expected_score[t]) << t;
  }
  // C by hand to 4 decimals: P(score <= 1) = 1/(1+e^4.232) = 0.0143, P(score <= 2) = 1/(1+e^-0.585) = 0.6422.
  EXPECT_NEAR(scores[2].probabilities[0], 0.0143, 5e-5);
  EXPECT_NEAR(scores[2].probabilities[1], 0.6422 - 0.0143, 1e-4);
  // The explanation names the largest contribution (time 40 s: 0.188 * 40 = 7.52 on the logit).
  EXPECT_NE(scores[2].explanation.find("A trial time of 40 s cost the most: 7.52 on the logit scale, toward a lower "
                                       "score (term trial_time_s*I(trial_time_s>=36))."),
            std::string::npos)
      << scores[2].explanation;
}
}  // namespace
