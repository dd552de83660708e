// `eti bench scene-settings`: the scene's error against run time over solver settings. On the real scene, at an
// equal number of solver sweeps, substeps must beat iterations (Macklin et al. 2019; issue #4), and bad settings are
// refused with one line.
#include <gtest/gtest.h>

#include <iterator>
#include <map>
#include <sstream>
#include <vector>

#include "run_command.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

// Rows by setting label: sweeps, wall ms/frame, CPU ms/frame, CPU time against the first row, ETT tip max, final, soft
// RMS max, final, ETT strain, saliva active, saliva outside, PBF compression, status.
std::map<std::string, std::vector<std::string>> table_rows(const std::string& text) {
  std::map<std::string, std::vector<std::string>> rows;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream fields(line);
    std::vector<std::string> row{std::istream_iterator<std::string>(fields), std::istream_iterator<std::string>()};
    if (row.size() == 14 && row[0].find('x') != std::string::npos && row[0] != "setting") rows[row[0]] = row;
  }
  return rows;
}

TEST(BenchSceneSettings, SubstepsBeatIterationsAtEqualSweepsOnTheScene) {
  const auto result = run_command(
      eti_command("bench scene-settings --scene term-coarse --frames 20 --settings 4x4 16x1 --reference 32x1"));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  const auto rows = table_rows(result.stdout_text);
  ASSERT_EQ(rows.size(), 3u) << result.stdout_text;
  const auto& iterations = rows.at("4x4");
  const auto& substeps = rows.at("16x1");
  const auto& reference = rows.at("32x1*");
  EXPECT_EQ(iterations[1], "16");
  EXPECT_EQ(substeps[1], "16");
  for (const auto* row : {&iterations, &substeps, &reference}) EXPECT_EQ(row->at(13), "ok") << result.stdout_text;
  // The reference against itself.
  EXPECT_EQ(reference[5], "0.000");
  EXPECT_EQ(reference[7], "0.000");
  EXPECT_EQ(iterations[4], "1.00");
  // Soft tissue RMS distance to the reference: 4 x 4 is about 4x further than 16 x 1 (0.40 vs 0.10 mm at 120
  // frames); demand at least 2x.
  const double soft_iterations_mm = std::stod(iterations[7]);
  const double soft_substeps_mm = std::stod(substeps[7]);
  EXPECT_GT(soft_substeps_mm, 0.0);
  EXPECT_GT(soft_iterations_mm, 2.0 * soft_substeps_mm) << result.stdout_text;
}

TEST(BenchSceneSettings, RefusesAMalformedSetting) {
  const auto result = run_command(eti_command("bench scene-settings --frames 10 --settings 8y2"));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_NE(result.stderr_text.find("solver setting '8y2' is not SUBSTEPSxITERATIONS"), std::string::npos)
      << result.stderr_text;
  EXPECT_EQ(result.stdout_text, "");
}
}  // namespace
}  // namespace eti
