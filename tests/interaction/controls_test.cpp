#include "eti/interaction/controls.hpp"

#include <gtest/gtest.h>

#include <numbers>

#include "eti/common/error.hpp"

namespace ei = eti::interaction;

namespace {
eti::airway::ControlLimits seed_limits() {
  const double degree = std::numbers::pi / 180.0;
  eti::airway::ControlLimits limits;
  limits.head_elevation = {0.0, 30 * degree};  // neck: 30 degrees of vertical movement (seed 5.4.1)
  limits.jaw_opening = {0.0, 35 * degree};     // mandible hinge: 35 degrees
  limits.table_angle = {-0.2, 0.2};
  return limits;
}
}  // namespace

TEST(HandControls, RateControlWithinLimitsAndEventsAtTheEndOfAnAdjustment) {
  ei::HandControllerMapping mapping;
  mapping.head_rate_rad_per_s = 0.5;
  ei::HandControls controls(seed_limits(), {}, mapping);
  const std::vector<double> head_up = {1.0, 0.0, 0.0, 0.0};
  // 0.2 s at full stick: 0.1 rad; no event while moving.
  for (int i = 0; i < 20; ++i) EXPECT_TRUE(controls.update(head_up, 0.01).empty());
  EXPECT_NEAR(controls.controls().head_elevation_rad, 0.1, 1e-12);
  const auto events = controls.update(std::vector<double>{0.05, 0, 0, 0}, 0.01);  // inside the dead zone: rest
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, eti::schema::EventKind::head_adjust);
  EXPECT_NEAR(events[0].value, 0.1, 1e-12);
  EXPECT_TRUE(controls.adjustment_ended());
  EXPECT_TRUE(controls.update(std::vector<double>{}, 0.01).empty());
  EXPECT_FALSE(controls.adjustment_ended());
  // Held far beyond the limit: clamped at 30 degrees.
  for (int i = 0; i < 200; ++i) controls.update(head_up, 0.01);
  EXPECT_DOUBLE_EQ(controls.controls().head_elevation_rad, 30 * std::numbers::pi / 180.0);
  // Jaw closes below 0: clamped at 0; table at -0.2.
  for (int i = 0; i < 100; ++i) controls.update(std::vector<double>{0, -1.0, -1.0, 0}, 0.05);
  EXPECT_EQ(controls.controls().jaw_opening_rad, 0.0);
  EXPECT_EQ(controls.controls().table_angle_rad, -0.2);
  const auto both = controls.update(std::vector<double>{0, 0, 0, 0}, 0.01);
  ASSERT_EQ(both.size(), 2u);  // jaw and table end together, in that order (head ended when they started)
  EXPECT_EQ(both[0].kind, eti::schema::EventKind::jaw_adjust);
  EXPECT_EQ(both[0].value, 0.0);
  EXPECT_EQ(both[1].kind, eti::schema::EventKind::table_adjust);
  EXPECT_EQ(both[1].value, -0.2);
}

TEST(HandControls, SuctionTriggerAndBadInput) {
  ei::HandControls controls(seed_limits(), {0.5, 0.0, 0.0});
  EXPECT_DOUBLE_EQ(controls.controls().head_elevation_rad, 0.5);  // initial value inside limits kept
  auto events = controls.update(std::vector<double>{0, 0, 0, 0.8}, 0.01);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, eti::schema::EventKind::suction_start);
  EXPECT_TRUE(controls.suction_on());
  EXPECT_TRUE(controls.update(std::vector<double>{0, 0, 0, 0.9}, 0.01).empty());
  events = controls.update(std::vector<double>{0, 0, 0, 0.1}, 0.01);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].kind, eti::schema::EventKind::suction_stop);
  EXPECT_THROW(controls.update(std::vector<double>{NAN}, 0.01), eti::Error);
  EXPECT_THROW(controls.update(std::vector<double>{}, -1.0), eti::Error);
  eti::airway::ControlLimits bad = seed_limits();
  bad.jaw_opening = {1.0, 0.0};
  EXPECT_THROW(ei::HandControls(bad, {}), eti::Error);
  // An initial value outside the limits is clamped.
  EXPECT_DOUBLE_EQ(ei::HandControls(seed_limits(), {2.0, -1.0, 0.0}).controls().head_elevation_rad,
                   30 * std::numbers::pi / 180.0);
}
