// The live OpenIGTLink client against a local server thread sending 120 Hz POSITION messages: every sample is
// recorded with its device time and pose, and the server's disconnect closes the log with outcome "aborted".
#include "eti/recorder/igtl_source.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>

#include "eti/common/error.hpp"
#include "eti/common/h5.hpp"
#include "eti/recorder/capsule_pusher.hpp"
#include "eti/recorder/record.hpp"
#include "eti/schema/trial_log.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
constexpr double kRate_hz = 120.0;
constexpr int kSamples = 360;  // 3 s

recorder::IgtlPoseServer::Pose pose_at(int i) {
  const sim::Pose pose = recorder::capsule_pusher_script(i / kRate_hz);
  return {{pose.position.x(), pose.position.y(), pose.position.z()},
          {pose.orientation.w(), pose.orientation.x(), pose.orientation.y(), pose.orientation.z()}};
}

TEST(IgtlSource, RecordsEverySampleAndAbortsOnDisconnect) {
  test::TempDir dir;
  recorder::IgtlPoseServer server("ScopeToTracker", kRate_hz, kSamples, pose_at);
  recorder::IgtlOptions options;
  options.url = fmt::format("igtl://127.0.0.1:{}", server.port());
  options.sensor_map = {{"ScopeToTracker", "pusher"}};
  auto source = recorder::make_igtl_source(options);
  EXPECT_TRUE(source->live());
  const std::string scene = recorder::capsule_pusher_scene_text(3, 3, 1);
  auto simulation = recorder::make_capsule_pusher(scene);
  recorder::RecordOptions record;
  record.scene_text = scene;
  record.max_duration_s = 20.0;
  const auto result = recorder::record_trial(dir / "live.h5", *simulation, *source, record);
  EXPECT_EQ(server.wait(), kSamples);
  EXPECT_EQ(result.samples, kSamples);
  EXPECT_EQ(result.outcome.result, "aborted");
  // Paced to wall time: 3 s of samples take about 180 frames (not the 1200 of the 20 s limit).
  EXPECT_GE(result.frames, 170);
  EXPECT_LE(result.frames, 240);

  const auto report = schema::validate_trial_log(result.path);
  ASSERT_TRUE(report.ok()) << report.issues.at(0).message;
  h5::Handle file = schema::open_trial_log(result.path);
  const auto device = h5::read_dataset<double>(file.get(), "inputs/pusher/device_time_s");
  const auto position = h5::read_dataset<double>(file.get(), "inputs/pusher/position_m");
  ASSERT_EQ(device.size(), static_cast<size_t>(kSamples));
  for (int i = 0; i < kSamples; ++i) {
    EXPECT_NEAR(device[i], 1000.0 + i / kRate_hz, 1e-6) << i;
    EXPECT_NEAR(position[3 * i], pose_at(i).position_m[0], 1e-7) << "mm on the wire, m in the log";
  }
  h5::Handle meta = h5::open_group(file.get(), "meta");
  EXPECT_EQ(h5::read_string_attribute(meta.get(), "input_source"), options.url);
}

TEST(IgtlSource, BadAddressesAreErrors) {
  recorder::IgtlOptions options;
  options.sensor_map = {{"A", "a"}};
  options.connect_timeout_s = 0.2;
  options.url = "igtl://127.0.0.1:notaport";
  EXPECT_THROW(recorder::make_igtl_source(options), Error);
  options.url = "tcp://127.0.0.1:18944";
  EXPECT_THROW(recorder::make_igtl_source(options), Error);
  options.url = "igtl://127.0.0.1:1";  // nothing listens there
  EXPECT_THROW(recorder::make_igtl_source(options), Error);
  EXPECT_THROW(recorder::parse_sensor_map("A=a,B"), Error);
  EXPECT_EQ(recorder::parse_sensor_map("A=a,B=b").at("B"), "b");
}
}  // namespace
}  // namespace eti
