// Rating sessions: calibration first, reproducible shuffle, every rating in the CSV the moment it is given (with
// quoting), resume skips what was rated, torn last lines are dropped, blind mode shows no subject / session / trial
// id on screen (from the list of drawn texts), and the viewer's keys play and seek.
#include "eti/replay/rating_session.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>

#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/replay/offscreen_context.hpp"
#include "eti/replay/replay_viewer.hpp"
#include "trial_log_fixture.hpp"

namespace eti::render {
namespace {
namespace fs = std::filesystem;

struct Cohort {
  test::TempDir dir;
  fs::path study, calibration, ratings;
  explicit Cohort(int trials = 3, int frames = 60) {
    study = dir / "cohort";
    calibration = dir / "calibration";
    ratings = dir / "ratings.csv";
    fs::create_directories(study);
    fs::create_directories(calibration);
    for (int i = 1; i <= trials; ++i) {
      test::MinimalLogOptions options;
      options.frame_count = frames;
      options.sensor_samples = 2 * frames;
      options.subject_id = fmt::format("SUBJ{:02d}", i);
      options.trial_id = fmt::format("TRIAL{:02d}", i);
      test::write_minimal_trial_log(study / fmt::format("t{}.h5", i), options);
    }
    test::MinimalLogOptions calibration_log;
    calibration_log.frame_count = 60;
    calibration_log.sensor_samples = 120;
    calibration_log.subject_id = "CALSUBJ";
    calibration_log.trial_id = "CAL01";
    test::write_minimal_trial_log(calibration / "c1.h5", calibration_log);
  }
  RatingSessionOptions options(bool blind = true) const {
    RatingSessionOptions o;
    o.cohort_dir = study;
    o.calibration_dir = calibration;
    o.rater_id = "rater-A";
    o.blind = blind;
    o.shuffle = true;
    o.seed = 42;
    o.ratings_csv = ratings;
    o.scale = 5;
    return o;
  }
};

std::vector<int> keys(const std::string& text) { return std::vector<int>(text.begin(), text.end()); }

TEST(RatingSession, ShuffleIsAReproduciblePermutation) {
  const auto a = shuffled_order(10, 7), b = shuffled_order(10, 7), c = shuffled_order(10, 8);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_EQ(std::set<size_t>(a.begin(), a.end()).size(), 10u);
  Cohort cohort(5);
  const RatingSession one(cohort.options()), two(cohort.options());
  ASSERT_EQ(one.trials().size(), 6u);
  EXPECT_TRUE(one.trials()[0].calibration);
  EXPECT_EQ(one.trials()[0].trial_id, "CAL01");
  for (size_t i = 0; i < 6; ++i) EXPECT_EQ(one.trials()[i].trial_id, two.trials()[i].trial_id);
  const std::vector<size_t> order = shuffled_order(5, 42);  // study trials are t1..t5 by file name
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(one.trials()[i + 1].trial_id, fmt::format("TRIAL{:02d}", order[i] + 1));
}

TEST(RatingSession, EveryRatingLandsAtOnceAndResumeSkipsIt) {
  Cohort cohort;
  auto context = create_offscreen_context(GlBackend::automatic);
  {
    RatingSession session(cohort.options());
    ScriptedFrontEnd front(std::vector<int>{'3', 'c', 'o', 'k', ',', ' ', 'f', 'i', 'n', 'e', '\r', '4', 'q'});
    const RatingRunResult run = run_rating_session(session, front, *context, 160, 120);
    EXPECT_EQ(run.rated_now, 2u);
    EXPECT_FALSE(run.completed);
  }
  const auto calibration = read_ratings_csv(cohort.dir / "ratings.calibration.csv");
  ASSERT_EQ(calibration.size(), 1u);
  EXPECT_EQ(calibration[0].trial_id, "CAL01");
  EXPECT_EQ(calibration[0].score, 3);
  auto study = read_ratings_csv(cohort.ratings);
  ASSERT_EQ(study.size(), 1u);
  EXPECT_EQ(study[0].score, 4);
  EXPECT_EQ(study[0].scale, 5);
  EXPECT_EQ(study[0].rater_id, "rater-A");
  EXPECT_EQ(study[0].comment, "ok, fine");
  EXPECT_EQ(study[0].time_utc.size(), 20u);
  const std::string first_rated = study[0].trial_id;
  // Resume: calibration and the first study trial are not asked again.
  RatingSession resumed(cohort.options());
  EXPECT_EQ(resumed.rated_count(), 2u);
  ASSERT_TRUE(resumed.current());
  EXPECT_NE(resumed.current()->trial_id, first_rated);
  EXPECT_FALSE(resumed.current()->calibration);
  ScriptedFrontEnd front(keys("25"));
  const RatingRunResult run = run_rating_session(resumed, front, *context, 160, 120);
  EXPECT_TRUE(run.completed);
  study = read_ratings_csv(cohort.ratings);
  ASSERT_EQ(study.size(), 3u);
  std::set<std::string> ids;
  for (const GivenRating& r : study) ids.insert(r.trial_id);
  EXPECT_EQ(ids.size(), 3u);
  EXPECT_THROW(resumed.rate(3), Error);
  // Another rater starts from the beginning.
  RatingSessionOptions other = cohort.options();
  other.rater_id = "rater-B";
  EXPECT_EQ(RatingSession(other).rated_count(), 0u);
}

TEST(RatingSession, BlindModeShowsNoIdentity) {
  for (const bool blind : {true, false}) {
    Cohort cohort(2);
    auto context = create_offscreen_context(GlBackend::automatic);
    RatingSession session(cohort.options(blind));
    ScriptedFrontEnd front(keys(" ]v.v3v4o5"));
    run_rating_session(session, front, *context, 160, 120);
    std::string everything;
    for (const auto& texts : front.shown_texts())
      for (const std::string& text : texts) everything += text + "\n";
    EXPECT_NE(everything.find("trial 2 of 3"), std::string::npos) << everything;
    for (const char* identity : {"SUBJ", "CALSUBJ", "TRIAL0", "CAL01", "session"})
      EXPECT_EQ(everything.find(identity) == std::string::npos, blind) << identity << " blind=" << blind;
  }
}

// Playback runs on the front end's clock (here a simulated one: 50 ms a turn): a seek while playing lands 1 s from
// where the playhead was when the key came, and playback goes on from there.
TEST(RatingSession, PlayAndSeekMoveThePlayhead) {
  Cohort cohort(1, 240);  // 4 s
  RatingSessionOptions options = cohort.options();
  options.calibration_dir.reset();
  auto context = create_offscreen_context(GlBackend::automatic);
  RatingSession session(options);
  ScriptedFrontEnd front(keys(" ]]["), 0.05);
  run_rating_session(session, front, *context, 160, 120, 50);
  const std::vector<double>& t = front.shown_times();
  ASSERT_EQ(t.size(), 5u);  // initial, after play, after ], after ], after [
  EXPECT_DOUBLE_EQ(t[0], 0.0);
  EXPECT_NEAR(t[1], 0.0, 1e-9);   // play pressed at 0.05 s of wall time, shown at once
  EXPECT_NEAR(t[2], 1.05, 1e-9);  // ] 50 ms later: 0.05 s played, +1 s
  EXPECT_NEAR(t[3], 2.10, 1e-9);
  EXPECT_NEAR(t[4], 1.15, 1e-9);  // [: 2.15 - 1
}

TEST(RatingSession, TornLastLineIsDroppedAndBadInputIsAnError) {
  Cohort cohort(1);
  std::ofstream(cohort.ratings)
      << "rater_id,trial_id,score,scale,time_utc,comment\nrater-A,TRIAL01,4,5,x,\"a\"\"b\"\nrater-A,TRI";
  auto ratings = read_ratings_csv(cohort.ratings);
  ASSERT_EQ(ratings.size(), 1u);
  EXPECT_EQ(ratings[0].comment, "a\"b");
  append_csv_row_durably(cohort.ratings, "rater_id,trial_id,score,scale,time_utc,comment", "rater-B,TRIAL01,2,5,y,");
  ratings = read_ratings_csv(cohort.ratings);
  ASSERT_EQ(ratings.size(), 2u);
  EXPECT_EQ(ratings[1].rater_id, "rater-B");
  EXPECT_EQ(eti::csv_field("a,b"), "\"a,b\"");
  RatingSessionOptions options = cohort.options();
  EXPECT_THROW(RatingSession(options).rate(6), Error);
  options.rater_id = "";
  EXPECT_THROW(RatingSession{options}, Error);
  options = cohort.options();
  options.cohort_dir = cohort.dir / "missing";
  EXPECT_THROW(RatingSession{options}, Error);
  std::ofstream(cohort.dir / "bad.csv") << "trial,score\n1,2\n";
  EXPECT_THROW(read_ratings_csv(cohort.dir / "bad.csv"), Error);
}
}  // namespace
}  // namespace eti::render
