// The real `eti fit` / `eti score` on files: outputs, exit status, one-line errors, no half-written model.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "eti/common/atomic_file.hpp"
#include "eti/common/csv.hpp"
#include "eti/scoring/model.hpp"
#include "eti/scoring/simulate.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace {
using eti::test::run_command;
using eti::test::shell_quote;
using ::testing::HasSubstr;

std::string eti_binary() { return std::string(ETI_BINARY_DIR) + "/bin/eti"; }

// Writes a simulated cohort as f.csv and r.csv into `dir`; returns `eti fit` on them with the report in report.md
// and the model in m.json.
std::string fit_command(const eti::test::TempDir& dir, const eti::scoring::SimulatedCohort& cohort) {
  eti::write_text_atomically(dir / "f.csv", cohort.features_csv);
  eti::write_text_atomically(dir / "r.csv", cohort.ratings_csv);
  return eti_binary() + " fit --features " + shell_quote((dir / "f.csv").string()) + " --ratings " +
         shell_quote((dir / "r.csv").string()) + " --scale 3 --report " + shell_quote((dir / "report.md").string()) +
         " -o " + shell_quote((dir / "m.json").string());
}

TEST(EtiFitCli, FitsReportsScoresAndRejectsBadInputWithoutWritingAModel) {
  if (!std::filesystem::exists(eti_binary())) GTEST_SKIP() << "eti binary not built";
  eti::test::TempDir dir;
  const auto cohort = eti::scoring::simulate_cohort(160, 20, 3, 99);
  const auto ok = run_command(fit_command(dir, cohort));
  ASSERT_EQ(ok.exit_status, 0) << ok.stderr_text;
  const eti::scoring::ScoringModel model = eti::scoring::load_model(dir / "m.json");
  EXPECT_EQ(model.training.trials, 160);
  EXPECT_EQ(model.training.subjects, 20);
  const std::string report = eti::read_text_file(dir / "report.md");
  for (const char* section :
       {"## 1. Marginal screening", "## 3. Classification tree", "## 5. Forward selection",
        "## 6. Leave-one-subject-out", "## 7. Final model", "![classification tree](report-tree.png)"})
    EXPECT_THAT(report, HasSubstr(section));
  EXPECT_EQ(eti::read_text_file(dir / "report-tree.png").substr(1, 3), "PNG");

  const auto scored =
      run_command(eti_binary() + " score --model " + shell_quote((dir / "m.json").string()) + " " +
                  shell_quote((dir / "f.csv").string()) + " -o " + shell_quote((dir / "s.csv").string()));
  ASSERT_EQ(scored.exit_status, 0) << scored.stderr_text;
  const std::string scores = eti::read_text_file(dir / "s.csv");
  EXPECT_EQ(std::count(scores.begin(), scores.end(), '\n'), 161);
  EXPECT_THAT(scores, HasSubstr("p_score_1,p_score_2,p_score_3,linear_predictor,contribution: "));

  // A score outside the scale: exit 1, one line naming the row, and the existing model file is untouched.
  eti::write_text_atomically(dir / "bad.csv", cohort.ratings_csv.substr(0, cohort.ratings_csv.find('\n') + 1) +
                                                  "R1,T00001,9,3,2026-01-01T00:00:00Z,\n" +
                                                  cohort.ratings_csv.substr(cohort.ratings_csv.find("T00002") - 3));
  const std::string before = eti::read_text_file(dir / "m.json");
  const auto failed =
      run_command(eti_binary() + " fit --features " + shell_quote((dir / "f.csv").string()) + " --ratings " +
                  shell_quote((dir / "bad.csv").string()) + " --scale 3 -o " + shell_quote((dir / "m.json").string()));
  EXPECT_EQ(failed.exit_status, 1);
  EXPECT_THAT(failed.stderr_text, HasSubstr("row 2: score '9' is outside the scale 1..3"));
  EXPECT_EQ(std::count(failed.stderr_text.begin(), failed.stderr_text.end(), '\n'), 1);
  EXPECT_EQ(eti::read_text_file(dir / "m.json"), before);
  const auto no_model = run_command(eti_binary() + " fit --features " + shell_quote((dir / "f.csv").string()) +
                                    " --ratings " + shell_quote((dir / "bad.csv").string()) + " --scale 3 -o " +
                                    shell_quote((dir / "new.json").string()));
  EXPECT_EQ(no_model.exit_status, 1);
  EXPECT_FALSE(std::filesystem::exists(dir / "new.json"));
}

TEST(EtiFitCli, NoSignificantFeatureExitsOneWithTheReasonUnlessAllowEmpty) {
  if (!std::filesystem::exists(eti_binary())) GTEST_SKIP() << "eti binary not built";
  eti::test::TempDir dir;
  const std::string fit = fit_command(dir, eti::scoring::simulate_cohort(81, 20, 3, 81)) + " --alpha 1e-300";
  const auto refused = run_command(fit);
  EXPECT_EQ(refused.exit_status, 1);
  EXPECT_THAT(refused.stderr_text,
              HasSubstr("eti: error: no feature is significant: the smallest marginal screening p"));
  EXPECT_THAT(refused.stderr_text, HasSubstr("not written (--allow-empty writes the intercept-only model)"));
  EXPECT_THAT(refused.stderr_text, HasSubstr("eti: warning: only 20 subjects"));
  EXPECT_FALSE(std::filesystem::exists(dir / "m.json"));
  EXPECT_THAT(eti::read_text_file(dir / "report.md"),
              HasSubstr("- **no model with terms**: no feature is significant: the smallest marginal screening p"));

  const auto allowed = run_command(fit + " --allow-empty");
  ASSERT_EQ(allowed.exit_status, 0) << allowed.stderr_text;
  const eti::scoring::ScoringModel model = eti::scoring::load_model(dir / "m.json");
  EXPECT_TRUE(model.terms.empty());
  EXPECT_THAT(model.training.warnings,
              ::testing::Contains(HasSubstr("intercept-only model: no feature is significant")));
  EXPECT_THAT(model.training.warnings, ::testing::Contains(HasSubstr("SEs are optimistic")));
  EXPECT_THAT(eti::read_text_file(dir / "report.md"),
              HasSubstr("the intercept-only model was written (--allow-empty)"));
}

TEST(EtiFitCli, FailedFoldsOfADeepTreeAreCountedAndReportedNotFatal) {
  if (!std::filesystem::exists(eti_binary())) GTEST_SKIP() << "eti binary not built";
  eti::test::TempDir dir;
  // Leaves of one trial give pieces that separate the scores once a subject is left out; on this cohort the Newton
  // polish of one model's full-data start for LOSO does not converge either.
  const auto fit =
      run_command(fit_command(dir, eti::scoring::simulate_cohort(81, 20, 3, 23)) + " --minsplit 2 --minbucket 1");
  ASSERT_EQ(fit.exit_status, 0) << fit.stderr_text;
  EXPECT_THAT(fit.stderr_text, HasSubstr(" LOSO folds failed, their "));
  EXPECT_THAT(fit.stderr_text, HasSubstr("trials count as wrong (first: subject S"));
  const std::string report = eti::read_text_file(dir / "report.md");
  EXPECT_THAT(report, HasSubstr("Failed folds (their trials count as wrong predictions):"));
  EXPECT_THAT(report,
              ::testing::ContainsRegex("- model [0-9]+ \\([0-9]+ terms?\\), subject `S[0-9]+` \\([0-9]+ trials\\): "));
  EXPECT_EQ(eti::scoring::load_model(dir / "m.json").training.trials, 81);
}

TEST(EtiFitCli, SmallSampleCorrectionIsNamedInTheModelAndUnknownReferencesAreUsageErrors) {
  if (!std::filesystem::exists(eti_binary())) GTEST_SKIP() << "eti binary not built";
  eti::test::TempDir dir;
  const std::string fit = fit_command(dir, eti::scoring::simulate_cohort(160, 20, 3, 99));
  const auto corrected = run_command(fit + " --covariance CR1 --reference t");
  ASSERT_EQ(corrected.exit_status, 0) << corrected.stderr_text;
  const eti::scoring::ScoringModel model = eti::scoring::load_model(dir / "m.json");
  EXPECT_EQ(model.training.covariance, "CR1");
  EXPECT_EQ(model.training.reference, "t(19)");
  EXPECT_THAT(model.training.warnings,
              ::testing::Contains(HasSubstr("only 20 subjects: SEs use the small-sample correction CR1 with a t")));
  const auto unknown = run_command(fit + " --reference z");
  EXPECT_EQ(unknown.exit_status, 2);
  EXPECT_THAT(unknown.stderr_text, HasSubstr("--reference: z not in {normal,t}"));
}
}  // namespace

namespace {
// How often `part` occurs in `text`.
int occurrences(const std::string& text, const std::string& part) {
  int count = 0;
  for (std::size_t at = 0; (at = text.find(part, at)) != std::string::npos; at += part.size()) ++count;
  return count;
}
}  // namespace

TEST(EtiScoreCli, WritesTheOutcomeBesideTheScoreAndWarnsOncePerTrialNotInTheTrachea) {
  if (!std::filesystem::exists(eti_binary())) GTEST_SKIP() << "eti binary not built";
  eti::test::TempDir dir;
  // The same expert-like features (seed model: score 3) with every outcome, one trial not scored (force NA).
  eti::write_text_atomically(dir / "f.csv",
                             "trial_id,subject_id,outcome,gum_force_max_N,attempts,glottic_open_max_pct,"
                             "yaw_rocking_deg,head_angle_deg,trial_time_s\n"
                             "in,s,trachea,2,1,80,2,25,12\n"
                             "eso,s,esophagus,2,1,80,2,25,12\n"
                             "none,s,none,2,1,80,2,25,12\n"
                             "abort,s,aborted,2,1,80,2,25,12\n"
                             "unknown,s,,2,1,80,2,25,12\n"
                             "unscored,s,esophagus,NA,1,80,2,25,12\n");
  const std::string score = eti_binary() + " score --model " + std::string(ETI_SOURCE_DIR) +
                            "/models/seed-table-6.2.json " + shell_quote((dir / "f.csv").string());
  const auto run = run_command(score + " -o " + shell_quote((dir / "s.csv").string()));
  ASSERT_EQ(run.exit_status, 0) << run.stderr_text;
  const eti::CsvTable scores = eti::read_csv_file(dir / "s.csv");
  ASSERT_EQ(scores.rows.size(), 6u);
  EXPECT_EQ(scores.header[3], "outcome");
  const std::vector<std::pair<std::string, std::string>> expected = {
      {"3", "trachea"}, {"3", "esophagus"}, {"3", "none"}, {"3", "aborted"}, {"3", "NA"}, {"NA", "esophagus"}};
  for (std::size_t r = 0; r < expected.size(); ++r) {
    EXPECT_EQ(scores.rows[r][scores.column("predicted_score")], expected[r].first) << r;
    EXPECT_EQ(scores.rows[r][scores.column("outcome")], expected[r].second) << r;
  }
  EXPECT_THAT(scores.rows[2][scores.column("explanation")],
              ::testing::StartsWith("Tube not in the trachea (outcome none: the trial ended with the tube in neither "
                                    "the trachea nor the esophagus); the score does not see the outcome. "));
  // One warning per scored trial not in the trachea, then the count; none for the trachea or the unscored trial.
  const std::string& err = run.stderr_text;
  EXPECT_EQ(occurrences(err, "the score does not see the outcome."), 4) << err;
  EXPECT_THAT(err, HasSubstr("eti: warning: trial 'eso' scored 3: Tube not in the trachea (outcome esophagus: the "
                             "tube ended in the esophagus); the score does not see the outcome.\n"));
  EXPECT_THAT(err, HasSubstr("eti: warning: trial 'abort' scored 3: Tube not in the trachea (outcome aborted: the "
                             "trial was aborted); the score does not see the outcome.\n"));
  EXPECT_THAT(err, HasSubstr("eti: warning: trial 'unknown' scored 3: Tube not known to be in the trachea (outcome "
                             "unknown: the features give no outcome); the score does not see the outcome.\n"));
  EXPECT_THAT(err, HasSubstr("eti: warning: trial 'none' scored 3: Tube not in the trachea (outcome none"));
  EXPECT_EQ(occurrences(err, "trial 'in'"), 0) << err;
  EXPECT_EQ(occurrences(err, "trial 'unscored' scored"), 0) << err;
  EXPECT_THAT(err, HasSubstr("eti: warning: 4 scored trial(s) with the tube not known to be in the trachea; their "
                             "scores do not see the outcome\n"));
  const auto quiet = run_command(score + " -q -o " + shell_quote((dir / "q.csv").string()));
  ASSERT_EQ(quiet.exit_status, 0);
  EXPECT_EQ(quiet.stderr_text, "");
  EXPECT_EQ(eti::read_text_file(dir / "q.csv"), eti::read_text_file(dir / "s.csv"));

  // An outcome the trial-log schema does not declare: exit 1, one line naming the file and the row.
  eti::write_text_atomically(dir / "bad.csv",
                             "trial_id,subject_id,outcome,gum_force_max_N,attempts,glottic_open_max_pct,"
                             "yaw_rocking_deg,head_angle_deg,trial_time_s\nx,s,in trachea,2,1,80,2,25,12\n");
  const auto bad = run_command(eti_binary() + " score --model " + std::string(ETI_SOURCE_DIR) +
                               "/models/seed-table-6.2.json " + shell_quote((dir / "bad.csv").string()));
  EXPECT_EQ(bad.exit_status, 1);
  EXPECT_EQ(bad.stderr_text, "eti: error: " + (dir / "bad.csv").string() +
                                 ": row 2, column 'outcome': 'in trachea' is not an outcome: one of none, trachea, "
                                 "esophagus, aborted, or NA\n");
}
