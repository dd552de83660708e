// eti cohort end to end on a synthetic cohort: 10 trainees x 5 trials from the analytic trial generator
// (features/synthetic_trial.hpp; the synthetic operator's recorded trials will replace it), skill per trainee, and
// ratings of two raters generated from a known rule of the trial duration (cohort/synthetic_cohort.hpp).
#include "eti/cohort/cohort.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "eti/cohort/agreement.hpp"
#include "eti/cohort/synthetic_cohort.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/features/features_csv.hpp"
#include "trial_log_fixture.hpp"

namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

const char* kOutputs[] = {"features.csv",  "scores.csv",  "trainees.csv", "flags.csv",
                          "agreement.csv", "report.html", "run.json"};

eti::cohort::CohortOptions options_for(const fs::path& logs, const fs::path& out) {
  eti::cohort::CohortOptions o;
  o.inputs = {logs};
  o.model = fs::path(ETI_SOURCE_DIR) / "models" / "seed-table-6.2.json";
  o.ratings = {logs / "ratings_R1.csv", logs / "ratings_R2.csv"};
  o.out = out;
  o.workers = 2;
  o.compare = eti::cohort::CompareOptions{"condition", "term", "preterm", 2000, 5};
  return o;
}

class CohortRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<eti::test::TempDir>();
    plans_ = eti::cohort::write_synthetic_cohort(dir() / "logs", eti::cohort::SyntheticCohortOptions{});
    // One bad log among the good ones: it must not stop the others.
    fs::create_directories(dir() / "logs" / "S99");
    eti::write_text_atomically(dir() / "logs" / "S99" / "broken.h5", "not an HDF5 file");
    summary_ = eti::cohort::run_cohort(options_for(dir() / "logs", dir() / "out"));
  }
  static void TearDownTestSuite() {
    plans_.clear();
    dir_.reset();  // removes the logs and outputs
  }
  static const fs::path& dir() { return dir_->path(); }
  static std::unique_ptr<eti::test::TempDir> dir_;
  static std::vector<eti::cohort::SyntheticTrialPlan> plans_;
  static eti::cohort::CohortSummary summary_;
};
std::unique_ptr<eti::test::TempDir> CohortRun::dir_;
std::vector<eti::cohort::SyntheticTrialPlan> CohortRun::plans_;
eti::cohort::CohortSummary CohortRun::summary_;

TEST_F(CohortRun, ExtractsScoresAndSummarisesEveryTrainee) {
  EXPECT_EQ(summary_.logs, 51u);
  EXPECT_EQ(summary_.unreadable, 1u);
  EXPECT_EQ(summary_.scored, 50u);
  const auto rows = eti::features::parse_features_csv(eti::read_text_file(dir() / "out" / "features.csv"));
  ASSERT_EQ(rows.size(), 51u);
  // The generator's durations come back as trial_time_s (placement at 0.83 T minus the first attempt at 0.05 T).
  for (const auto& row : rows) {
    if (!row.log_error.empty()) continue;
    const auto plan =
        std::find_if(plans_.begin(), plans_.end(), [&](const auto& p) { return p.trial_id == row.trial_id; });
    ASSERT_NE(plan, plans_.end());
    ASSERT_TRUE(row[eti::features::Feature::trial_time_s]);
    EXPECT_NEAR(*row[eti::features::Feature::trial_time_s], 0.78 * plan->duration_s, 0.1) << row.trial_id;
  }
  const auto scores = eti::parse_csv(eti::read_text_file(dir() / "out" / "scores.csv"), "scores");
  EXPECT_EQ(scores.rows.size(), 51u);
  const auto trainees = eti::parse_csv(eti::read_text_file(dir() / "out" / "trainees.csv"), "trainees");
  ASSERT_EQ(trainees.rows.size(), 10u);
  EXPECT_EQ(trainees.rows[0][trainees.column("subject_id")], "S01");
  EXPECT_EQ(trainees.rows[0][trainees.column("trials")], "5");
  EXPECT_EQ(trainees.rows[0][trainees.column("success_rate")], "0.8");  // first trial in the esophagus
  EXPECT_EQ(trainees.rows[9][trainees.column("success_rate")], "1");
}

TEST_F(CohortRun, FlagsEsophagealPlacementExcessiveForceAndTheUnreadableLog) {
  const std::string flags = eti::read_text_file(dir() / "out" / "flags.csv");
  EXPECT_THAT(flags, HasSubstr("S01-T01,S01,esophageal_placement"));
  EXPECT_THAT(flags, HasSubstr("unreadable_log"));
  // Peak gum force 4 N x (1 + 2 (1 - skill)) > 10 N only for the least skilled (skill < 0.25).
  EXPECT_THAT(flags, HasSubstr("S01-T01,S01,excessive_gum_force"));
  EXPECT_THAT(flags, ::testing::Not(HasSubstr("S10-T05,S10,excessive_gum_force")));
}

TEST_F(CohortRun, TheTwoTrialsInTheEsophagusCarryTheirOutcomeEverywhereTheyAreScored) {
  // The first trial of each trainee with base skill < 0.2 (S01, S02) ends in the esophagus; every other in the trachea.
  const auto scores = eti::parse_csv(eti::read_text_file(dir() / "out" / "scores.csv"), "scores");
  std::vector<std::string> not_in_trachea;
  for (const auto& row : scores.rows) {
    const std::string& outcome = row[scores.column("outcome")];
    if (row[scores.column("trial_id")] == "broken") {
      EXPECT_EQ(outcome, "NA");
      continue;
    }
    if (outcome == "trachea") continue;
    EXPECT_EQ(outcome, "esophagus");
    EXPECT_NE(row[scores.column("predicted_score")], "NA");
    EXPECT_THAT(row[scores.column("explanation")],
                ::testing::StartsWith("Tube not in the trachea (outcome esophagus: the tube ended in the esophagus); "
                                      "the score does not see the outcome. "));
    not_in_trachea.push_back(row[scores.column("trial_id")]);
  }
  EXPECT_EQ(not_in_trachea, (std::vector<std::string>{"S01-T01", "S02-T01"}));
  const std::string flags = eti::read_text_file(dir() / "out" / "flags.csv");
  EXPECT_THAT(flags, HasSubstr("S02-T01,S02,esophageal_placement,Tube not in the trachea (outcome esophagus"));
  const std::string report = eti::read_text_file(dir() / "out" / "report.html");
  EXPECT_THAT(report, HasSubstr("2 of the 50 scored trials did not end with the tube in the trachea"));
  EXPECT_THAT(report, HasSubstr("<tr class=\"not-trachea\"><td class=\"l\">S01-T01</td>"));
  EXPECT_EQ(report.find("<tr class=\"not-trachea\"><td class=\"l\">S03-T01</td>"), std::string::npos);
}

TEST_F(CohortRun, FlagsFeaturesOutsideTheModelsTrainingRange) {
  // The seed model with a training range of trial_time_s of [0, 30] s: longer trials are extrapolations.
  nlohmann::json model =
      nlohmann::json::parse(eti::read_text_file(fs::path(ETI_SOURCE_DIR) / "models" / "seed-table-6.2.json"));
  bool set = false;
  for (auto& feature : model.at("features"))
    if (feature.at("name") == "trial_time_s") {
      feature["training_min"] = 0.0;
      feature["training_max"] = 30.0;
      set = true;
    }
  ASSERT_TRUE(set);
  eti::write_text_atomically(dir() / "ranged-model.json", model.dump());
  auto o = options_for(dir() / "logs", dir() / "ranged");
  o.model = dir() / "ranged-model.json";
  o.cache = dir() / "out" / "cache";
  const auto summary = eti::cohort::run_cohort(o);
  EXPECT_EQ(summary.cached, 50u);
  const auto rows = eti::features::parse_features_csv(eti::read_text_file(dir() / "ranged" / "features.csv"));
  const std::string flags = eti::read_text_file(dir() / "ranged" / "flags.csv");
  int outside = 0;
  for (const auto& row : rows) {
    if (!row.log_error.empty()) continue;
    const bool beyond = *row[eti::features::Feature::trial_time_s] > 30.0;
    outside += beyond;
    EXPECT_EQ(flags.find(row.trial_id + "," + row.subject_id + ",extrapolated") != std::string::npos, beyond)
        << row.trial_id;
  }
  EXPECT_GT(outside, 5);
  EXPECT_LT(outside, 45);
}

TEST_F(CohortRun, RaterAgreementMatchesTheKnownRule) {
  std::vector<int> r1, r2;
  for (const auto& p : plans_) r1.push_back(p.rater_scores[0]), r2.push_back(p.rater_scores[1]);
  const double kappa = eti::cohort::weighted_kappa(r1, r2, 3);
  const auto agreement = eti::parse_csv(eti::read_text_file(dir() / "out" / "agreement.csv"), "agreement");
  bool found = false;
  for (const auto& row : agreement.rows)
    if (row[0] == "weighted_kappa_quadratic" && row[1] == "R1|R2") {
      found = true;
      EXPECT_EQ(row[2], "50");
      EXPECT_NEAR(std::stod(row[3]), kappa, 1e-5);
    }
  EXPECT_TRUE(found);
  const std::string text = eti::read_text_file(dir() / "out" / "agreement.csv");
  EXPECT_THAT(text, HasSubstr("icc_2_1,R1|R2,50,"));
  EXPECT_THAT(text, HasSubstr("krippendorff_alpha_interval,R1|R2,50,"));
  EXPECT_THAT(text, HasSubstr("weighted_kappa_quadratic,automated|R1,50,"));
}

TEST_F(CohortRun, ReportIsSelfContainedWithTablesAndCharts) {
  const std::string html = eti::read_text_file(dir() / "out" / "report.html");
  EXPECT_THAT(html, HasSubstr("<table id=\"overview\">"));
  EXPECT_THAT(html, HasSubstr("<table id=\"flags\">"));
  EXPECT_THAT(html, HasSubstr("<table id=\"agreement\">"));
  EXPECT_THAT(html, HasSubstr("<table id=\"compare\">"));
  // 1 distribution + 10 learning curves + 10 feature charts, all embedded.
  std::size_t images = 0;
  for (std::size_t at = html.find("src=\"data:image/png;base64,iVBOR"); at != std::string::npos;
       at = html.find("src=\"data:image/png;base64,iVBOR", at + 1))
    ++images;
  EXPECT_EQ(images, 21u);
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
}

TEST_F(CohortRun, RerunComesFromTheCacheAndWritesTheSameFiles) {
  std::map<std::string, std::string> before;
  for (const char* f : kOutputs) before[f] = eti::read_text_file(dir() / "out" / f);
  const auto again = eti::cohort::run_cohort(options_for(dir() / "logs", dir() / "out"));
  EXPECT_EQ(again.cached, 50u);  // the unreadable log is retried, never cached
  EXPECT_EQ(again.extracted, 1u);
  for (const char* f : kOutputs) EXPECT_EQ(eti::read_text_file(dir() / "out" / f), before[f]) << f;
}

TEST_F(CohortRun, ShardsMergedGiveTheSingleMachineOutputs) {
  std::vector<fs::path> shard_dirs;
  for (int i = 0; i < 3; ++i) {
    auto o = options_for(dir() / "logs", dir() / fmt::format("shard{}", i));
    o.shard = eti::cohort::Shard{i, 3};
    const auto s = eti::cohort::run_cohort(o);
    EXPECT_EQ(s.logs, 17u);  // 51 logs, every third
    EXPECT_FALSE(fs::exists(dir() / fmt::format("shard{}", i) / "scores.csv"));
    shard_dirs.push_back(dir() / fmt::format("shard{}", i));
  }
  auto o = options_for(dir() / "logs", dir() / "merged");
  eti::cohort::merge_cohort(shard_dirs, o);
  for (const char* f : {"features.csv", "scores.csv", "trainees.csv", "flags.csv", "agreement.csv"})
    EXPECT_EQ(eti::read_text_file(dir() / "merged" / f), eti::read_text_file(dir() / "out" / f)) << f;
  // A missing shard is an error, not a silently smaller cohort.
  EXPECT_THROW(eti::cohort::merge_cohort({shard_dirs[0], shard_dirs[1]}, o), eti::Error);
}

TEST(CohortOptions, ShardParsingAndMissingModel) {
  EXPECT_EQ(eti::cohort::parse_shard("2/5").index, 2);
  EXPECT_EQ(eti::cohort::parse_shard("2/5").count, 5);
  EXPECT_THROW(eti::cohort::parse_shard("5/5"), eti::Error);
  EXPECT_THROW(eti::cohort::parse_shard("x"), eti::Error);
  EXPECT_THROW(eti::cohort::parse_shard("1/2/3"), eti::Error);
  eti::test::TempDir dir;
  eti::cohort::CohortOptions o;
  o.inputs = {dir.path()};
  o.model = dir / "missing.json";
  o.out = dir / "out";
  EXPECT_THROW(eti::cohort::run_cohort(o), eti::Error);
  // A folder that does not exist is an error, not a cohort of one unreadable log.
  o.model = fs::path(ETI_SOURCE_DIR) / "models" / "seed-table-6.2.json";
  o.inputs = {dir / "no-such-folder"};
  try {
    eti::cohort::run_cohort(o);
    ADD_FAILURE() << "no error for a missing input folder";
  } catch (const eti::Error& error) {
    EXPECT_THAT(error.what(), HasSubstr("no-such-folder: no such folder or trial log"));
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "run.json"));
}
}  // namespace

namespace {
// A shard manifest with a key missing or of the wrong type is one error naming it, not an internal error.
TEST(CohortMerge, AMalformedShardManifestIsOneErrorNamingIt) {
  eti::test::TempDir dir;
  fs::create_directories(dir / "s0");
  eti::write_text_atomically(dir / "s0" / "features.csv", "");
  for (const char* manifest : {R"({"schema": "eti-cohort-shard", "of": "two", "shard": 0})",
                               R"({"schema": "eti-cohort-shard", "shard": 0})", R"([1, 2])"}) {
    eti::write_text_atomically(dir / "s0" / "shard.json", manifest);
    try {
      eti::cohort::merge_cohort({dir / "s0"}, {});
      ADD_FAILURE() << manifest << " was merged";
    } catch (const eti::Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind((dir / "s0" / "shard.json").string() + ": ", 0), 0U) << e.what();
    }
  }
}
}  // namespace
