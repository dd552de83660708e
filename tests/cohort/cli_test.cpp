// The real `eti cohort` / `eti compare` binary: a run killed with SIGKILL in the middle resumes from the cache and
// writes the same files as an uninterrupted run; nothing of the killed run is left as a finished output.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "eti/cohort/synthetic_cohort.hpp"
#include "eti/common/atomic_file.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace {
namespace fs = std::filesystem;
using eti::test::run_command;
using eti::test::shell_quote;
using ::testing::HasSubstr;

std::string eti_binary() { return std::string(ETI_BINARY_DIR) + "/bin/eti"; }
std::string model() { return std::string(ETI_SOURCE_DIR) + "/models/seed-table-6.2.json"; }

std::string cohort_command(const fs::path& logs, const fs::path& out) {
  return eti_binary() + " cohort " + shell_quote(logs.string()) + " --model " + shell_quote(model()) + " --ratings " +
         shell_quote((logs / "ratings_R1.csv").string()) + " " + shell_quote((logs / "ratings_R2.csv").string()) +
         " -o " + shell_quote(out.string());
}

TEST(EtiCohortCli, KilledRunResumesAndProducesTheSameOutputs) {
  if (!fs::exists(eti_binary())) GTEST_SKIP() << "eti binary not built";
  eti::test::TempDir dir;
  eti::cohort::write_synthetic_cohort(dir / "logs", eti::cohort::SyntheticCohortOptions{});
  const auto clean = run_command(cohort_command(dir / "logs", dir / "clean"));
  ASSERT_EQ(clean.exit_status, 0) << clean.stderr_text;
  EXPECT_THAT(clean.stdout_text, HasSubstr("50 logs (0 from cache, 50 extracted, 0 unreadable), 50 scored"));

  // SIGKILL after 12 logs were extracted and cached (test hook; the kill itself is real).
  const auto killed = run_command("ETI_COHORT_KILL_AFTER=12 " + cohort_command(dir / "logs", dir / "resumed"));
  EXPECT_NE(killed.exit_status, 0);
  EXPECT_FALSE(fs::exists(dir / "resumed" / "run.json"));
  EXPECT_FALSE(fs::exists(dir / "resumed" / "scores.csv"));
  std::size_t cached = 0, temporaries = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir / "resumed")) {
    const std::string name = e.path().filename().string();
    if (name.size() > 4 && name.substr(name.size() - 4) == ".csv") ++cached;
    if (name.find(".tmp") != std::string::npos) ++temporaries;
  }
  EXPECT_GE(cached, 12u);
  EXPECT_LT(cached, 50u);
  EXPECT_EQ(temporaries, 0u);

  const auto resumed = run_command(cohort_command(dir / "logs", dir / "resumed"));
  ASSERT_EQ(resumed.exit_status, 0) << resumed.stderr_text;
  EXPECT_THAT(resumed.stdout_text, HasSubstr(fmt::format("({} from cache", cached)));
  for (const char* f : {"features.csv", "scores.csv", "trainees.csv", "flags.csv", "agreement.csv", "report.html"})
    EXPECT_EQ(eti::read_text_file(dir / "resumed" / f), eti::read_text_file(dir / "clean" / f)) << f;
}

TEST(EtiCompareCli, PrintsMeanSdAndBootstrapP) {
  if (!fs::exists(eti_binary())) GTEST_SKIP() << "eti binary not built";
  eti::test::TempDir dir;
  eti::cohort::write_synthetic_cohort(dir / "logs", eti::cohort::SyntheticCohortOptions{});
  ASSERT_EQ(run_command(cohort_command(dir / "logs", dir / "out") + " --no-report").exit_status, 0);
  const auto r = run_command(eti_binary() + " compare --by condition term preterm --resamples 999 --features " +
                             shell_quote((dir / "out" / "features.csv").string()));
  ASSERT_EQ(r.exit_status, 0) << r.stderr_text;
  EXPECT_THAT(r.stdout_text, HasSubstr("999 resamples"));
  EXPECT_THAT(r.stdout_text, HasSubstr("trial_time_s"));
  const auto bad = run_command(eti_binary() + " compare --by condition term nosuch --features " +
                               shell_quote((dir / "out" / "features.csv").string()));
  EXPECT_EQ(bad.exit_status, 1);
  EXPECT_THAT(bad.stderr_text, HasSubstr("no trial has condition = 'nosuch'"));
}
TEST(EtiCohortCli, RatingsOfOtherTrialsAndFewSubjectsAreWarnedOnTheTerminal) {
  if (!fs::exists(eti_binary())) GTEST_SKIP() << "eti binary not built";
  eti::test::TempDir dir;
  eti::cohort::SyntheticCohortOptions small;
  small.trainees = 3;
  small.trials_per_trainee = 2;
  small.raters = 0;
  eti::cohort::write_synthetic_cohort(dir / "logs", small);
  eti::write_text_atomically(dir / "other.csv",
                             "rater_id,trial_id,score,scale,time_utc,comment\nR1,X-1,2,3,2026-12-25T08:00:00Z,\n");
  const auto r = run_command(eti_binary() + " cohort " + shell_quote((dir / "logs").string()) + " --model " +
                             shell_quote(model()) + " --ratings " + shell_quote((dir / "other.csv").string()) +
                             " --no-report --progress -o " + shell_quote((dir / "out").string()));
  ASSERT_EQ(r.exit_status, 0) << r.stderr_text;
  EXPECT_THAT(r.stderr_text,
              HasSubstr("eti cohort: warning: 1 of 1 rated trials are not in this cohort (ratings ignored): X-1\n"));
  EXPECT_THAT(r.stderr_text, HasSubstr("eti cohort: warning: 6 of 6 trials have no rating: "));
  EXPECT_THAT(r.stderr_text, HasSubstr("eti cohort: 6/6 logs (100%)"));
  const auto compare = run_command(eti_binary() + " compare --by condition term preterm --resamples 99 --features " +
                                   shell_quote((dir / "out" / "features.csv").string()));
  ASSERT_EQ(compare.exit_status, 0) << compare.stderr_text;
  EXPECT_THAT(compare.stderr_text, HasSubstr("eti compare: warning: the condition comparison pairs as few as"));
  EXPECT_THAT(compare.stdout_text, HasSubstr("few subjects"));
}
}  // namespace
