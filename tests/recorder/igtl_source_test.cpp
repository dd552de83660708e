// The live OpenIGTLink client against a local server thread sending 120 Hz POSITION messages: every sample is
// recorded with its device time and pose, and the server's disconnect closes the log with outcome "aborted". A
// simulation slower than real time says so and still simulates every sample in the frame its time stamp falls in.
#include "eti/recorder/igtl_source.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <thread>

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
  EXPECT_EQ(result.outcome.result, eti::schema::Outcome::aborted);
  // Paced to wall time: 3 s of samples take about 180 frames (not the 1200 of the 20 s limit).
  EXPECT_GE(result.frames, 170);
  EXPECT_LE(result.frames, 240);

  const auto report = schema::validate_trial_log(result.path);
  ASSERT_TRUE(report.ok()) << report.issues.at(0).message;
  h5::Handle file = h5::open_file_read(result.path);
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

// One live trial whose sender (120 Hz for 2 s) outpaces a simulation running at about half real time.
class IgtlSlowSimulation : public ::testing::Test {
 protected:
  static constexpr int kSlowSamples = 240;
  static constexpr double kDt_s = 1.0 / 60.0;

  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    recorder::IgtlPoseServer server("ScopeToTracker", kRate_hz, kSlowSamples, pose_at);
    recorder::IgtlOptions options;
    options.url = fmt::format("igtl://127.0.0.1:{}", server.port());
    options.sensor_map = {{"ScopeToTracker", "pusher"}};
    auto source = recorder::make_igtl_source(options);
    const std::string scene = recorder::capsule_pusher_scene_text(3, 3, 1);
    auto simulation = recorder::make_capsule_pusher(scene);
    recorder::RecordOptions record;
    record.scene_text = scene;
    // Every frame takes two frames' time of wall time more: the simulation runs at about half real time.
    record.on_frame = [](const recorder::FrameRecord&, const recorder::Simulation&) {
      std::this_thread::sleep_for(std::chrono::duration<double>(2.0 * kDt_s));
    };
    record.max_duration_s = 20.0;
    record.on_notice = [](const std::string& line) { notices_.push_back(line); };
    const auto start = std::chrono::steady_clock::now();
    result_ = recorder::record_trial(*dir_ / "slow.h5", *simulation, *source, record);
    wall_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    sent_ = server.wait();
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  template <typename T>
  static std::vector<T> read(const std::string& path) {
    h5::Handle file = h5::open_file_read(result_.path);
    return h5::read_dataset<T>(file.get(), path);
  }

  static inline test::TempDir* dir_ = nullptr;
  static inline recorder::RecordResult result_;
  static inline std::vector<std::string> notices_;
  static inline double wall_s_ = 0;
  static inline int sent_ = 0;
};

TEST_F(IgtlSlowSimulation, ReportsItsLagInTheLogAndOnTheTerminal) {
  ASSERT_EQ(sent_, kSlowSamples);
  const auto report = schema::validate_trial_log(result_.path);
  ASSERT_TRUE(report.ok()) << report.issues.at(0).message;
  const auto lag = read<double>("frames/realtime_lag_s");
  ASSERT_EQ(lag.size(), static_cast<size_t>(result_.frames));
  // Half real time: the 2 s of stream end about 1 s of trial time ahead of the simulation.
  const double max_lag_s = *std::max_element(lag.begin(), lag.end());
  EXPECT_GT(max_lag_s, 0.6);
  EXPECT_EQ(max_lag_s, result_.max_realtime_lag_s);
  EXPECT_LT(lag.front(), 0.05) << "the first frame starts on time";
  int lag_lines = 0;
  for (const std::string& line : notices_)
    if (line.find("behind real time at trial time") != std::string::npos) ++lag_lines;
  EXPECT_GE(lag_lines, 1);
  EXPECT_LE(lag_lines, static_cast<int>(wall_s_ / recorder::kLagNoticeInterval_s) + 1) << "rate-limited";
}

TEST_F(IgtlSlowSimulation, EveryFrameSimulatesTheSamplesItsTimeSpanHolds) {
  const auto device = read<double>("inputs/pusher/device_time_s");
  const auto receive = read<double>("inputs/pusher/receive_time_s");
  const auto tick = read<std::int64_t>("inputs/pusher/sim_tick");
  ASSERT_EQ(tick.size(), static_cast<size_t>(kSlowSamples));
  std::map<std::int64_t, int> per_frame;
  for (const std::int64_t t : tick) ++per_frame[t];
  const int most = static_cast<int>(std::ceil(kDt_s * kRate_hz)) + 1;
  for (const auto& [frame, count] : per_frame) EXPECT_LE(count, most) << "frame " << frame << " bunches samples";
  // Each sample is simulated in the frame its device time falls in (on the receive clock, from the first sample).
  for (int i = 0; i < kSlowSamples; ++i) {
    const double stamp_s = receive[0] + (device[i] - device[0]);
    EXPECT_LE(static_cast<double>(tick[i]) * kDt_s, stamp_s + 0.005) << i;
    EXPECT_GE(static_cast<double>(tick[i] + 1) * kDt_s, stamp_s - 0.03) << i;
  }
  // The frames ran late: half the samples or more were simulated by a frame that started over 0.3 s behind.
  const auto lag = read<double>("frames/realtime_lag_s");
  int late = 0;
  for (const std::int64_t t : tick) late += lag.at(static_cast<size_t>(t)) > 0.3 ? 1 : 0;
  EXPECT_GE(late, kSlowSamples / 2) << "the simulation kept up: the test would prove nothing";
  int most_seen = 0;
  for (const auto& entry : per_frame) most_seen = std::max(most_seen, entry.second);
  std::printf(
      "slow simulation: %d samples in %zu frames, at most %d a frame, %d simulated over 0.3 s late, "
      "%.2f s behind at most, %.2f s wall for %.2f s of trial\n",
      kSlowSamples, per_frame.size(), most_seen, late, result_.max_realtime_lag_s, wall_s_, result_.outcome.end_time_s);
}

TEST_F(IgtlSlowSimulation, ADisconnectSimulatesTheQueuedSamplesThenEnds) {
  EXPECT_EQ(result_.outcome.result, eti::schema::Outcome::aborted);
  EXPECT_EQ(result_.samples, kSlowSamples);
  const auto tick = read<std::int64_t>("inputs/pusher/sim_tick");
  const auto frames = read<std::int64_t>("frames/tick");
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back(), tick.back()) << "the trial ends at the frame of the last sample";
  // 2 s of stream are 2 s of trial, however long the simulation took.
  EXPECT_NEAR(result_.outcome.end_time_s, 2.0, 0.1);
  EXPECT_GT(wall_s_, 3.0);
  int disconnect_lines = 0;
  for (const std::string& line : notices_)
    if (line.find("disconnected at trial time") != std::string::npos) ++disconnect_lines;
  EXPECT_EQ(disconnect_lines, 1);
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
