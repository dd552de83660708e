// eti calibrate through the binary: four device/world point pairs of a known rigid transform (90 degrees about z,
// then a translation) give that transform with an RMS residual at rounding level; fewer than 3 pairs and collinear
// points are one-line errors with exit status 1.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;

std::string calibrate(const std::filesystem::path& csv) {
  return shell_quote(ETI_EXECUTABLE) + " calibrate " + shell_quote(csv.string());
}

void write_file(const std::filesystem::path& path, const std::string& text) { std::ofstream(path) << text; }

TEST(CliCalibrate, KnownTransformRecoveredWithItsRms) {
  test::TempDir dir;
  // world = Rz(90 deg) * device + (0.1, -0.2, 0.3): (x, y, z) -> (-y + 0.1, x - 0.2, z + 0.3)
  write_file(dir / "pairs.csv",
             "device_x,device_y,device_z,world_x,world_y,world_z\n"
             "0,0,0,0.1,-0.2,0.3\n"
             "0.05,0,0,0.1,-0.15,0.3\n"
             "0,0.05,0,0.05,-0.2,0.3\n"
             "0,0,0.05,0.1,-0.2,0.35\n");
  const auto result = run_command(calibrate(dir / "pairs.csv"));
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  EXPECT_NE(result.stdout_text.find("pairs: 4"), std::string::npos) << result.stdout_text;
  EXPECT_NE(result.stdout_text.find("translation_m: 0.1 -0.2 0.3"), std::string::npos) << result.stdout_text;
  // The rotation's first row is (0, -1, 0): the printed 12-decimal matrix.
  EXPECT_NE(result.stdout_text.find("-1.000000000000"), std::string::npos) << result.stdout_text;
  const auto at = result.stdout_text.find("rms_residual_m: ");
  ASSERT_NE(at, std::string::npos) << result.stdout_text;
  EXPECT_LT(std::stod(result.stdout_text.substr(at + 16)), 1e-9);
}

TEST(CliCalibrate, TooFewOrCollinearPairsAreOneLineErrors) {
  test::TempDir dir;
  write_file(dir / "two.csv", "0,0,0,1,1,1\n0.05,0,0,1.05,1,1\n");
  write_file(dir / "line.csv", "0,0,0,1,1,1\n0.05,0,0,1.05,1,1\n0.1,0,0,1.1,1,1\n0.15,0,0,1.15,1,1\n");
  for (const char* name : {"two.csv", "line.csv"}) {
    const auto result = run_command(calibrate(dir / name));
    EXPECT_EQ(result.exit_status, 1) << name;
    EXPECT_EQ(result.stderr_text.rfind("eti: error: ", 0), 0u) << name << ": " << result.stderr_text;
    EXPECT_EQ(std::count(result.stderr_text.begin(), result.stderr_text.end(), '\n'), 1) << result.stderr_text;
    EXPECT_NE(result.stderr_text.find((dir / name).string()), std::string::npos) << "names the file";
    EXPECT_TRUE(result.stdout_text.empty()) << result.stdout_text;
  }
}

TEST(CliCalibrate, ACoordinateNoTrackerReportsIsRefusedWithItsLine) {
  test::TempDir dir;
  write_file(dir / "far.csv", "0,0,0,1,1,1\n0.05,0,0,1.05,1,1\n0,1e308,0,1,1.05,1\n0,0,0.05,1,1,1.05\n");
  const auto result = run_command(calibrate(dir / "far.csv"));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_NE(result.stderr_text.find((dir / "far.csv").string() + ":3: coordinate 1e+308 m is beyond"),
            std::string::npos)
      << result.stderr_text;
  EXPECT_TRUE(result.stdout_text.empty()) << result.stdout_text;
}
}  // namespace
}  // namespace eti
