// The real `eti fit` / `eti score` on files: outputs, exit status, one-line errors, no half-written model.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "eti/common/atomic_file.hpp"
#include "eti/scoring/model.hpp"
#include "eti/scoring/simulate.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace {
using eti::test::run_command;
using eti::test::shell_quote;
using ::testing::HasSubstr;

std::string eti_binary() { return std::string(ETI_BINARY_DIR) + "/bin/eti"; }

TEST(EtiFitCli, FitsReportsScoresAndRejectsBadInputWithoutWritingAModel) {
  if (!std::filesystem::exists(eti_binary())) GTEST_SKIP() << "eti binary not built";
  eti::test::TempDir dir;
  const auto cohort = eti::scoring::simulate_cohort(160, 20, 3, 99);
  eti::write_text_atomically(dir / "f.csv", cohort.features_csv);
  eti::write_text_atomically(dir / "r.csv", cohort.ratings_csv);
  const std::string fit = eti_binary() + " fit --features " + shell_quote((dir / "f.csv").string()) + " --ratings " +
                          shell_quote((dir / "r.csv").string()) + " --scale 3 -o " +
                          shell_quote((dir / "m.json").string());
  const auto ok = run_command(fit + " --report " + shell_quote((dir / "report.md").string()));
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
}  // namespace
