#pragma once
// Comparing two conditions as the seed's validation study does (tables 5.4-5.6): per feature, mean +- SD over the
// trials of each condition, and a seeded bootstrap paired mean test over subjects.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "eti/features/features.hpp"

namespace eti::cohort {

struct CompareOptions {
  std::string by = "condition";  // the id column that names the condition: condition, session_id or outcome
  std::string level_a, level_b;
  int resamples = 10000;
  std::uint64_t seed = 20261212;
};

struct FeatureComparison {
  std::string feature;
  std::string unit;
  int trials_a = 0, trials_b = 0;
  double mean_a = 0, sd_a = 0, mean_b = 0, sd_b = 0;  // over trials (NaN when a condition has none)
  int paired_subjects = 0;                            // subjects with at least one non-NA trial in both conditions
  double mean_difference = 0;  // mean over paired subjects of (subject mean in A - subject mean in B)
  std::optional<double> p;     // two-sided bootstrap p; nullopt with fewer than two paired subjects
};

/// Paired bootstrap test of H0: E[d] = 0 for per-subject differences d: resample the centred differences
/// d - mean(d) with replacement `resamples` times; p = (1 + #{|mean*| >= |mean(d)|}) / (resamples + 1).
double bootstrap_paired_p(const std::vector<double>& differences, int resamples, std::uint64_t seed);

/// Every feature of the contract, in contract order. Throws eti::Error for an unknown `by` column, a level with
/// no trials, or resamples < 1.
std::vector<FeatureComparison> compare_conditions(const std::vector<features::FeatureRow>& rows,
                                                  const CompareOptions& options);

/// Fixed-width text table with a header line that states the test, the resamples and the seed.
std::string comparison_table(const std::vector<FeatureComparison>& rows, const CompareOptions& options);
}  // namespace eti::cohort
