// The outcome beside the score (data-schema/scores-v1.md): read from the features CSV as the trial-log schema declares
// it, unseen by the seed model, written beside the score and named in the explanation of every trial whose tube is
// not known to be in the trachea.
#include "eti/scoring/outcome.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/scoring/score.hpp"

namespace {
using namespace eti::scoring;
using eti::schema::Outcome;
using ::testing::HasSubstr;
using ::testing::StartsWith;

// Six trials with the same features (an expert-like trial: 12 s, one attempt, 80 % glottic view) and every outcome.
const char* kFeatures =
    "trial_id,subject_id,outcome,gum_force_max_N,attempts,glottic_open_max_pct,yaw_rocking_deg,head_angle_deg,"
    "trial_time_s\n"
    "in,s,trachea,2,1,80,2,25,12\n"
    "eso,s,esophagus,2,1,80,2,25,12\n"
    "none,s,none,2,1,80,2,25,12\n"
    "abort,s,aborted,2,1,80,2,25,12\n"
    "empty,s,,2,1,80,2,25,12\n"
    "na,s,NA,2,1,80,2,25,12\n";

ScoringModel seed_model() { return load_model(std::string(ETI_SOURCE_DIR) + "/models/seed-table-6.2.json"); }

std::vector<TrialScore> seed_scores(const std::string& csv) {
  const ScoringModel model = seed_model();
  return score_trials(model, read_feature_table(eti::parse_csv(csv, "f.csv"), model_feature_names(model)));
}

std::string error_of(const std::string& csv) {
  try {
    read_feature_table(eti::parse_csv(csv, "f.csv"), {"attempts"});
  } catch (const eti::Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(Outcome, EveryOutcomeTheSchemaDeclaresIsReadAndEmptyOrNaIsUnknown) {
  std::set<std::string> names;
  const nlohmann::json schema = nlohmann::json::parse(eti::schema::embedded_text("trial-log-v1.json"));
  for (const auto& [code, name] : schema.at("enums").at("outcome").items()) {
    const TrialOutcome outcome = parse_outcome(name.get<std::string>());
    ASSERT_TRUE(outcome.has_value()) << name;
    EXPECT_EQ(eti::schema::code(*outcome), std::stoi(code));
    EXPECT_EQ(outcome_text(outcome), name.get<std::string>());
    EXPECT_EQ(in_trachea(outcome), name == "trachea");
    EXPECT_EQ(outcome_caveat(outcome).empty(), name == "trachea") << name;
    names.insert(name.get<std::string>());
  }
  EXPECT_EQ(names.size(), 4u);
  EXPECT_FALSE(parse_outcome("").has_value());
  EXPECT_FALSE(parse_outcome("NA").has_value());
  EXPECT_EQ(outcome_text(std::nullopt), "NA");
  EXPECT_FALSE(in_trachea(std::nullopt));
}

TEST(Outcome, AnUndeclaredOutcomeIsOneLineNamingFileRowAndTheDeclaredOutcomes) {
  EXPECT_EQ(error_of("trial_id,subject_id,outcome,attempts\nt1,s1,trachea,1\nt2,s1,Trachea,1\n"),
            "f.csv: row 3, column 'outcome': 'Trachea' is not an outcome: one of none, trachea, esophagus, aborted, or "
            "NA");
  EXPECT_THAT(error_of("trial_id,subject_id,outcome,attempts\nt1,s1,intubated,1\n"),
              HasSubstr("row 2, column 'outcome': 'intubated' is not an outcome"));
}

TEST(Outcome, TheTableHoldsEachRowsOutcomeAndUnknownWithoutTheColumn) {
  const FeatureTable with = read_feature_table(eti::parse_csv(kFeatures, "f.csv"), {"attempts"});
  EXPECT_EQ(with.outcomes, (std::vector<TrialOutcome>{Outcome::trachea, Outcome::esophagus, Outcome::none,
                                                      Outcome::aborted, std::nullopt, std::nullopt}));
  const FeatureTable without =
      read_feature_table(eti::parse_csv("trial_id,subject_id,attempts\nt1,s1,1\nt2,s1,2\n", "g.csv"), {"attempts"});
  EXPECT_EQ(without.outcomes, (std::vector<TrialOutcome>{std::nullopt, std::nullopt}));
}

TEST(Outcome, TheSeedModelDoesNotSeeTheOutcomeEveryTrialScoresThree) {
  const std::vector<TrialScore> scores = seed_scores(kFeatures);
  ASSERT_EQ(scores.size(), 6u);
  // The published coefficients (table 6.2): 0.733 force + 4.055 attempts - 0.035 glottic + 0.426 time (< 24 s).
  const double eta = 0.733 * 2 + 4.055 * 1 - 0.035 * 80 + 0.426 * 12;
  EXPECT_NEAR(eta, 7.833, 1e-12);
  for (const TrialScore& s : scores) {
    ASSERT_TRUE(s.scored) << s.trial_id;
    EXPECT_NEAR(s.linear_predictor, eta, 1e-12) << s.trial_id;
    EXPECT_EQ(s.predicted_score, 3) << s.trial_id;
    EXPECT_NEAR(s.probabilities[2], 1 - 1 / (1 + std::exp(11.496 - eta)), 1e-12) << s.trial_id;
    EXPECT_EQ(s.probabilities, scores[0].probabilities) << s.trial_id;
  }
}

TEST(Outcome, TheExplanationOfEveryTrialNotInTheTracheaSaysSoFirst) {
  const std::vector<TrialScore> scores = seed_scores(kFeatures);
  const std::string terms =
      "A trial time of 12 s cost the most: 5.11 on the logit scale, toward a lower score (term "
      "trial_time_s*I(trial_time_s<24)). Then laryngoscopy attempts of 1 cost 4.05; the best glottic opening of 80 % "
      "gained 2.8.";
  EXPECT_EQ(scores[0].explanation, terms);
  EXPECT_EQ(scores[1].explanation,
            "Tube not in the trachea (outcome esophagus: the tube ended in the esophagus); the score does not see the "
            "outcome. " +
                terms);
  EXPECT_EQ(scores[2].explanation,
            "Tube not in the trachea (outcome none: the trial ended with the tube in neither the trachea nor the "
            "esophagus); the score does not see the outcome. " +
                terms);
  EXPECT_EQ(
      scores[3].explanation,
      "Tube not in the trachea (outcome aborted: the trial was aborted); the score does not see the outcome. " + terms);
  for (std::size_t unknown : {4u, 5u})
    EXPECT_EQ(scores[unknown].explanation,
              "Tube not known to be in the trachea (outcome unknown: the features give no outcome); the score does not "
              "see the outcome. " +
                  terms);
}

TEST(Outcome, TheScoresCsvCarriesTheOutcomeBesideTheScore) {
  const std::string csv = scores_to_csv(seed_model(), seed_scores(kFeatures));
  const eti::CsvTable table = eti::parse_csv(csv, "scores.csv");
  ASSERT_EQ(table.header.size(), 4u + 3u + 1u + 14u + 2u);
  EXPECT_EQ(table.header[2], "predicted_score");
  EXPECT_EQ(table.header[3], "outcome");
  EXPECT_EQ(table.header[4], "p_score_1");
  const std::vector<std::string> expected = {"trachea", "esophagus", "none", "aborted", "NA", "NA"};
  ASSERT_EQ(table.rows.size(), expected.size());
  for (std::size_t r = 0; r < expected.size(); ++r) {
    EXPECT_EQ(table.rows[r][table.column("predicted_score")], "3") << r;
    EXPECT_EQ(table.rows[r][table.column("outcome")], expected[r]) << r;
    EXPECT_EQ(table.rows[r][table.column("explanation")].starts_with("Tube not"), r != 0) << r;
  }
  // A trial that is not scored keeps its outcome, with no explanation.
  const std::string na = scores_to_csv(
      seed_model(), seed_scores("trial_id,subject_id,outcome,gum_force_max_N,attempts,glottic_open_max_pct,"
                                "yaw_rocking_deg,head_angle_deg,trial_time_s\nx,s,esophagus,NA,1,80,2,25,12\n"));
  const eti::CsvTable unscored = eti::parse_csv(na, "scores.csv");
  EXPECT_EQ(unscored.rows[0][unscored.column("predicted_score")], "NA");
  EXPECT_EQ(unscored.rows[0][unscored.column("outcome")], "esophagus");
  EXPECT_EQ(unscored.rows[0][unscored.column("explanation")], "");
  EXPECT_THAT(unscored.rows[0][unscored.column("warnings")], StartsWith("gum_force_max_N is NA: not scored"));
}
}  // namespace
