// A director is told, on the terminal and at the top of the report, when ratings join no trial, when trials have no
// rating, when an agreement statistic rests on fewer than 10 items and when a condition test pairs fewer than 10
// subjects; with enough of each the report says nothing of the kind.
#include "eti/cohort/warnings.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "eti/cohort/outputs.hpp"
#include "eti/cohort/report.hpp"

namespace {
using eti::features::Feature;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Not;
using Ratings = std::map<std::string, std::map<std::string, int>>;

const std::string kModel = std::string(ETI_SOURCE_DIR) + "/models/seed-table-6.2.json";

// Trial `index` of subject `subject` in `condition`; its time differs by trial so that the raters' scores matter.
eti::features::FeatureRow trial(int subject, int index, const std::string& condition = "term") {
  eti::features::FeatureRow row;
  row.trial_id = fmt::format("S{:02}-{}", subject, index);
  row.source = "cohort/" + row.trial_id + ".h5";
  row.subject_id = fmt::format("S{:02}", subject);
  row.session_id = "1";
  row.condition = condition;
  row.outcome = "trachea";
  for (std::size_t f = 0; f < eti::features::kFeatureCount; ++f) row.values[f] = 1.0;
  row[Feature::trial_time_s] = 10.0 + subject + index;
  row[Feature::glottic_open_max_pct] = 80.0;
  return row;
}

// `count` trials of subjects 1..count, each rated by R1 and R2 (R2 one point lower on every third).
void rated_cohort(int count, std::vector<eti::features::FeatureRow>* rows, Ratings* ratings) {
  for (int s = 1; s <= count; ++s) {
    rows->push_back(trial(s, 1));
    (*ratings)[rows->back().trial_id] = {{"R1", 1 + s % 3}, {"R2", std::max(1, 1 + s % 3 - (s % 3 == 0))}};
  }
}

eti::cohort::CohortAnalysis analyse(const std::vector<eti::features::FeatureRow>& rows, const Ratings& ratings,
                                    const std::optional<eti::cohort::CompareOptions>& compare = std::nullopt) {
  return eti::cohort::analyse_cohort(rows, eti::scoring::load_model(kModel), ratings, 10.0, compare);
}

TEST(CohortWarnings, RatingsOfOtherTrialsAndUnratedTrialsAreNamedWithTheirCounts) {
  std::vector<eti::features::FeatureRow> rows;
  Ratings ratings;
  rated_cohort(12, &rows, &ratings);
  for (int s = 13; s <= 19; ++s) rows.push_back(trial(s, 1));  // 7 trials nobody rated
  ratings["X-1"] = {{"R1", 2}};
  ratings["X-2"] = {{"R1", 3}};
  const auto analysis = analyse(rows, ratings);
  EXPECT_THAT(analysis.warnings,
              ElementsAre("2 of 14 rated trials are not in this cohort (ratings ignored): X-1, X-2",
                          "7 of 19 trials have no rating: S13-1, S14-1, S15-1, S16-1, S17-1 and 2 more"));
}

TEST(CohortWarnings, CalibrationOnlyRatingsLeaveNoAgreementAndSaySo) {
  std::vector<eti::features::FeatureRow> rows{trial(1, 1), trial(2, 1)};
  const Ratings calibration{{"CAL-1", {{"R1", 2}}}, {"CAL-2", {{"R1", 1}}}};
  const auto analysis = analyse(rows, calibration);
  EXPECT_THAT(analysis.agreement, IsEmpty());
  EXPECT_THAT(analysis.warnings,
              ElementsAre("2 of 2 rated trials are not in this cohort (ratings ignored): CAL-1, CAL-2",
                          "2 of 2 trials have no rating: S01-1, S02-1"));
  const std::string html = eti::cohort::html_report(rows, eti::scoring::load_model(kModel), analysis, {});
  EXPECT_THAT(html, HasSubstr("<h2>Warnings</h2>"));
  EXPECT_THAT(html, HasSubstr("No rating matches a trial of this cohort."));
}

TEST(CohortWarnings, AgreementOnFewerThanTenItemsIsCautionedAndOnTenIsNot) {
  std::vector<eti::features::FeatureRow> few_rows, enough_rows;
  Ratings few, enough;
  rated_cohort(4, &few_rows, &few);
  rated_cohort(eti::cohort::kMinimumAgreementItems, &enough_rows, &enough);
  const auto small = analyse(few_rows, few);
  ASSERT_EQ(small.warnings.size(), 1u);
  EXPECT_THAT(small.warnings[0], HasSubstr("agreement statistics rest on fewer than 10 items"));
  EXPECT_THAT(small.warnings[0], HasSubstr("weighted_kappa_quadratic R1|R2 (4 items)"));
  const std::string html = eti::cohort::html_report(few_rows, eti::scoring::load_model(kModel), small, {});
  EXPECT_THAT(html, HasSubstr("few items"));
  const auto large = analyse(enough_rows, enough);
  EXPECT_THAT(large.warnings, IsEmpty());
  EXPECT_FALSE(large.agreement.empty());
  for (const auto& a : large.agreement) EXPECT_EQ(a.items, 10) << a.statistic << " " << a.raters;
  const std::string quiet = eti::cohort::html_report(enough_rows, eti::scoring::load_model(kModel), large, {});
  EXPECT_THAT(quiet, Not(HasSubstr("<h2>Warnings</h2>")));
  EXPECT_THAT(quiet, Not(HasSubstr(">few items<")));
}

TEST(CohortWarnings, AComparisonOfTwoSubjectsCautionsItsPValues) {
  const std::vector<eti::features::FeatureRow> rows{trial(1, 1, "A"), trial(1, 2, "B"), trial(2, 1, "A"),
                                                    trial(2, 2, "B")};
  const eti::cohort::CompareOptions options{"condition", "A", "B", 999, 1};
  const auto comparison = eti::cohort::compare_conditions(rows, options);
  EXPECT_EQ(eti::cohort::comparison_warning(comparison),
            "the condition comparison pairs as few as 2 subjects (fewer than 10): its p-values are not to be trusted");
  const std::string table = eti::cohort::comparison_table(comparison, options);
  EXPECT_THAT(table, HasSubstr("few subjects"));
  EXPECT_THAT(table, HasSubstr("caution: the condition comparison pairs as few as 2 subjects"));
  const auto analysis = analyse(rows, {}, options);
  EXPECT_THAT(analysis.warnings, ElementsAre(HasSubstr("pairs as few as 2 subjects")));
}
TEST(CohortReport, TheTrialsTableHasEveryTrialWithItsProbabilitiesAndRatings) {
  std::vector<eti::features::FeatureRow> rows;
  Ratings ratings;
  rated_cohort(3, &rows, &ratings);
  rows.push_back(trial(4, 1));
  rows.back().outcome = "esophagus";
  const auto model = eti::scoring::load_model(kModel);
  const auto analysis = analyse(rows, ratings);
  const std::string html = eti::cohort::html_report(rows, model, analysis, {});
  EXPECT_THAT(html, HasSubstr("<summary>all 4 trials</summary>"));
  EXPECT_THAT(html, HasSubstr("<th>p(1)</th><th>p(2)</th><th>p(3)</th><th>R1</th><th>R2</th>"));
  const auto& s = analysis.scores[0];
  ASSERT_TRUE(s.scored);
  EXPECT_THAT(html,
              HasSubstr(fmt::format("<tr><td class=\"l\">S01-1</td><td class=\"l\">S01</td><td "
                                    "class=\"l\">trachea</td><td>{}</td><td>{:.2f}</td><td>{:.2f}</td><td>{:.2f}"
                                    "</td><td>2</td><td>2</td></tr>",
                                    s.predicted_score, s.probabilities[0], s.probabilities[1], s.probabilities[2])));
  EXPECT_THAT(html, HasSubstr("<tr class=\"not-trachea\"><td class=\"l\">S04-1</td><td class=\"l\">S04</td><td "
                              "class=\"l flag\">esophagus</td>"));
}
}  // namespace
