// Chart axes carry ticks a reader takes in at a glance: steps of 1, 2, 2.5 or 5 times a power of ten, and whole
// numbers only where the axis counts (trials, scores): never "0, 1.1, 2.2" or "trial 1.75".
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "eti/cohort/charts.hpp"

namespace {
using eti::cohort::nice_ticks;
using ::testing::ElementsAre;

TEST(NiceTicks, ContinuousAxesStepByOneTwoTwoAndAHalfOrFive) {
  EXPECT_THAT(nice_ticks(0, 2.2, 5, false), ElementsAre(0, 0.5, 1, 1.5, 2));
  EXPECT_THAT(nice_ticks(0, 137, 6, false), ElementsAre(0, 25, 50, 75, 100, 125));
  EXPECT_THAT(nice_ticks(0, 10, 5, false), ElementsAre(0, 2.5, 5, 7.5, 10));
  EXPECT_THAT(nice_ticks(-3, 3, 7, false), ElementsAre(-3, -2, -1, 0, 1, 2, 3));
  EXPECT_THAT(nice_ticks(0.12, 0.19, 5, false), ElementsAre(0.12, 0.14, 0.16, 0.18));
}

TEST(NiceTicks, CountingAxesKeepToWholeNumbers) {
  EXPECT_THAT(nice_ticks(1, 2, 8, true), ElementsAre(1, 2));
  EXPECT_THAT(nice_ticks(1, 3, 6, true), ElementsAre(1, 2, 3));
  EXPECT_THAT(nice_ticks(1, 10, 8, true), ElementsAre(2, 4, 6, 8, 10));
  EXPECT_THAT(nice_ticks(0, 137, 6, true), ElementsAre(0, 50, 100));
}

TEST(NiceTicks, NeverMoreThanAskedAndAnEmptyRangeIsOneTick) {
  for (int max_ticks = 2; max_ticks <= 9; ++max_ticks)
    for (const double hi : {0.7, 3.0, 17.0, 99.0, 1234.0}) {
      const auto ticks = nice_ticks(0, hi, max_ticks, false);
      EXPECT_LE(static_cast<int>(ticks.size()), max_ticks) << hi;
      EXPECT_GE(ticks.size(), 1u) << hi;
      for (double t : ticks) EXPECT_TRUE(t >= 0 && t <= hi) << t;
    }
  EXPECT_THAT(nice_ticks(4, 4, 5, true), ElementsAre(4));
}
}  // namespace
