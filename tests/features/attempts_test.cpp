// Attempts, ETT attempts and blade slips from constructed probe and event sequences (60 Hz frames).
#include <gtest/gtest.h>

#include "eti/features/features.hpp"

namespace eti::features {
namespace {
constexpr double kDt = 1.0 / 60.0;

// Builds a 0/1 sequence from (state, frames) segments.
std::vector<std::uint8_t> segments(std::initializer_list<std::pair<int, int>> parts) {
  std::vector<std::uint8_t> mask;
  for (auto [state, frames] : parts) mask.insert(mask.end(), static_cast<std::size_t>(frames), state ? 1 : 0);
  return mask;
}

TrialStreams streams_of_length(std::size_t n) {
  TrialStreams trial;
  trial.trial_id = std::string("T");
  trial.dt_s = kDt;
  for (std::size_t i = 0; i < n; ++i) trial.time_s.push_back(static_cast<double>(i) * kDt);
  const std::string missing = "not in this test";
  for (auto* s : {&trial.blade_in_mouth, &trial.ett_in_mouth, &trial.blade_on_epiglottis}) s->missing_reason = missing;
  for (auto* s : {&trial.gum_force_N, &trial.insertion_depth_m, &trial.blade_pitch_rad, &trial.blade_yaw_rad,
                  &trial.glottic_opening_frac, &trial.ett_tip_velocity_m_per_s, &trial.head_angle_rad})
    s->missing_reason = missing;
  return trial;
}

// in 1 s | out 0.5 s (merged) | in 1 s | out 2 s | in 0.3 s (too short) | out 3 s | in 2 s | out 1 s
const auto kBladeSequence =
    segments({{0, 60}, {1, 60}, {0, 30}, {1, 60}, {0, 120}, {1, 18}, {0, 180}, {1, 120}, {0, 60}});

TEST(Attempts, HysteresisMergesShortGapsAndDropsShortInsertions) {
  TrialStreams trial = streams_of_length(kBladeSequence.size());
  trial.blade_in_mouth = {kBladeSequence, ""};
  const TrialAnalysis analysis = analyze_trial(trial);
  EXPECT_EQ(analysis.row[Feature::attempts], 2.0);
  ASSERT_EQ(analysis.attempts.size(), 2u);
  EXPECT_EQ(analysis.attempts[0].first, 60u);
  EXPECT_EQ(analysis.attempts[0].last, 209u);
  // Trial time: first insertion (1 s) to the last frame (no placement, no end event).
  EXPECT_NEAR(*analysis.row[Feature::trial_time_s], (kBladeSequence.size() - 1) * kDt - 1.0, 1e-12);
}

TEST(Attempts, BoundariesOfTheHysteresisAreInclusive) {
  // A gap of exactly 1 s (60 frames) separates attempts; an insertion of exactly 0.5 s (30 frames) counts.
  const auto mask = segments({{1, 30}, {0, 60}, {1, 30}, {0, 59}, {1, 29}});
  TrialStreams trial = streams_of_length(mask.size());
  trial.blade_in_mouth = {mask, ""};
  // Runs: 30 | gap 60 -> separate | 30 | gap 59 -> merged with the 29 -> 118 frames. Attempts: 2.
  EXPECT_EQ(analyze_trial(trial).row[Feature::attempts], 2.0);
  FeatureParameters strict;
  strict.attempt_min_gap_s = 0.5;  // now no merging: 30, 30, 29 frames; the 29-frame run is < 0.5 s
  EXPECT_EQ(analyze_trial(trial, strict).row[Feature::attempts], 2.0);
  strict.attempt_min_duration_s = 0.4;
  EXPECT_EQ(analyze_trial(trial, strict).row[Feature::attempts], 3.0);
}

TEST(Attempts, EventsStandInForAMissingProbe) {
  TrialStreams trial = streams_of_length(kBladeSequence.size());
  // The same sequence as insertion / withdrawal events at the frame times.
  const auto runs = runs_of(kBladeSequence);
  for (const FrameRun& run : runs) {
    trial.events.push_back({trial.time_s[run.first], 2, 0.0});
    trial.events.push_back({trial.time_s[run.last + 1], 3, 0.0});
  }
  const TrialAnalysis analysis = analyze_trial(trial);
  EXPECT_EQ(analysis.row[Feature::attempts], 2.0);
  EXPECT_EQ(analysis.attempts[1].first, 60u + 60 + 30 + 60 + 120 + 18 + 180);
}

TEST(Attempts, NoProbeAndNoEventsIsNaWithAReason) {
  TrialStreams trial = streams_of_length(100);
  trial.blade_in_mouth.missing_reason = "no probes/blade_in_mouth in the log";
  const FeatureRow row = analyze_trial(trial).row;
  EXPECT_FALSE(row[Feature::attempts]);
  EXPECT_EQ(row.reason(Feature::attempts),
            "no probes/blade_in_mouth in the log and no blade_insertion/blade_withdrawal events (kinds 2/3)");
  EXPECT_FALSE(row[Feature::trial_time_s]);
}

TEST(EttAttempts, FromProbeAndFromEvents) {
  // ETT in 2 s | out 0.4 s (merged) | in 1 s | out 3 s | in 0.2 s (dropped) | out 1 s | in 4 s
  const auto ett = segments({{0, 30}, {1, 120}, {0, 24}, {1, 60}, {0, 180}, {1, 12}, {0, 60}, {1, 240}, {0, 10}});
  TrialStreams trial = streams_of_length(ett.size());
  trial.ett_in_mouth = {ett, ""};
  EXPECT_EQ(analyze_trial(trial).row[Feature::ett_attempts], 2.0);
  trial.ett_in_mouth = {{}, "no probes/ett_in_mouth in the log"};
  for (const FrameRun& run : runs_of(ett)) {
    trial.events.push_back({trial.time_s[run.first], 4, 0.0});
    trial.events.push_back({trial.time_s[run.last + 1], 5, 0.0});
  }
  EXPECT_EQ(analyze_trial(trial).row[Feature::ett_attempts], 2.0);
}

TEST(BladeSlips, ContactLostLongerThanTheDebounceWithTheBladeInTheMouth) {
  const auto in_mouth = segments({{0, 30}, {1, 600}, {0, 60}});
  // contact: on | lost 0.1 s (flicker, merged) | on | lost 0.5 s (slip) | on | lost 12 frames = 0.2 s (slip) | on
  //          | lost as the blade leaves (withdrawal 3 frames later: not a slip)
  const auto contact = segments({{0, 60},
                                 {1, 60},
                                 {0, 6},
                                 {1, 60},
                                 {0, 30},
                                 {1, 60},
                                 {0, 12},
                                 {1, 60},
                                 {0, 11},
                                 {1, 60},
                                 {0, 11},
                                 {1, 197},
                                 {0, 3 + 60}});
  ASSERT_EQ(contact.size(), in_mouth.size());
  TrialStreams trial = streams_of_length(in_mouth.size());
  trial.blade_in_mouth = {in_mouth, ""};
  trial.blade_on_epiglottis = {contact, ""};
  const TrialAnalysis analysis = analyze_trial(trial);
  // Losses of 11 frames (< 0.2 s) are flickers; 30 and 12 frames count; the final loss is a withdrawal.
  EXPECT_EQ(analysis.row[Feature::blade_slips], 2.0);
  ASSERT_EQ(analysis.slip_frames.size(), 2u);
  EXPECT_EQ(analysis.slip_frames[0], 60u + 60 + 6 + 60);
  FeatureParameters longer;
  longer.slip_debounce_s = 0.6;  // only losses >= 36 frames would count: none
  EXPECT_EQ(analyze_trial(trial, longer).row[Feature::blade_slips], 0.0);
}

TEST(BladeSlips, FromContactEvents) {
  const auto in_mouth = segments({{0, 30}, {1, 400}, {0, 30}});
  TrialStreams trial = streams_of_length(in_mouth.size());
  trial.blade_in_mouth = {in_mouth, ""};
  // contact 1.0-2.0 s, 3.0-4.0 s, 4.1-5.0 s: one slip at 2.0 s (lost 1 s), the 0.1 s loss is a flicker.
  for (auto [kind, frame] : {std::pair{11, 60}, {12, 120}, {11, 180}, {12, 240}, {11, 246}, {12, 300}})
    trial.events.push_back({trial.time_s[static_cast<std::size_t>(frame)], kind, 0.0});
  const TrialAnalysis analysis = analyze_trial(trial);
  EXPECT_EQ(analysis.row[Feature::blade_slips], 2.0);  // 2.0 s and 5.0 s (blade in the mouth until 7.17 s)
  ASSERT_EQ(analysis.slip_frames.size(), 2u);
  EXPECT_EQ(analysis.slip_frames[0], 120u);
}
}  // namespace
}  // namespace eti::features
