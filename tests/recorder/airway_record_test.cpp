// The ETI scene recorded with the synthetic operator: a short trial (24 frames; the scene steps at about 0.1 s per
// frame) replays bit for bit at 1 thread from the start and at 2 threads from a snapshot.
#include <gtest/gtest.h>

#include "eti/airway/scene.hpp"
#include "eti/common/h5.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/recorder/verify.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
TEST(AirwayRecord, ExpertTrialReplaysBitForBit) {
  test::TempDir dir;
  const std::string scene_text = std::string(schema::builtin_scene_text("term-default"));
  auto simulation = recorder::make_simulation(scene_text);
  const auto skill = recorder::operator_preset("expert");
  const airway::AirwayScene scene = airway::build_airway_scene(schema::parse_scene(scene_text, "term-default"));
  recorder::SyntheticOperator source(recorder::make_operator_scene(scene, skill), skill, 5);
  recorder::RecordOptions options;
  options.scene_text = scene_text;
  options.max_duration_s = 24.0 / 60.0;
  options.snapshot_every_frames = 8;
  const auto result = recorder::record_trial(dir / "expert.h5", *simulation, source, options);
  EXPECT_EQ(result.frames, 24);
  const auto report = schema::validate_trial_log(result.path);
  ASSERT_TRUE(report.ok()) << report.issues.at(0).message;
  {
    h5::Handle file = schema::open_trial_log(result.path);
    EXPECT_EQ(h5::dataset_shape(file.get(), "frames/controls/head_angle_rad").at(0), 24u);
    EXPECT_EQ(h5::dataset_shape(file.get(), "inputs/scope_tracker/device_time_s").at(0), 48u) << "120 Hz over 0.4 s";
    EXPECT_EQ(h5::dataset_shape(file.get(), "inputs/hand_controller/activation").at(1), 4u);
  }
  const auto from_start = recorder::verify_log(result.path, recorder::make_simulation, {1, std::nullopt});
  EXPECT_TRUE(from_start.identical) << from_start.message;
  EXPECT_EQ(from_start.frames_checked, 24);
  const auto from_snapshot = recorder::verify_log(result.path, recorder::make_simulation, {2, 20.0 / 60.0});
  EXPECT_TRUE(from_snapshot.identical) << from_snapshot.message;
  EXPECT_EQ(from_snapshot.snapshot_tick, 15);
  EXPECT_EQ(from_snapshot.frames_checked, 8);
}
}  // namespace
}  // namespace eti
