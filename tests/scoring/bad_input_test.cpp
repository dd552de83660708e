// Every bad input the issue lists gives one clear eti::Error naming the rows, columns, trials or subjects.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "eti/common/error.hpp"
#include "eti/scoring/dataset.hpp"

namespace {
using namespace eti::scoring;
using ::testing::HasSubstr;

std::string features_csv(const std::vector<std::string>& rows, const std::string& header = "trial_id,subject_id,a,b") {
  std::string text = header + "\n";
  for (const auto& r : rows) text += r + "\n";
  return text;
}
const std::vector<std::string> kRows = {"t1,s1,1,5", "t2,s1,2,4", "t3,s2,3,3", "t4,s2,4,2", "t5,s3,5,1", "t6,s3,6,0"};
std::string ratings_csv(const std::vector<std::string>& rows) {
  std::string text = "rater_id,trial_id,score,scale,time_utc,comment\n";
  for (const auto& r : rows) text += r + "\n";
  return text;
}
const std::vector<std::string> kRatings = {"R,t1,1,3,,", "R,t2,2,3,,", "R,t3,3,3,,",
                                           "R,t4,1,3,,", "R,t5,2,3,,", "R,t6,3,3,,"};

std::string error_of(const std::string& features, const std::string& ratings, TrainingOptions options = {}) {
  if (options.scale == 0) options.scale = 3;
  options.features = {"a", "b"};
  try {
    make_training_data(eti::parse_csv(features, "f.csv"), eti::parse_csv(ratings, "r.csv"), options);
  } catch (const eti::Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
    return message;
  }
  return "no error";
}

TEST(BadInput, GoodInputIsAccepted) {
  TrainingOptions options;
  options.scale = 3;
  options.features = {"a", "b"};
  const TrainingData d = make_training_data(eti::parse_csv(features_csv(kRows), "f.csv"),
                                            eti::parse_csv(ratings_csv(kRatings), "r.csv"), options);
  EXPECT_EQ(d.trials(), 6);
  EXPECT_EQ(d.subjects(), 3);
  EXPECT_EQ(d.levels(), 3);
  EXPECT_EQ(d.category[2], 2);
  EXPECT_DOUBLE_EQ(d.x(4, 1), 1.0);
}

TEST(BadInput, MissingColumnIsNamed) {
  EXPECT_THAT(error_of(features_csv({"t1,s1,1"}, "trial_id,subject_id,a"), ratings_csv(kRatings)),
              HasSubstr("f.csv: missing column(s): b"));
  EXPECT_THAT(error_of(features_csv(kRows), "trial_id,score,scale\nt1,1,3\n"),
              HasSubstr("r.csv: missing column(s): rater_id"));
}

TEST(BadInput, DuplicatedColumnIsNamed) {
  EXPECT_THAT(error_of(features_csv({"t1,s1,1,2,3"}, "trial_id,subject_id,a,b,a"), ratings_csv(kRatings)),
              HasSubstr("f.csv: duplicated column 'a'"));
}

TEST(BadInput, TrialWithoutRatingIsNamed) {
  std::vector<std::string> ratings(kRatings.begin(), kRatings.end() - 1);
  EXPECT_THAT(error_of(features_csv(kRows), ratings_csv(ratings)), HasSubstr("have no rating by 'R' in r.csv: t6"));
}

TEST(BadInput, RatingWithoutTrialIsNamed) {
  std::vector<std::string> ratings = kRatings;
  ratings.push_back("R,t99,2,3,,");
  EXPECT_THAT(error_of(features_csv(kRows), ratings_csv(ratings)), HasSubstr("have no trial in f.csv: 't99' (row 8)"));
}

TEST(BadInput, ScoreOutsideTheScaleNamesTheRow) {
  std::vector<std::string> ratings = kRatings;
  ratings[3] = "R,t4,4,3,,";
  EXPECT_THAT(error_of(features_csv(kRows), ratings_csv(ratings)),
              HasSubstr("r.csv: row 5: score '4' is outside the scale 1..3"));
  ratings[3] = "R,t4,2.5,3,,";
  EXPECT_THAT(error_of(features_csv(kRows), ratings_csv(ratings)), HasSubstr("row 5: score '2.5'"));
  ratings[3] = "R,t4,2,5,,";
  EXPECT_THAT(error_of(features_csv(kRows), ratings_csv(ratings)),
              HasSubstr("row 5: scale '5' does not match --scale 3"));
}

TEST(BadInput, NaNAndNaFeaturesNameColumnAndRows) {
  std::vector<std::string> rows = kRows;
  rows[1] = "t2,s1,NaN,4";
  rows[4] = "t5,s3,NA,1";
  EXPECT_THAT(error_of(features_csv(rows), ratings_csv(kRatings)),
              HasSubstr("f.csv: column 'a' is NA/NaN/infinite in 2 row(s): 3 (trial 't2'), 6 (trial 't5')"));
  rows = kRows;
  rows[2] = "t3,s2,abc,3";
  EXPECT_THAT(error_of(features_csv(rows), ratings_csv(kRatings)),
              HasSubstr("f.csv: row 4, column 'a': 'abc' is not a number"));
  // Documented handling: drop the trials (reported as a warning).
  rows = kRows;
  rows[1] = "t2,s1,NA,4";
  TrainingOptions options;
  options.scale = 3;
  options.features = {"a", "b"};
  options.missing = MissingFeaturePolicy::drop_trial;
  options.allow_single_trial_subjects = true;  // dropping t2 leaves s1 with one trial
  const TrainingData d = make_training_data(eti::parse_csv(features_csv(rows), "f.csv"),
                                            eti::parse_csv(ratings_csv(kRatings), "r.csv"), options);
  EXPECT_EQ(d.trials(), 5);
  ASSERT_EQ(d.warnings.size(), 2u);
  EXPECT_THAT(d.warnings[0], HasSubstr("1 trial(s) dropped for NA/NaN 'a': 3 (trial 't2')"));
  EXPECT_THAT(d.warnings[1], HasSubstr("1 subject(s) with a single trial: 's1'"));
}

TEST(BadInput, SubjectWithOneTrialIsNamed) {
  std::vector<std::string> rows = kRows;
  rows[5] = "t6,s4,6,0";
  EXPECT_THAT(error_of(features_csv(rows), ratings_csv(kRatings)),
              HasSubstr("2 subject(s) with a single trial: 's3', 's4'"));
}

TEST(BadInput, FewerThanTwoObservedLevels) {
  std::vector<std::string> ratings;
  for (int t = 1; t <= 6; ++t) ratings.push_back("R,t" + std::to_string(t) + ",2,3,,");
  EXPECT_THAT(error_of(features_csv(kRows), ratings_csv(ratings)),
              HasSubstr("fewer than two observed score levels (only 2)"));
}

TEST(BadInput, UnobservedDeclaredLevelIsDroppedWithAWarning) {
  TrainingOptions options;
  options.scale = 5;
  options.features = {"a", "b"};
  std::vector<std::string> ratings;
  const int scores[6] = {1, 2, 4, 1, 2, 4};
  for (int t = 1; t <= 6; ++t)
    ratings.push_back("R,t" + std::to_string(t) + "," + std::to_string(scores[t - 1]) + ",5,,");
  const TrainingData d = make_training_data(eti::parse_csv(features_csv(kRows), "f.csv"),
                                            eti::parse_csv(ratings_csv(ratings), "r.csv"), options);
  EXPECT_EQ(d.level_scores, (std::vector<int>{1, 2, 4}));
  EXPECT_EQ(d.category[2], 2);
  ASSERT_EQ(d.warnings.size(), 1u);
  EXPECT_THAT(d.warnings[0], HasSubstr("level(s) 3, 5 of the 5-point scale have no observations and are dropped"));
}

TEST(BadInput, DuplicatesAndRaters) {
  std::vector<std::string> rows = kRows;
  rows[3] = "t1,s2,4,2";
  EXPECT_THAT(error_of(features_csv(rows), ratings_csv(kRatings)),
              HasSubstr("f.csv: rows 2 and 5: duplicated trial_id 't1'"));
  std::vector<std::string> ratings = kRatings;
  ratings.push_back("R,t1,3,3,,");
  EXPECT_THAT(error_of(features_csv(kRows), ratings_csv(ratings)),
              HasSubstr("rows 2 and 8: trial 't1' rated twice by rater 'R'"));
  ratings = kRatings;
  ratings.push_back("Q,t1,3,3,,");
  EXPECT_THAT(error_of(features_csv(kRows), ratings_csv(ratings)),
              HasSubstr("ratings from 2 raters (Q, R); choose one with --rater"));
  EXPECT_THAT(error_of("trial_id,subject_id,a,b\n\"t1,s1,1,2\n", ratings_csv(kRatings)),
              HasSubstr("unterminated quoted field"));
  EXPECT_THAT(error_of("trial_id,subject_id,a,b\nt1,s1,1\n", ratings_csv(kRatings)),
              HasSubstr("f.csv: row 2: 3 fields, header has 4"));
}
}  // namespace
