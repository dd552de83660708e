// A hundred recordings killed at random points, their close included: each leaves a finished log or a .partial
// that `eti log recover` closes; none is lost. About a minute on 2 cores (the default suite kills twenty).
#include "recording_kills.hpp"

#include <gtest/gtest.h>

#include <iostream>

#include "trial_log_fixture.hpp"

namespace eti {
namespace {
TEST(RecordingKills, AHundredKillsAtRandomPointsLoseNoRecording) {
  test::TempDir dir;
  const auto outcomes = test::kill_at_random_points(ETI_EXECUTABLE, dir.path(), 100, 20261225);
  std::cout << outcomes.summary();
  EXPECT_EQ(outcomes.lost, 0) << outcomes.summary();
  EXPECT_GT(outcomes.recovered, 20) << outcomes.summary();
  EXPECT_GT(outcomes.finished, 0) << outcomes.summary();
}
}  // namespace
}  // namespace eti
