// run_viewer (eti view's loop) driven by scripts: seeks and steps land on the expected log frame, the layout key
// cycles the views, number keys append ratings (with the typed comment, then cleared) to the ratings CSV as they are
// given; every key of a burst (keys that arrive while one frame renders) takes effect, as do the jumps to events and
// to the start and end, clicks and drags on the timeline; playback follows the wall clock.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "eti/common/error.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/rating_session.hpp"
#include "eti/replay/replay_viewer.hpp"
#include "trial_log_fixture.hpp"

namespace eti::render {
namespace {
namespace fs = std::filesystem;

std::vector<int> keys_of(const std::string& text) { return std::vector<int>(text.begin(), text.end()); }

bool shown(const std::vector<std::string>& texts, const std::string& text) {
  return std::find(texts.begin(), texts.end(), text) != texts.end();
}

TEST(ViewRun, SeeksStepsAndLayoutLandWhereExpected) {
  test::TempDir dir;
  test::MinimalLogOptions options;
  options.frame_count = 300;  // 5 s at 60 Hz
  test::write_minimal_trial_log(dir / "t.h5", options);
  const LoggedTrial trial = read_logged_trial(dir / "t.h5");
  auto context = create_offscreen_context(GlBackend::automatic);
  ReplayViewer viewer(*context, trial, 160, 138, {"t"});
  // Two seeks of +1 s, three frame steps forward, one back, one layout switch (split -> free).
  ScriptedFrontEnd keys(keys_of("]]...,v"));
  const ViewRunResult result = run_viewer(viewer, keys, std::nullopt);
  const size_t expected = trial.frame_at(trial.time_s.front() + 2.0) + 2;
  EXPECT_EQ(result.frame, expected) << "t = " << result.time_s;
  EXPECT_NEAR(result.time_s, trial.time_s.front() + 2.0 + 2 * trial.dt_s, 1e-9);
  EXPECT_EQ(result.layout, ViewKind::free);
  EXPECT_EQ(result.ratings_given, 0);
  // The seek clamps at the end of the log.
  ReplayViewer end_viewer(*context, trial, 160, 138, {"t"});
  ScriptedFrontEnd many(keys_of("]]]]]]]]]]"));
  EXPECT_EQ(run_viewer(end_viewer, many, std::nullopt).frame, trial.frame_count() - 1);
}

TEST(ViewRun, NumberKeysAppendRatingsWithTheComment) {
  test::TempDir dir;
  test::write_minimal_trial_log(dir / "t.h5");
  const LoggedTrial trial = read_logged_trial(dir / "t.h5");
  auto context = create_offscreen_context(GlBackend::automatic);
  ReplayViewer viewer(*context, trial, 160, 138, {"t"});
  const ViewRating rating{dir / "ratings.csv", "rater-7", trial.trial_id, 3};
  // 5 is off the 1-3 scale (ignored); c starts a comment, typed text ends with Enter, then 2; later 3.
  ScriptedFrontEnd keys(keys_of("5cclear view\r2.3"));
  const ViewRunResult result = run_viewer(viewer, keys, rating);
  EXPECT_EQ(result.ratings_given, 2);
  EXPECT_EQ(result.last_score, 3);
  const std::vector<GivenRating> given = read_ratings_csv(dir / "ratings.csv");
  ASSERT_EQ(given.size(), 2u);
  EXPECT_EQ(given[0].rater_id, "rater-7");
  EXPECT_EQ(given[0].trial_id, "T001");
  EXPECT_EQ(given[0].score, 2);
  EXPECT_EQ(given[0].scale, 3);
  EXPECT_EQ(given[0].comment, "clear view");
  EXPECT_EQ(given[1].score, 3);
  bool status_shown = false;
  for (const auto& texts : keys.shown_texts())
    for (const std::string& text : texts) status_shown |= text.rfind("rated 3 of 3", 0) == 0;
  EXPECT_TRUE(status_shown);
  EXPECT_THROW(append_rating(dir / "ratings.csv", {"r", "t", 4, 3, "", ""}), Error);
  // A script that ends inside a comment still closes the viewer (the scripted front end ends with Esc, not 'q',
  // which would be typed into the comment forever).
  ReplayViewer open_comment(*context, trial, 160, 138, {"t"});
  ScriptedFrontEnd unfinished(keys_of("cno enter"));
  EXPECT_EQ(run_viewer(open_comment, unfinished, rating).ratings_given, 0);
  EXPECT_EQ(open_comment.comment(), "no enter");
}
// A script of bursts (each burst's keys delivered in one turn, before one frame is composed): every key counts.
TEST(ViewRun, EveryKeyOfABurstTakesEffect) {
  test::TempDir dir;
  test::MinimalLogOptions options;
  options.frame_count = 600;  // 10 s at 60 Hz; events at 0 (start), 1 s (blade in), 9 s (blade out), the end
  test::write_minimal_trial_log(dir / "t.h5", options);
  const LoggedTrial trial = read_logged_trial(dir / "t.h5");
  const double start = trial.time_s.front(), end = trial.time_s.back();
  auto context = create_offscreen_context(GlBackend::automatic);
  ReplayViewer viewer(*context, trial, 160, 164, {"t"});
  const ViewRating rating{dir / "ratings.csv", "rater-7", trial.trial_id, 3};
  ScriptedFrontEnd front(
      ScriptedFrontEnd::parse("{]]]]]]]}{>}{<}@click 50;{cFast typed, ok\r}2{n}{p}{nn}3{<n}{[}{.]}@drag 10 90;q"));
  const ViewRunResult result = run_viewer(viewer, front, rating);
  const std::vector<double>& t = front.shown_times();
  ASSERT_EQ(t.size(), 26u);  // the first frame and one after each turn but the last (q); the drag has 12 turns
  EXPECT_DOUBLE_EQ(t[0], start);
  EXPECT_NEAR(t[1], start + 7.0, 1e-9) << "7 seeks of +1 s in one burst";
  EXPECT_DOUBLE_EQ(t[2], end);
  EXPECT_DOUBLE_EQ(t[3], start);
  // The click at 50 % of the 160-px timeline: pixel 80 of 0..159.
  const double half = start + 80.0 / 159.0 * (end - start);
  EXPECT_NEAR(t[4], half, 1e-9);
  EXPECT_NEAR(t[5], half, 1e-9);  // typing moves nothing
  EXPECT_NEAR(t[7], 9.0, 1e-9) << "next event after the middle: the blade out at 9 s";
  EXPECT_NEAR(t[8], 1.0, 1e-9) << "previous event: the blade in at 1 s";
  EXPECT_DOUBLE_EQ(t[9], end) << "two jumps: 9 s, then the end";
  EXPECT_NEAR(t[11], 1.0, 1e-9) << "to the start, then the next event (the start itself is not one)";
  EXPECT_NEAR(t[12], 0.0, 1e-9);
  EXPECT_NEAR(t[13], 1.0 + trial.dt_s, 1e-9);
  // The drag scrubs from 10 % to 90 %, never back.
  for (size_t i = 15; i < t.size(); ++i) EXPECT_GE(t[i], t[i - 1]);
  EXPECT_NEAR(result.time_s, start + std::lround(0.9 * 159) / 159.0 * (end - start), 1e-9);
  // The comment typed in one burst is stored exactly, with the rating after it; the next rating has none.
  const std::vector<GivenRating> given = read_ratings_csv(dir / "ratings.csv");
  ASSERT_EQ(given.size(), 2u);
  EXPECT_EQ(given[0].score, 2);
  EXPECT_EQ(given[0].comment, "Fast typed, ok");
  EXPECT_EQ(given[1].score, 3);
  EXPECT_EQ(given[1].comment, "");
  EXPECT_TRUE(shown(front.shown_texts()[5], "comment: Fast typed, ok"));
  EXPECT_FALSE(shown(front.shown_texts()[6], "comment: Fast typed, ok"));
  // The panel shows the outcome; the timeline its time axis and the legend of its marks.
  const std::vector<std::string>& texts = front.shown_texts().front();
  EXPECT_TRUE(shown(texts, fmt::format("outcome: trachea at {:.1f} s", end - start)));
  for (const char* text : {"0 s", "5 s", "blade", "outcome", "other"}) EXPECT_TRUE(shown(texts, text)) << text;
  EXPECT_FALSE(shown(texts, "10 s"));  // past the end
}

TEST(ViewRun, ScriptErrorsNameTheProblem) {
  EXPECT_THROW(ScriptedFrontEnd::parse("{abc", "s.txt"), Error);
  EXPECT_THROW(ScriptedFrontEnd::parse("@click 120;"), Error);
  EXPECT_THROW(ScriptedFrontEnd::parse("@bogus 1;"), Error);
  EXPECT_THROW(ScriptedFrontEnd::parse("@wait 5"), Error);
  const std::vector<ScriptTurn> turns = ScriptedFrontEnd::parse(R"(a{b\\\}\r}\e@wait 20;)");
  ASSERT_EQ(turns.size(), 4u);
  ASSERT_EQ(turns[1].events.size(), 4u);
  EXPECT_EQ(turns[1].events[1].event.key, '\\');
  EXPECT_EQ(turns[1].events[2].event.key, '}');
  EXPECT_EQ(turns[1].events[3].event.key, '\r');
  EXPECT_EQ(turns[2].events[0].event.key, 27);
  EXPECT_DOUBLE_EQ(turns[3].wait_s, 0.02);
}

// On a simulated clock (50 ms a turn) the playhead moves exactly the wall time times the speed.
TEST(ViewRun, PlaybackFollowsTheClockTimesTheSpeed) {
  test::TempDir dir;
  test::MinimalLogOptions options;
  options.frame_count = 600;
  test::write_minimal_trial_log(dir / "t.h5", options);
  const LoggedTrial trial = read_logged_trial(dir / "t.h5");
  auto context = create_offscreen_context(GlBackend::automatic);
  ReplayViewer viewer(*context, trial, 160, 138, {"t"});
  ScriptedFrontEnd front(ScriptedFrontEnd::parse("+ @wait 1000; "), 0.05);
  const ViewRunResult result = run_viewer(viewer, front, std::nullopt);
  EXPECT_NEAR(result.time_s - trial.time_s.front(), 2.0 * 1.0, 1e-9);  // x2 for the 1 s wait
  EXPECT_NEAR(result.played_trial_s, 2.0, 1e-9);
  EXPECT_NEAR(result.played_wall_s, 1.0, 1e-9);
  EXPECT_NEAR(static_cast<double>(result.played_frames), 20.0, 1.0);  // a frame a 50-ms turn
}

// Real time: 5 s of playback at x1 on the steady clock show 5 s of the trial (within 10 %), however many frames the
// renderer manages to draw. ETI_VIEW_PNG=path writes the last frame.
TEST(ViewRun, PlaybackAtX1IsRealTime) {
  test::TempDir dir;
  test::MinimalLogOptions options;
  options.frame_count = 420;  // 7 s
  test::write_minimal_trial_log(dir / "t.h5", options);
  const LoggedTrial trial = read_logged_trial(dir / "t.h5");
  auto context = create_offscreen_context(GlBackend::automatic);
  ReplayViewer viewer(*context, trial, 320, 284, {"t"});
  ScriptedFrontEnd front(ScriptedFrontEnd::parse(" @wait 5000; "));
  run_viewer(viewer, front, std::nullopt);
  std::vector<size_t> playing;
  for (size_t i = 0; i < front.shown_playing().size(); ++i)
    if (front.shown_playing()[i]) playing.push_back(i);
  ASSERT_GT(playing.size(), 10u);
  const double wall_s = front.shown_wall_s()[playing.back()] - front.shown_wall_s()[playing.front()];
  const double trial_s = front.shown_times()[playing.back()] - front.shown_times()[playing.front()];
  std::printf("x1: %.3f s of the trial in %.3f s wall (x%.3f), %zu frames shown (%.1f/s)\n", trial_s, wall_s,
              trial_s / wall_s, playing.size(), playing.size() / wall_s);
  EXPECT_GT(wall_s, 4.5);
  EXPECT_NEAR(trial_s / wall_s, 1.0, 0.1);
  if (const char* path = std::getenv("ETI_VIEW_PNG")) {
    const Image& image = front.last_image();
    const cv::Mat rgba(image.height, image.width, CV_8UC4, const_cast<std::uint8_t*>(image.rgba.data()));
    cv::Mat bgr;
    cv::cvtColor(rgba, bgr, cv::COLOR_RGBA2BGR);
    cv::imwrite(path, bgr);
  }
}
}  // namespace
}  // namespace eti::render
