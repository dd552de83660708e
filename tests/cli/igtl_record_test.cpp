// `eti record --input igtl://`: a refused connection is one line naming the address and the reason (exit 1, none of
// the OpenIGTLink library's own output); without --sensor-map the scene's sensors and the hand controller come from
// the devices of their own names, the hand controller's SENSOR messages move the patient controls, and the log
// replays bit for bit.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "eti/common/h5.hpp"
#include "eti/recorder/igtl_source.hpp"
#include "eti/schema/trial_log.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

TEST(IgtlRecord, ARefusedConnectionIsOneLineAndStatusOne) {
  test::TempDir dir;
  const auto result = run_command(eti_command("record --scene term-default --input igtl://127.0.0.1:1 -o " +
                                              shell_quote((dir / "trial.h5").string())));
  EXPECT_EQ(result.exit_status, 1);
  EXPECT_EQ(result.stderr_text, "eti record: cannot connect to 127.0.0.1:1: Connection refused\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "trial.h5.partial"));
}

TEST(IgtlRecord, DefaultSensorMapReadsTheTrackersAndTheHandController) {
  constexpr double kRate_hz = 120.0;
  // A fixed scope pose in front of the mouth; the head stick held fully up.
  auto pose_at = [](int) { return recorder::IgtlPoseServer::Pose{{0.0, 0.0, 0.2}, {1, 0, 0, 0}}; };
  auto hand_at = [](int) { return std::vector<double>{1.0, 0.0, 0.0, 0.0}; };
  recorder::IgtlPoseServer server("scope_tracker", kRate_hz, static_cast<int>(3.0 * kRate_hz), pose_at,
                                  /*close_after_sending=*/false, hand_at);
  test::TempDir dir;
  const auto path = dir / "trial.h5";
  const auto result = run_command(
      eti_command(fmt::format("record --scene term-default --input igtl://127.0.0.1:{} --duration 1.5 -o {}",
                              server.port(), shell_quote(path.string()))));
  server.wait();
  ASSERT_EQ(result.exit_status, 0) << result.stderr_text;
  EXPECT_NE(result.stdout_text.find("real time: frames started at most"), std::string::npos) << result.stdout_text;
  h5::Handle file = h5::open_file_read(path);
  EXPECT_GT(h5::read_dataset<std::int64_t>(file.get(), "inputs/scope_tracker/sim_tick").size(), 150U);
  EXPECT_TRUE(h5::exists(file.get(), "inputs/ett_tracker/sim_tick"));
  h5::Handle hand = h5::open_group(file.get(), "inputs/hand_controller");
  EXPECT_EQ(h5::read_string_attribute(hand.get(), "kind"), "hand_controller");
  const auto activation = h5::read_dataset<double>(file.get(), "inputs/hand_controller/activation");
  ASSERT_GT(activation.size(), 4U * 150U);
  EXPECT_EQ(activation[0], 1.0);
  const auto head = h5::read_dataset<double>(file.get(), "frames/controls/head_angle_rad");
  ASSERT_FALSE(head.empty());
  EXPECT_GT(head.back(), head.front() + 0.1) << "the head stick raised the head";
  int forces = 0;
  for (const auto& message : server.received())
    forces += message.message.device_name == recorder::kIgtlForceDevice ? 1 : 0;
  EXPECT_GT(forces, 1000) << "the haptic force went back to the server";
  const auto report = schema::validate_trial_log(path);
  EXPECT_TRUE(report.ok()) << report.issues.at(0).message;
  const auto verify = run_command(eti_command("replay --verify " + shell_quote(path.string())));
  EXPECT_EQ(verify.exit_status, 0) << verify.stdout_text << verify.stderr_text << "a live trial replays bit for bit";
}
}  // namespace
}  // namespace eti
