// `eti bench report`: the figures table is read from the benchmarks' own output, written atomically, and merged into
// the README between its markers without touching the rest; the README's table holds exactly the declared runs.
// GCC 12 at -O1 with the sanitizers warns falsely inside libstdc++'s regex compiler (std::function members "may be
// used uninitialized"); the warning is not about this file's code.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;
using test::run_command;
using test::shell_quote;

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

std::string read_file(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The value cell of the table row whose figure starts with `figure`.
std::string value_of(const std::string& table, const std::string& figure) {
  std::istringstream lines(table);
  std::string line;
  while (std::getline(lines, line))
    if (line.rfind("| " + figure, 0) == 0) {
      const auto first = line.find(" | ") + 3;
      return line.substr(first, line.find(" | ", first) - first);
    }
  return {};
}

TEST(BenchReport, TheFeaturesAndHapticsRowsCarryTheBenchmarksFigures) {
  test::TempDir dir;
  const fs::path table = dir.path() / "figures.md";
  const auto result = run_command(eti_command("bench report --only features,haptics -o " + shell_quote(table)));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  const std::string text = read_file(table);
  const std::string features = value_of(text, "reading a 60-s trial log");
  const std::string haptics = value_of(text, "live haptic loop");
  std::smatch m;
  ASSERT_TRUE(std::regex_match(features, m, std::regex(R"(([0-9.]+) ms per trial)"))) << text;
  EXPECT_GT(std::stod(m[1]), 0.0);
  EXPECT_LT(std::stod(m[1]), 60.0);  // the features' own target: a 60-s trial in under 60 ms
  ASSERT_TRUE(std::regex_match(haptics, m, std::regex(R"(([0-9.]+) Hz, period p99 ([0-9.]+) ms)"))) << text;
  EXPECT_GT(std::stod(m[1]), kSanitized ? 0.0 : 100.0);  // the sanitizers slow the scene beside the loop
  EXPECT_LT(std::stod(m[1]), 1001.0);                    // the loop runs at most at its 1-kHz period
  EXPECT_GE(std::stod(m[2]), 0.99);
  EXPECT_NE(text.find("`eti bench features`"), std::string::npos);
  EXPECT_NE(result.stderr_text.find("[2/2] features"), std::string::npos) << result.stderr_text;
}

TEST(BenchReport, AnUnknownRunIsAUsageError) {
  const auto result = run_command(eti_command("bench report --only features,nosuch"));
  EXPECT_EQ(result.exit_status, 2);
  EXPECT_NE(result.stderr_text.find("nosuch"), std::string::npos) << result.stderr_text;
}

TEST(BenchReport, AReadmeUpdateReplacesOnlyTheMeasuredRows) {
  test::TempDir dir;
  const fs::path readme = dir.path() / "README.md";
  const std::string before = "# title\n\ntext before\n\n<!-- eti bench report: begin -->\n";
  const std::string after = "<!-- eti bench report: end -->\n\ntext after\n";
  const std::string kept =
      "| term-default scene with saliva, ms/frame at 1 / 2 threads | 1 / 2 | `eti bench scene --frames 60` | old |";
  std::ofstream(readme) << before << "| figure | value | command | measured |\n|---|---|---|---|\n"
                        << kept << "\n| reading a 60-s trial log and extracting its features | OLD | `x` | old |\n"
                        << after;
  const auto result = run_command(eti_command("bench report --only features --readme " + shell_quote(readme)));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  const std::string text = read_file(readme);
  EXPECT_EQ(text.rfind(before, 0), 0u) << text;
  EXPECT_TRUE(text.ends_with(after)) << text;
  EXPECT_NE(text.find(kept + "\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("OLD"), std::string::npos) << text;
  EXPECT_TRUE(std::regex_search(text, std::regex(R"(\| [0-9.]+ ms per trial \| `eti bench features` \| 20)"))) << text;
}

TEST(BenchReport, AReadmeWithoutMarkersIsRefusedAndLeftAsItWas) {
  test::TempDir dir;
  const fs::path readme = dir.path() / "README.md";
  std::ofstream(readme) << "# no markers here\n";
  const auto result = run_command(eti_command("bench report --only features --readme " + shell_quote(readme)));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_NE(result.stderr_text.find("README.md"), std::string::npos) << result.stderr_text;
  EXPECT_EQ(read_file(readme), "# no markers here\n");
}

TEST(BenchReport, TheReadmesTableHoldsEveryDeclaredRunAndNothingElse) {
  const auto list = run_command(eti_command("bench report --list"));
  ASSERT_EQ(list.exit_status, 0) << list.stderr_text;
  std::set<std::string> declared;
  std::istringstream lines(list.stdout_text);
  for (std::string line; std::getline(lines, line);) declared.insert(line.substr(line.find("eti ")));
  const std::string readme = read_file(fs::path(ETI_SOURCE_DIR) / "README.md");
  const auto begin = readme.find("<!-- eti bench report: begin -->");
  const auto end = readme.find("<!-- eti bench report: end -->");
  ASSERT_NE(begin, std::string::npos);
  ASSERT_NE(end, std::string::npos);
  std::set<std::string> in_readme;
  const std::regex command(R"(\| `(eti [^`]+)` \|)");
  const std::string section = readme.substr(begin, end - begin);
  for (auto it = std::sregex_iterator(section.begin(), section.end(), command); it != std::sregex_iterator(); ++it)
    in_readme.insert((*it)[1]);
  EXPECT_EQ(in_readme, declared);
}
}  // namespace
}  // namespace eti
