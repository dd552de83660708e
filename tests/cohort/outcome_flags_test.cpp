// A cohort never presents a trial whose tube is not in the trachea as a competent one without saying so: the outcome
// beside the score in scores.csv, one flag per outcome other than trachea, the explanation, and the report's trial
// table (data-schema/cohort-outputs-v1.md, "Outcome flags").
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "eti/cohort/outputs.hpp"
#include "eti/cohort/report.hpp"
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"

namespace {
using eti::features::Feature;
using ::testing::HasSubstr;
using ::testing::Not;

const std::string kModel = std::string(ETI_SOURCE_DIR) + "/models/seed-table-6.2.json";

// An expert-like trial (the seed model scores it 3) of trainee S01 with the given outcome.
eti::features::FeatureRow trial(const std::string& id, const std::string& outcome) {
  eti::features::FeatureRow row;
  row.source = "cohort/" + id + ".h5";
  row.trial_id = id;
  row.subject_id = "S01";
  row.session_id = "1";
  row.condition = "term";
  row.outcome = outcome;
  for (std::size_t f = 0; f < eti::features::kFeatureCount; ++f) row.values[f] = 1.0;
  row[Feature::gum_force_max_N] = 2.0;
  row[Feature::attempts] = 1.0;
  row[Feature::glottic_open_max_pct] = 80.0;
  row[Feature::yaw_rocking_deg] = 2.0;
  row[Feature::head_angle_deg] = 25.0;
  row[Feature::trial_time_s] = 12.0;
  return row;
}

std::vector<eti::features::FeatureRow> every_outcome() {
  std::vector<eti::features::FeatureRow> rows = {trial("T1", "trachea"), trial("T2", "esophagus"),
                                                 trial("T3", "none"),    trial("T4", "aborted"),
                                                 trial("T5", ""),        trial("T6", "esophagus")};
  rows[5][Feature::gum_force_max_N] = std::nullopt;  // not scored
  return rows;
}

eti::cohort::CohortAnalysis analyse(const std::vector<eti::features::FeatureRow>& rows) {
  return eti::cohort::analyse_cohort(rows, eti::scoring::load_model(kModel), {}, 10.0, std::nullopt);
}

// The flags of one trial as "kind: detail".
std::vector<std::string> flags_of(const eti::cohort::CohortAnalysis& analysis, const std::string& trial_id) {
  std::vector<std::string> flags;
  for (const auto& f : analysis.flags)
    if (f.trial_id == trial_id) flags.push_back(f.kind + ": " + f.detail);
  return flags;
}

TEST(OutcomeFlags, EveryTrialNotInTheTracheaHasTheFlagOfItsOutcome) {
  const auto analysis = analyse(every_outcome());
  EXPECT_EQ(flags_of(analysis, "T1"), std::vector<std::string>{});
  EXPECT_EQ(flags_of(analysis, "T2"), std::vector<std::string>{"esophageal_placement: Tube not in the trachea "
                                                               "(outcome esophagus: the tube ended in the esophagus); "
                                                               "the score does not see the outcome. Scored 3."});
  EXPECT_EQ(flags_of(analysis, "T3"),
            std::vector<std::string>{"tube_not_placed: Tube not in the trachea (outcome none: the trial ended with "
                                     "the tube in neither the trachea nor the esophagus); the score does not see the "
                                     "outcome. Scored 3."});
  EXPECT_EQ(flags_of(analysis, "T4"),
            std::vector<std::string>{"trial_aborted: Tube not in the trachea (outcome aborted: the trial was "
                                     "aborted); the score does not see the outcome. Scored 3."});
  EXPECT_EQ(flags_of(analysis, "T5"),
            std::vector<std::string>{"outcome_unknown: Tube not known to be in the trachea (outcome unknown: the "
                                     "features give no outcome); the score does not see the outcome. Scored 3."});
  EXPECT_EQ(flags_of(analysis, "T6"),
            (std::vector<std::string>{"esophageal_placement: Tube not in the trachea (outcome esophagus: the tube "
                                      "ended in the esophagus); the score does not see the outcome. Not scored.",
                                      "not_scored: gum_force_max_N is NA: not scored"}));
  const std::string csv = eti::cohort::flags_csv(analysis);
  EXPECT_THAT(csv, HasSubstr("\nT3,S01,tube_not_placed,Tube not in the trachea (outcome none: "));
}

TEST(OutcomeFlags, ScoresCarryTheOutcomeAndTheExplanationSaysTheScoreDoesNotSeeIt) {
  const auto model = eti::scoring::load_model(kModel);
  const auto analysis = analyse(every_outcome());
  const eti::CsvTable scores = eti::parse_csv(eti::scoring::scores_to_csv(model, analysis.scores), "scores.csv");
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"3", "trachea"}, {"3", "esophagus"}, {"3", "none"}, {"3", "aborted"}, {"3", "NA"}, {"NA", "esophagus"}};
  ASSERT_EQ(scores.rows.size(), expected.size());
  for (std::size_t r = 0; r < expected.size(); ++r) {
    EXPECT_EQ(scores.rows[r][scores.column("predicted_score")], expected[r].first) << r;
    EXPECT_EQ(scores.rows[r][scores.column("outcome")], expected[r].second) << r;
  }
  EXPECT_THAT(analysis.scores[0].explanation, Not(HasSubstr("Tube not")));
  EXPECT_THAT(analysis.scores[3].explanation,
              ::testing::StartsWith(
                  "Tube not in the trachea (outcome aborted: the trial was aborted); the score does not see the "
                  "outcome. A trial time of 12 s "));
  // The trainee's success rate counts the trachea only: 1 of 6.
  ASSERT_EQ(analysis.trainees.size(), 1u);
  EXPECT_EQ(analysis.trainees[0].successes, 1);
  EXPECT_EQ(analysis.trainees[0].scored, 5);
}

TEST(OutcomeFlags, TheReportMarksTheOutcomeBesideEveryScore) {
  const auto model = eti::scoring::load_model(kModel);
  const auto rows = every_outcome();
  const auto analysis = analyse(rows);
  eti::cohort::CohortOptions options;
  options.model = kModel;
  const std::string html = eti::cohort::html_report(rows, model, analysis, options);
  EXPECT_THAT(html, HasSubstr("<tr><td class=\"l\">T1</td><td>3</td><td class=\"l\">trachea</td>"));
  EXPECT_THAT(html, HasSubstr("<tr class=\"not-trachea\"><td class=\"l\">T2</td><td class=\"flag\">3</td><td "
                              "class=\"l flag\">esophagus: tube not in the trachea</td><td class=\"l\">Tube not in the "
                              "trachea (outcome esophagus: the tube ended in the esophagus); the score does not see "
                              "the outcome. A trial time of 12 s"));
  EXPECT_THAT(html, HasSubstr("<td class=\"l\">T3</td><td class=\"flag\">3</td><td class=\"l flag\">none: tube not "
                              "in the trachea</td>"));
  EXPECT_THAT(html, HasSubstr("<td class=\"l\">T4</td><td class=\"flag\">3</td><td class=\"l flag\">aborted: tube "
                              "not in the trachea</td>"));
  EXPECT_THAT(html, HasSubstr("<td class=\"l\">T5</td><td class=\"flag\">3</td><td class=\"l flag\">unknown: tube "
                              "not known to be in the trachea</td>"));
  EXPECT_THAT(html, HasSubstr("<td class=\"l\">T6</td><td class=\"flag\">NA</td><td class=\"l flag\">esophagus: "
                              "tube not in the trachea</td>"));
  EXPECT_THAT(html, HasSubstr("<p id=\"outcome-note\" class=\"flag\">4 of the 5 scored trials did not end with the "
                              "tube in the trachea"));
  EXPECT_THAT(html, HasSubstr("<td class=\"l flag\">tube_not_placed</td>"));

  const std::vector<eti::features::FeatureRow> all_in = {trial("T1", "trachea"), trial("T2", "trachea")};
  const std::string clean = eti::cohort::html_report(all_in, model, analyse(all_in), options);
  EXPECT_THAT(clean, HasSubstr("<p id=\"outcome-note\">Every scored trial ended with the tube in the trachea.</p>"));
  EXPECT_EQ(clean.find("<tr class=\"not-trachea\">"), std::string::npos);
}

TEST(OutcomeFlags, AnOutcomeTheSchemaDoesNotDeclareStopsTheAnalysisNamingTheLogAndTrial) {
  try {
    analyse({trial("T1", "trachea"), trial("T2", "lung")});
    FAIL() << "no error";
  } catch (const eti::Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "cohort/T2.h5: trial 'T2': 'lung' is not an outcome: one of none, trachea, esophagus, aborted, or NA");
  }
}
}  // namespace
