// Long commands say how far they are: `--progress` (or a terminal) gives "done/total unit (share), elapsed, left"
// lines on stderr ending at 100 %; without it and without a terminal stderr stays quiet.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

TEST(Progress, ReplayRecordAndFeaturesReportTheirShareWhenAsked) {
  test::TempDir dir;
  const std::string log = (dir / "trial.h5").string();
  const auto recorded =
      run_command(eti_command("record --scene term-coarse --input synthetic:expert --duration 1.5 "
                              "--threads 1 --progress -o " +
                              shell_quote(log)));
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text;
  EXPECT_THAT(recorded.stderr_text, HasSubstr("eti record: 1.5/1.5 s of trial (100%)"));
  const auto replayed = run_command(eti_command("replay --verify --progress " + shell_quote(log)));
  ASSERT_EQ(replayed.exit_status, 0) << replayed.stderr_text;
  EXPECT_THAT(replayed.stderr_text, HasSubstr("eti replay: 90/90 frames (100%)"));
  EXPECT_THAT(replayed.stderr_text,
              MatchesRegex("(eti replay: [0-9]+/90 frames \\([0-9]+%\\), [^\n]*elapsed[^\n]*\n)+"));
  const auto features = run_command(eti_command("features --progress " + shell_quote(log)));
  ASSERT_EQ(features.exit_status, 0) << features.stderr_text;
  EXPECT_THAT(features.stderr_text, HasSubstr("eti features: 1/1 logs (100%)"));
}

TEST(Progress, NotATerminalAndNotAskedStaysQuiet) {
  test::TempDir dir;
  const std::string log = (dir / "trial.h5").string();
  const auto recorded = run_command(eti_command(
      "record --scene term-coarse --input synthetic:expert --duration 0.5 --threads 1 -o " + shell_quote(log)));
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text;
  EXPECT_EQ(recorded.stderr_text, "");
  const auto replayed = run_command(eti_command("replay --verify " + shell_quote(log)));
  ASSERT_EQ(replayed.exit_status, 0) << replayed.stderr_text;
  EXPECT_EQ(replayed.stderr_text, "");
}
}  // namespace
}  // namespace eti
