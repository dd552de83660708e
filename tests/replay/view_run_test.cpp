// run_viewer (eti view's loop) driven by scripted keys: seeks and steps land on the expected log frame, the layout
// key cycles the views, and number keys append ratings (with the typed comment) to the ratings CSV as they are given.
#include <gtest/gtest.h>

#include "eti/common/error.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/rating_session.hpp"
#include "eti/replay/replay_viewer.hpp"
#include "trial_log_fixture.hpp"

namespace eti::render {
namespace {
namespace fs = std::filesystem;

std::vector<int> keys_of(const std::string& text) { return std::vector<int>(text.begin(), text.end()); }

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
}  // namespace
}  // namespace eti::render
