// The force stream back to the device: a live OpenIGTLink trial of a virtual-coupling scene sends every haptic tick
// to the server as a SENSOR message (the force, float64) and a POSITION message (the proxy pose), at the haptic
// loop's rate. The server here keeps what it receives and the test compares it with the trial log.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "eti/airway/scene.hpp"
#include "eti/common/h5.hpp"
#include "eti/recorder/igtl_source.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
constexpr double kRate_hz = 120.0;
constexpr double kStream_s = 3.0;
constexpr double kTrial_s = 2.0;  // ends by duration while the server still sends: every tick is sent

TEST(IgtlFeedback, StreamsTheLoggedForcesAndProxyAtTheHapticRate) {
  const std::string scene_text = schema::load_scene_text("term-coarse");
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(scene_text, "term-coarse"));
  const recorder::OperatorSkill skill = recorder::operator_preset("expert");
  const recorder::SyntheticOperator hand(recorder::make_operator_scene(scene, skill), skill, 1);
  const double start_s = hand.plan().attempts.at(0).insert_s - 0.5;  // the blade enters the mouth: contact
  auto pose_at = [&hand, start_s](int i) {
    const geometry::Pose pose = hand.scope_pose(start_s + i / kRate_hz);
    return recorder::IgtlPoseServer::Pose{
        {pose.position.x(), pose.position.y(), pose.position.z()},
        {pose.orientation.w(), pose.orientation.x(), pose.orientation.y(), pose.orientation.z()}};
  };
  recorder::IgtlPoseServer server("scope_tracker", kRate_hz, static_cast<int>(kStream_s * kRate_hz), pose_at,
                                  /*close_after_sending=*/false);
  recorder::IgtlOptions options;
  options.url = fmt::format("igtl://127.0.0.1:{}", server.port());
  options.sensor_map = {{"scope_tracker", "scope_tracker"}, {"ett_tracker", "ett_tracker"}};
  auto simulation = recorder::make_simulation(scene_text);
  ASSERT_TRUE(simulation->has_haptics());
  auto source = recorder::make_igtl_source(options);
  recorder::RecordOptions record;
  record.scene_text = scene_text;
  record.max_duration_s = kTrial_s;
  test::TempDir dir;
  const auto result = recorder::record_trial(dir / "feedback.h5", *simulation, *source, record);
  source.reset();  // sends the last frames' ticks, then closes the connection
  server.wait();

  h5::Handle file = h5::open_file_read(result.path);
  const auto time = h5::read_dataset<double>(file.get(), "haptic/time_s");
  const auto force = h5::read_dataset<double>(file.get(), "haptic/force_N");
  const auto proxy = h5::read_dataset<double>(file.get(), "frames/instruments/laryngoscope/proxy_position_m");
  ASSERT_GE(time.size(), static_cast<size_t>(0.95 * kTrial_s * 1000));
  std::vector<const recorder::IgtlPoseServer::Received*> forces, proxies;
  for (const auto& message : server.received()) {
    if (message.kind == recorder::IgtlRead::sensor && message.message.device_name == recorder::kIgtlForceDevice)
      forces.push_back(&message);
    if (message.kind == recorder::IgtlRead::pose && message.message.device_name == recorder::kIgtlProxyDevice)
      proxies.push_back(&message);
  }
  ASSERT_EQ(forces.size(), time.size()) << "one force message per logged haptic tick";
  ASSERT_EQ(proxies.size(), time.size()) << "one proxy message per logged haptic tick";
  const double dt_s = simulation->model().settings.frame_dt_s;
  double largest_N = 0;
  for (size_t i = 0; i < time.size(); ++i) {
    const auto& values = forces[i]->message.values;
    ASSERT_EQ(values.size(), 3U);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(values[c], force[3 * i + c]) << "tick " << i << ": float64, exact";
    EXPECT_NEAR(forces[i]->message.device_time_s, time[i], 1e-6) << "stamped with the tick's trial time";
    EXPECT_NEAR(proxies[i]->message.device_time_s, time[i], 1e-6);
    // The proxy logged for the frame that ran the tick (float32 millimetres on the wire).
    const auto frame = static_cast<size_t>(std::ceil(time[i] / dt_s - 1e-9)) - 1;
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(proxies[i]->message.position_m[c], proxy[3 * frame + c], 1e-6) << i;
    largest_N = std::max(largest_N, std::hypot(values[0], values[1], values[2]));
  }
  EXPECT_GT(largest_N, 0.01) << "the stream carries real forces";
  // Never ahead of the schedule: a tick goes out two frame periods after its trial time (the clocks of the two ends
  // start within a millisecond of each other).
  for (size_t i = 0; i < time.size(); ++i) EXPECT_GE(forces[i]->arrival_s, time[i] + 2 * dt_s - 2e-3) << i;
  // The haptic loop's rate: 1 kHz over the stream (measurable when the simulation kept real time, as the log says).
  const auto lag = h5::read_dataset<double>(file.get(), "frames/realtime_lag_s");
  if (result.max_realtime_lag_s > 2 * dt_s) {
    GTEST_SKIP() << "the simulation fell " << result.max_realtime_lag_s
                 << " s behind real time on this machine: the rate cannot be measured";
  }
  const double span_s = forces.back()->arrival_s - forces.front()->arrival_s;
  EXPECT_NEAR(static_cast<double>(forces.size() - 1) / span_s, 1000.0, 100.0);
  // One message every millisecond, not a frame's ticks at once: within every frame that finished in time (the frame
  // after it started on time, so its ticks were known before they were due), the gaps are the haptic period.
  std::vector<double> gaps_s;
  for (size_t i = 1; i < time.size(); ++i) {
    const auto frame = static_cast<size_t>(std::ceil(time[i] / dt_s - 1e-9)) - 1;
    const auto previous = static_cast<size_t>(std::ceil(time[i - 1] / dt_s - 1e-9)) - 1;
    if (frame == previous && frame + 1 < lag.size() && lag[frame + 1] < 1e-3)
      gaps_s.push_back(forces[i]->arrival_s - forces[i - 1]->arrival_s);
  }
  ASSERT_GT(gaps_s.size(), time.size() / 4) << "too few frames finished in time to measure the pacing";
  std::nth_element(gaps_s.begin(), gaps_s.begin() + gaps_s.size() / 2, gaps_s.end());
  const double median_gap_s = gaps_s[gaps_s.size() / 2];
  EXPECT_NEAR(median_gap_s, 1e-3, 0.3e-3) << "median gap between force messages of a frame";
  std::printf(
      "force stream: %zu ticks at %.1f Hz, median gap %.3f ms, largest force %.3f N, frames at most %.1f ms "
      "behind real time\n",
      time.size(), static_cast<double>(forces.size() - 1) / span_s, 1e3 * median_gap_s, largest_N,
      1e3 * result.max_realtime_lag_s);
}
}  // namespace
}  // namespace eti
