// `eti bench realism` through the real binary: one expert trial on term-coarse (the seed's condition (2)) gives the
// 16-row table with its named columns, the outcome and score table, and writes the markdown it prints and the plot;
// unknown scenes and presets, a bad K and a repeated name are usage errors (status 2) before anything is recorded.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "eti/common/atomic_file.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

TEST(BenchRealism, OneExpertTrialOnTermCoarseGivesTheSixteenRowTable) {
  // A whole expert trial of the 2 mm scene: about 10 s in Release, past the sanitizer pass's 900-s limit there.
  if (kSanitized) GTEST_SKIP() << "a recorded expert trial is too slow under the sanitizers";
  test::TempDir dir;
  const std::string markdown = (dir / "realism.md").string(), plot = (dir / "realism.svg").string();
  const auto result =
      run_command(eti_command("bench realism --scenes term-coarse --presets expert --trials 1 "
                              "--threads 1 --workers 1 -o " +
                              shell_quote(markdown) + " --plot " + shell_quote(plot)));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  const std::string& text = result.stdout_text;
  EXPECT_NE(text.find("## term-coarse: seed condition (2)"), std::string::npos) << text;
  EXPECT_NE(text.find("| feature | unit | seed mean ± SD (table 5.5, line) | expert mean ± SD | n | z | z within ±1 "
                      "| SD ratio | SD ratio in 0.5-2 | intermediate mean | novice mean |"),
            std::string::npos)
      << text;
  std::istringstream lines(text);
  int rows = 0;
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("| `", 0) == 0) {
      ++rows;
      EXPECT_TRUE(line.find("| pass |") != std::string::npos || line.find("| miss |") != std::string::npos) << line;
    }
  EXPECT_EQ(rows, 16) << text;
  EXPECT_NE(text.find("| `attempts` | 1 | 1 ± 0 (856) |"), std::string::npos) << text;
  EXPECT_NE(text.find("| `glottic_open_mean_pct` | % | 62.3 ± 13.21 (859) |"), std::string::npos) << text;
  EXPECT_NE(text.find("| preset | trials | trachea | esophagus | none | aborted | score 1 | score 2 | score 3 | not "
                      "scored |"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("| expert | 1 |"), std::string::npos) << text;
  EXPECT_NE(result.stderr_text.find("[1/1] term-coarse expert seed 1: "), std::string::npos) << result.stderr_text;
  EXPECT_EQ(read_text_file(markdown), text);
  const std::string svg = read_text_file(plot);
  EXPECT_EQ(svg.rfind("<svg", 0), 0U);
  EXPECT_NE(svg.find("glottic_open_mean_pct (%)"), std::string::npos);
}

TEST(BenchRealism, BadScenesPresetsAndCountsAreUsageErrors) {
  for (const std::string arguments : {"--scenes term-default,nowhere", "--presets expert,master", "--trials 0",
                                      "--trials x", "--scenes term-default,term-default", "--workers 0"}) {
    const auto result = run_command(eti_command("bench realism " + arguments));
    EXPECT_EQ(result.exit_status, 2) << arguments << "\n" << result.stderr_text;
    EXPECT_EQ(result.stdout_text, "") << arguments;
    EXPECT_EQ(result.stderr_text.find("trials ("), std::string::npos) << arguments << ": recording started";
  }
}
}  // namespace
}  // namespace eti
