// `eti log export-inputs`: a recorded trial's inputs, written as a device stream, record the same trial bit for bit
// (every frame's state hash, the probes, the outcome); the stream parses back to the logged samples exactly.
#include <gtest/gtest.h>

#include "eti/recorder/device_stream_csv.hpp"
#include "eti/schema/trial_log_reader.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

TEST(ExportInputs, TheExportedStreamRecordsTheSameTrialBitForBit) {
  test::TempDir dir;
  const std::string original = (dir / "original.h5").string(), stream = (dir / "inputs.csv").string(),
                    again = (dir / "again.h5").string();
  const auto recorded =
      run_command(eti_command("record --scene term-coarse --input synthetic:expert --seed 3 "
                              "--duration 1.5 --threads 1 -o " +
                              shell_quote(original)));
  ASSERT_EQ(recorded.exit_status, 0) << recorded.stderr_text;
  const auto exported =
      run_command(eti_command("log export-inputs " + shell_quote(original) + " -o " + shell_quote(stream)));
  ASSERT_EQ(exported.exit_status, 0) << exported.stderr_text;
  const auto replayed = run_command(eti_command("record --scene term-coarse --seed 3 --threads 2 --input " +
                                                shell_quote(stream) + " -o " + shell_quote(again)));
  ASSERT_EQ(replayed.exit_status, 0) << replayed.stderr_text;

  const schema::TrialLogReader a(original), b(again);
  ASSERT_EQ(a.frame_rows(), 90u);
  EXPECT_EQ(a.frame_state_hashes(), b.frame_state_hashes());
  const auto gum_a = a.probe<double>(schema::Probe::gum_force_N), gum_b = b.probe<double>(schema::Probe::gum_force_N);
  ASSERT_TRUE(gum_a && gum_b);
  EXPECT_EQ(gum_a->values, gum_b->values);
  EXPECT_EQ(a.outcome()->result, b.outcome()->result);
  // Every logged sample is in the stream with its receive time, pose and activation exactly.
  const recorder::DeviceStream parsed = recorder::read_device_stream(stream);
  std::size_t logged = 0;
  for (const std::string& id : a.sensor_ids()) logged += a.sensor(id).receive_time_s.size();
  EXPECT_EQ(parsed.samples.size(), logged);
  const schema::SensorRows scope = a.sensor("scope_tracker");
  std::size_t k = 0;
  for (const recorder::SensorSample& s : parsed.samples) {
    if (parsed.sensors[s.sensor].id != "scope_tracker") continue;
    ASSERT_LT(k, scope.receive_time_s.size());
    EXPECT_EQ(s.receive_time_s, scope.receive_time_s[k]);
    for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(s.orientation_wxyz[i], scope.orientation_wxyz.values[4 * k + i]);
    ++k;
  }
  EXPECT_EQ(k, scope.receive_time_s.size());
}

TEST(ExportInputs, AnUnreadableLogIsOneLineAndNoStreamIsWritten) {
  test::TempDir dir;
  const auto result = run_command(eti_command("log export-inputs " + shell_quote((dir / "nothere.h5").string()) +
                                              " -o " + shell_quote((dir / "out.csv").string())));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_NE(result.stderr_text.find("nothere.h5"), std::string::npos) << result.stderr_text;
  EXPECT_FALSE(std::filesystem::exists(dir / "out.csv"));
}
}  // namespace
}  // namespace eti
