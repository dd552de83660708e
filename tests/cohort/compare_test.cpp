// The condition comparison: mean ± SD by hand, and the bootstrap's p in its two exactly known limits.
#include "eti/cohort/compare.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "eti/common/error.hpp"

namespace {
using eti::features::Feature;
using eti::features::FeatureRow;

FeatureRow row(const std::string& subject, const std::string& condition, double time_s) {
  FeatureRow r;
  r.trial_id = subject + condition + std::to_string(time_s);
  r.subject_id = subject;
  r.condition = condition;
  r.set(Feature::trial_time_s, time_s);
  return r;
}

TEST(BootstrapPairedP, KnownLimits) {
  // Identical differences: every centred resample has mean 0 < |1|, so p = 1 / (R + 1).
  EXPECT_DOUBLE_EQ(eti::cohort::bootstrap_paired_p({1, 1, 1, 1}, 999, 3), 1.0 / 1000.0);
  // Mean difference 0: every resample is at least as extreme, p = 1.
  EXPECT_DOUBLE_EQ(eti::cohort::bootstrap_paired_p({-1, 1, -2, 2}, 999, 3), 1.0);
  // Seeded: the same call gives the same p; a clear shift gives a small p, noise a large one.
  const std::vector<double> shifted = {2.1, 1.8, 2.5, 1.9, 2.2, 0.4, 2.8, 1.7};
  EXPECT_EQ(eti::cohort::bootstrap_paired_p(shifted, 2000, 9), eti::cohort::bootstrap_paired_p(shifted, 2000, 9));
  EXPECT_LT(eti::cohort::bootstrap_paired_p(shifted, 2000, 9), 0.01);
  EXPECT_GT(eti::cohort::bootstrap_paired_p({0.3, -0.5, 0.2, -0.1, 0.4, -0.3}, 2000, 9), 0.3);
  EXPECT_THROW(eti::cohort::bootstrap_paired_p({1.0}, 100, 1), eti::Error);
  EXPECT_THROW(eti::cohort::bootstrap_paired_p({1.0, 2.0}, 0, 1), eti::Error);
}

TEST(CompareConditions, MeanSdOverTrialsAndPairsOverSubjects) {
  // A: 10, 20 (S1), 30 (S2) -> mean 20, SD 10. B: 12 (S1), 40 (S2), 50 (S3, unpaired) -> mean 34, SD sqrt((22² + 6² +
  // 16²)/2) = sqrt(388). Paired subject means: S1 15 - 12 = 3, S2 30 - 40 = -10 -> mean difference -3.5 over 2
  // subjects.
  const std::vector<FeatureRow> rows = {row("S1", "A", 10), row("S1", "A", 20), row("S2", "A", 30),
                                        row("S1", "B", 12), row("S2", "B", 40), row("S3", "B", 50)};
  const auto result = eti::cohort::compare_conditions(rows, {"condition", "A", "B", 500, 1});
  const auto& time = result[static_cast<std::size_t>(Feature::trial_time_s)];
  EXPECT_EQ(time.feature, "trial_time_s");
  EXPECT_EQ(time.trials_a, 3);
  EXPECT_EQ(time.trials_b, 3);
  EXPECT_DOUBLE_EQ(time.mean_a, 20);
  EXPECT_DOUBLE_EQ(time.sd_a, 10);
  EXPECT_DOUBLE_EQ(time.mean_b, 34);
  EXPECT_NEAR(time.sd_b, std::sqrt(388.0), 1e-12);
  EXPECT_EQ(time.paired_subjects, 2);
  EXPECT_DOUBLE_EQ(time.mean_difference, -3.5);
  ASSERT_TRUE(time.p.has_value());
  // Features with no values: no trials, no p.
  const auto& force = result[static_cast<std::size_t>(Feature::gum_force_max_N)];
  EXPECT_EQ(force.trials_a, 0);
  EXPECT_FALSE(force.p.has_value());
  EXPECT_THROW(eti::cohort::compare_conditions(rows, {"condition", "A", "C", 500, 1}), eti::Error);
  EXPECT_THROW(eti::cohort::compare_conditions(rows, {"colour", "A", "B", 500, 1}), eti::Error);
}
}  // namespace
