// The Snakemake workflow (workflow/Snakefile, Debian's snakemake) on a synthetic cohort gives byte-identical
// features and scores to the single-machine `eti cohort` run. Skipped when snakemake or the eti binary is absent.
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

TEST(SnakemakeWorkflow, ShardsAndMergeMatchTheSingleMachineRun) {
  const std::string eti = std::string(ETI_BINARY_DIR) + "/bin/eti";
  if (!fs::exists(eti)) GTEST_SKIP() << "eti binary not built";
  if (run_command("command -v snakemake").exit_status != 0) GTEST_SKIP() << "snakemake not installed";
  eti::test::TempDir dir;
  eti::cohort::SyntheticCohortOptions cohort;
  cohort.trainees = 10;
  cohort.trials_per_trainee = 5;
  eti::cohort::write_synthetic_cohort(dir / "logs", cohort);
  const std::string model = std::string(ETI_SOURCE_DIR) + "/models/seed-table-6.2.json";
  const std::string ratings =
      (dir / "logs" / "ratings_R1.csv").string() + "," + (dir / "logs" / "ratings_R2.csv").string();
  const auto single = run_command(
      eti + " cohort " + shell_quote((dir / "logs").string()) + " --model " + shell_quote(model) + " --ratings " +
      shell_quote((dir / "logs" / "ratings_R1.csv").string()) + " " +
      shell_quote((dir / "logs" / "ratings_R2.csv").string()) + " -o " + shell_quote((dir / "single").string()));
  ASSERT_EQ(single.exit_status, 0) << single.stderr_text;
  const auto workflow = run_command("cd " + shell_quote(dir.path().string()) + " && snakemake --snakefile " +
                                    shell_quote(std::string(ETI_SOURCE_DIR) + "/workflow/Snakefile") +
                                    " --cores 2 --quiet --config eti=" + shell_quote(eti) +
                                    " logs=" + shell_quote((dir / "logs").string()) + " model=" + shell_quote(model) +
                                    " shards=4 out=results ratings=" + shell_quote(ratings));
  ASSERT_EQ(workflow.exit_status, 0) << workflow.stdout_text << workflow.stderr_text;
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(fs::exists(dir / "results" / "shards" / std::to_string(i) / "shard.json"));
  for (const char* f : {"features.csv", "scores.csv", "trainees.csv", "flags.csv", "agreement.csv"})
    EXPECT_EQ(eti::read_text_file(dir / "results" / "cohort" / f), eti::read_text_file(dir / "single" / f)) << f;
}
}  // namespace
