// Long commands say how far they are: `--progress` (or a terminal) gives "done/total unit (share), elapsed, left"
// lines on stderr ending at 100 %; without it and without a terminal stderr stays quiet.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>

#include "eti/common/atomic_file.hpp"
#include "eti/scoring/simulate.hpp"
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

TEST(Progress, DemoReportsItsRecordingAndItsReplay) {
  test::TempDir dir;
  const auto demo = run_command(eti_command("demo --scene term-coarse --duration 0.5 --threads 1 --progress -o " +
                                            shell_quote((dir / "demo").string())));
  ASSERT_EQ(demo.exit_status, 0) << demo.stderr_text;
  EXPECT_THAT(demo.stderr_text, HasSubstr("eti demo: record: 0.5/0.5 s of trial (100%)"));
  EXPECT_THAT(demo.stderr_text, HasSubstr("eti demo: replay: 30/30 frames (100%)"));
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
// The last line of `text` that starts with `prefix`: "done" when it reads N/N followed by `unit_and_share`, else the
// line (or "none").
std::string last_count(const std::string& text, const std::string& prefix, const std::string& unit_and_share) {
  std::string last = "none";
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) last = line;
  if (last == "none") return last;
  const std::string counts = last.substr(prefix.size(), last.find(unit_and_share) - prefix.size());
  const std::size_t slash = counts.find('/');
  const bool done = last.find(unit_and_share) != std::string::npos && slash != std::string::npos && slash > 0 &&
                    counts.substr(0, slash) == counts.substr(slash + 1);
  return done ? "done" : last;
}

// eti fit: one line per stage (screening, each forward-selection step, the cross-validation of every model), each
// ending at 100 %; the model is the same bits with and without the lines.
TEST(Progress, FitReportsEveryStageAndFitsTheSameModel) {
  test::TempDir dir;
  const scoring::SimulatedCohort cohort = scoring::simulate_cohort(160, 20, 3, 99);
  write_text_atomically(dir / "f.csv", cohort.features_csv);
  write_text_atomically(dir / "r.csv", cohort.ratings_csv);
  const std::string fit = "fit --features " + shell_quote((dir / "f.csv").string()) + " --ratings " +
                          shell_quote((dir / "r.csv").string()) + " --scale 3 -o ";
  const auto shown = run_command(eti_command(fit + shell_quote((dir / "a.json").string()) + " --progress"));
  ASSERT_EQ(shown.exit_status, 0) << shown.stderr_text;
  const auto quiet = run_command(eti_command(fit + shell_quote((dir / "b.json").string())));
  ASSERT_EQ(quiet.exit_status, 0) << quiet.stderr_text;
  const std::string screened = "eti fit: screening: 17/17 features (100%), ";
  const std::size_t at = shown.stderr_text.find(screened);
  ASSERT_NE(at, std::string::npos) << shown.stderr_text;
  EXPECT_EQ(shown.stderr_text.find(screened, at + 1), std::string::npos) << "the last line is printed once";
  EXPECT_EQ(last_count(shown.stderr_text, "eti fit: selection step 1: ", " candidate terms (100%)"), "done");
  EXPECT_EQ(last_count(shown.stderr_text, "eti fit: cross-validation: ", " models (100%)"), "done");
  EXPECT_THAT(quiet.stderr_text, ::testing::Not(HasSubstr("eti fit:")));
  EXPECT_EQ(read_text_file(dir / "a.json"), read_text_file(dir / "b.json"));
}
}  // namespace
}  // namespace eti
