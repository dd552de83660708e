// The record loop with the capsule-pusher fixture scene: the finished log validates and holds every input sample
// with its consuming frame, one row per frame, snapshots every N frames and the outcome.
#include "eti/recorder/record.hpp"

#include <gtest/gtest.h>

#include "eti/common/h5.hpp"
#include "eti/schema/trial_log.hpp"
#include "pusher_input.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {

TEST(RecordTrial, WritesTheCompleteLog) {
  test::TempDir dir;
  const auto path = dir / "trial.h5";
  const std::string scene = recorder::capsule_pusher_scene_text(4, 3, 2);
  auto simulation = recorder::make_capsule_pusher(scene);
  auto source = recorder::make_stream_source(test::pusher_stream(3.0), "file:push.csv");
  recorder::RecordOptions options;
  options.scene_text = scene;
  options.trial_id = "T7";
  options.snapshot_every_frames = 50;
  options.flush_every_frames = 20;
  int flushes = 0;
  options.on_flush = [&](std::int64_t, double) { ++flushes; };
  const auto result = recorder::record_trial(path, *simulation, *source, options);
  // 361 samples at 120 Hz over [0, 3] s; the last (t = 3 s) is consumed by frame 179 (ends at 180/60 s).
  EXPECT_EQ(result.samples, 361);
  EXPECT_EQ(result.frames, 180);
  EXPECT_EQ(result.snapshots, 3);
  EXPECT_EQ(flushes, 9);
  EXPECT_EQ(result.outcome.result, eti::schema::Outcome::none);
  EXPECT_EQ(result.outcome.end_time_s, 3.0);

  const auto report = schema::validate_trial_log(path);
  ASSERT_TRUE(report.ok()) << report.issues.at(0).message;
  EXPECT_EQ(report.frame_count, 180);
  h5::Handle file = h5::open_file_read(path);
  const hid_t root = file.get();
  const auto sim_tick = h5::read_dataset<std::int64_t>(root, "inputs/pusher/sim_tick");
  const auto receive = h5::read_dataset<double>(root, "inputs/pusher/receive_time_s");
  const auto device = h5::read_dataset<double>(root, "inputs/pusher/device_time_s");
  ASSERT_EQ(sim_tick.size(), 361u);
  for (size_t i = 0; i < sim_tick.size(); ++i) {
    // consumed by the first frame whose end time is at or after the receive time
    EXPECT_LE(receive[i], (sim_tick[i] + 1) / 60.0 + 1e-12) << i;
    EXPECT_GT(receive[i], sim_tick[i] / 60.0 - 1e-12) << i;
    EXPECT_EQ(device[i], 100.0 + receive[i]);
  }
  EXPECT_EQ(h5::read_dataset<std::int64_t>(root, "snapshots/tick"), (std::vector<std::int64_t>{49, 99, 149}));
  const auto hashes = h5::read_dataset<std::uint64_t>(root, "frames/state_hash");
  EXPECT_EQ(h5::read_dataset<std::uint64_t>(root, "snapshots/state_hash")[1], hashes[99]);
  const auto kinds = h5::read_dataset<std::int32_t>(root, "events/kind");
  ASSERT_GE(kinds.size(), 3u);
  EXPECT_EQ(kinds.front(), 0);
  EXPECT_EQ(kinds.back(), 1);
  EXPECT_NE(std::find(kinds.begin(), kinds.end(), 2), kinds.end()) << "the capsule touches the block";
  h5::Handle meta = h5::open_group(root, "meta");
  EXPECT_EQ(h5::read_string_attribute(meta.get(), "input_source"), "file:push.csv");
  EXPECT_EQ(h5::read_string_attribute(meta.get(), "scene_name"), "capsule-pusher");
  EXPECT_EQ(h5::read_string_dataset(root, "scene/text"), scene);
}
}  // namespace
}  // namespace eti
