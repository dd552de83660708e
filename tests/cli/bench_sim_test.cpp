// `eti bench sim`: the engine benchmark's cloth numbered from its free edge. The plain reference sweeps in
// declaration order and so meets the pins last: within 20 frames it passes 1e4 % stretch and the bench says it
// diverged, while the engine's colour order holds (20.5 %) with the same bits at 1 and 2 threads.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "run_command.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

TEST(BenchSim, TheFlippedClothHoldsWhereTheDeclarationOrderReferenceDiverges) {
  const auto result = run_command(eti_command("bench sim --scene cloth-flipped --frames 20"));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  std::istringstream lines(result.stdout_text);
  std::string line;
  int engine_rows = 0;
  bool reference_diverged = false;
  bool identical = false;
  while (std::getline(lines, line)) {
    if (line.rfind("cloth, last row", 0) != 0) continue;
    std::istringstream fields(line.substr(std::string("cloth, last row").size()));
    std::string particles, threads, ms, error;
    fields >> particles >> threads >> ms >> error;
    if (threads == "1" || threads == "2") {
      ++engine_rows;
      EXPECT_EQ(particles, "4096");
      EXPECT_GT(std::stod(error), 5.0) << line;  // it did hang and stretch
      EXPECT_LT(std::stod(error), 50.0) << line;
    } else if (threads == "ref") {
      reference_diverged = error == "diverged";
    } else if (line.find("bit-identical at every thread count") != std::string::npos) {
      identical = true;
    }
  }
  EXPECT_EQ(engine_rows, 2) << result.stdout_text;
  EXPECT_TRUE(reference_diverged) << result.stdout_text;
  EXPECT_TRUE(identical) << result.stdout_text;
}

TEST(BenchSim, AnUnknownSceneIsRefusedBeforeAnyTable) {
  const auto result = run_command(eti_command("bench sim --scene cloths --frames 1"));
  EXPECT_NE(result.exit_status, 0);
  EXPECT_EQ(result.stdout_text, "");
  EXPECT_NE(result.stderr_text.find("unknown scene 'cloths' (cloth, cloth-flipped, block, dam)"), std::string::npos)
      << result.stderr_text;
}
}  // namespace
}  // namespace eti
