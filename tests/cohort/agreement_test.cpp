// Agreement statistics against hand-computed examples (worked out in the comments) and a published table.
#include "eti/cohort/agreement.hpp"

#include <gtest/gtest.h>

#include "eti/common/error.hpp"

namespace {
using eti::cohort::KappaWeights;

// Rater A: 1 1 2 2 3 3, rater B: 1 2 2 3 3 3 (scale 3). Margins A = (1/3, 1/3, 1/3), B = (1/6, 2/6, 3/6).
// Quadratic weights 0, 1/4, 1: observed disagreement (1/4 + 1/4)/6 = 1/12; expected
// 1/3 * [(2/6)/4 + 3/6 + (1/6)/4 + (3/6)/4 + 1/6 + (2/6)/4] = 1/3; kappa = 1 - (1/12)/(1/3) = 0.75.
// Unweighted: observed 2/6, expected 1 - 1/3 (1/6 + 2/6 + 3/6) = 2/3; kappa = 0.5.
// Linear weights 0, 1/2, 1: observed 1/6; expected 1/3 [ (2/6)/2 + 3/6 + (1/6)/2 + (3/6)/2 + 1/6 + (2/6)/2 ]
// = 1/3 * 4/3 = 4/9; kappa = 1 - (1/6)/(4/9) = 5/8.
TEST(WeightedKappa, MatchesTheHandComputedExample) {
  const std::vector<int> a = {1, 1, 2, 2, 3, 3}, b = {1, 2, 2, 3, 3, 3};
  EXPECT_NEAR(eti::cohort::weighted_kappa(a, b, 3, KappaWeights::quadratic), 0.75, 1e-12);
  EXPECT_NEAR(eti::cohort::weighted_kappa(a, b, 3, KappaWeights::unweighted), 0.5, 1e-12);
  EXPECT_NEAR(eti::cohort::weighted_kappa(a, b, 3, KappaWeights::linear), 5.0 / 8.0, 1e-12);
  EXPECT_NEAR(eti::cohort::weighted_kappa(a, a, 3), 1.0, 1e-12);
  EXPECT_NEAR(eti::cohort::exact_agreement(a, b), 4.0 / 6.0, 1e-12);
}

TEST(WeightedKappa, RejectsBadInput) {
  EXPECT_THROW(eti::cohort::weighted_kappa({1, 2}, {1}, 3), eti::Error);
  EXPECT_THROW(eti::cohort::weighted_kappa({1, 4}, {1, 2}, 3), eti::Error);
  EXPECT_THROW(eti::cohort::weighted_kappa({2, 2}, {2, 2}, 3), eti::Error);  // no expected disagreement
  EXPECT_THROW(eti::cohort::weighted_kappa({}, {}, 3), eti::Error);
}

// Shrout & Fleiss (1979), table 2: 6 targets x 4 judges; their ICC(2,1) is 0.29. By hand: grand mean 5.2917,
// SS rows 56.2083 (MSR 11.2417), SS columns 97.4583 (MSC 32.4861), SS error 15.2917 (MSE 1.01944);
// ICC = (11.2417 - 1.01944) / (11.2417 + 3 * 1.01944 + 4 (32.4861 - 1.01944) / 6) = 0.28976.
TEST(Icc21, MatchesShroutAndFleiss) {
  const std::vector<std::vector<double>> table = {{9, 2, 5, 8}, {6, 1, 3, 2},  {8, 4, 6, 8},
                                                  {7, 1, 2, 6}, {10, 5, 6, 9}, {6, 2, 4, 7}};
  EXPECT_NEAR(eti::cohort::icc_2_1(table), 0.28976, 5e-5);
  EXPECT_THROW(eti::cohort::icc_2_1({{1, 2}}), eti::Error);
  EXPECT_THROW(eti::cohort::icc_2_1({{1, 2}, {1}}), eti::Error);
}

// Items (1,1), (2,3), (3,3), (1,missing): pairable values 1 1 2 3 3 3 (n = 6). Observed: item 2 gives two
// ordered pairs of squared difference 1 over (m-1) = 1, so D_o = 2/6. Expected: ordered pairs of all six values,
// sum 58 (unordered: 1-2 twice, 1-3 six times x 4, 2-3 three times), D_e = 58 / (6 * 5). alpha = 1 - D_o/D_e = 24/29.
TEST(KrippendorffAlpha, MatchesTheHandComputedExampleWithAMissingRating) {
  const std::vector<std::vector<std::optional<double>>> table = {{1, 1}, {2, 3}, {3, 3}, {1, std::nullopt}};
  EXPECT_NEAR(eti::cohort::krippendorff_alpha_interval(table), 24.0 / 29.0, 1e-12);
  EXPECT_THROW(eti::cohort::krippendorff_alpha_interval({{1, std::nullopt}}), eti::Error);
  EXPECT_THROW(eti::cohort::krippendorff_alpha_interval({{2, 2}, {2, 2}}), eti::Error);
}

// With two raters, the interval alpha equals the quadratic-weighted kappa computed with pooled marginals
// (Scott's pi form) up to the (n-1)/n small-sample factor: a structural cross-check between the two codes.
TEST(KrippendorffAlpha, AgreesWithPooledQuadraticKappaForTwoRaters) {
  const std::vector<int> a = {1, 1, 2, 2, 3, 3, 2, 1}, b = {1, 2, 2, 3, 3, 3, 2, 2};
  std::vector<std::vector<std::optional<double>>> table;
  double mean = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    table.push_back({static_cast<double>(a[i]), static_cast<double>(b[i])});
    mean += (a[i] + b[i]) / 16.0;
  }
  // D_o: mean squared difference within items; D_e: 2 * pooled variance with denominator 2n - 1.
  double d_o = 0, ss = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    d_o += (a[i] - b[i]) * (a[i] - b[i]) / 8.0;
    ss += (a[i] - mean) * (a[i] - mean) + (b[i] - mean) * (b[i] - mean);
  }
  const double d_e = 2 * ss / 15.0;
  EXPECT_NEAR(eti::cohort::krippendorff_alpha_interval(table), 1 - d_o / d_e, 1e-12);
}
}  // namespace
