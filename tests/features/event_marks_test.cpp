// The depth / force plot of a long trial stays readable: epiglottis contact becomes intervals (a band), and event
// labels take one of three rows only where the row has room, so none overprints another.
#include <gtest/gtest.h>

#include "eti/features/plot.hpp"
#include "eti/schema/log_enums.hpp"

namespace eti::features {
namespace {
using schema::EventKind;

TimedEvent event(double time_s, EventKind kind) { return {time_s, schema::code(kind), 0.0}; }

TEST(EventMarks, EpiglottisContactIsIntervalsWithoutLines) {
  std::vector<TimedEvent> events;
  for (int k = 0; k < 200; ++k) {  // a novice touching the epiglottis 200 times in 137 s
    events.push_back(event(0.5 * k, EventKind::epiglottis_contact_start));
    events.push_back(event(0.5 * k + 0.2, EventKind::epiglottis_contact_end));
  }
  events.push_back(event(120.0, EventKind::epiglottis_contact_start));  // still touching at the end
  const EventMarks marks = event_marks(events, 0.0, 137.0, 990.0);
  EXPECT_TRUE(marks.lines.empty());
  ASSERT_EQ(marks.epiglottis_contact_s.size(), 201u);
  EXPECT_DOUBLE_EQ(marks.epiglottis_contact_s[7].first, 3.5);
  EXPECT_DOUBLE_EQ(marks.epiglottis_contact_s[7].second, 3.7);
  EXPECT_DOUBLE_EQ(marks.epiglottis_contact_s.back().first, 120.0);
  EXPECT_DOUBLE_EQ(marks.epiglottis_contact_s.back().second, 137.0);
}

TEST(EventMarks, CrowdedLabelsTakeTheNextRowAndTheRestGoUnlabelled) {
  // 990 px over 137 s: a label needs 14 px = 1.94 s from the last label of its row.
  const std::vector<TimedEvent> events{
      event(1.00, EventKind::blade_insertion), event(1.01, EventKind::head_adjust),
      event(1.02, EventKind::ett_insertion),   event(1.03, EventKind::ett_withdrawal),
      event(2.50, EventKind::ett_insertion),   event(10.0, EventKind::blade_withdrawal)};
  const EventMarks marks = event_marks(events, 0.0, 137.0, 990.0);
  ASSERT_EQ(marks.lines.size(), 6u);
  EXPECT_EQ(marks.lines[0].row, 0);
  EXPECT_EQ(marks.lines[0].label, "blade in");
  EXPECT_EQ(marks.lines[1].row, 1);
  EXPECT_EQ(marks.lines[2].row, 2);
  EXPECT_EQ(marks.lines[3].row, -1);  // no row has room: a line without a label
  EXPECT_EQ(marks.lines[4].row, -1);  // 1.5 s after row 0's label: still no room
  EXPECT_EQ(marks.lines[5].row, 0);
  EXPECT_EQ(marks.lines[5].label, "blade out");
}
}  // namespace
}  // namespace eti::features
