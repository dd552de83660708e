#pragma once
// Inter-rater reliability and agreement of the automated score with each rater, on an ordinal scale 1..K.
#include <optional>
#include <string>
#include <vector>

namespace eti::cohort {

enum class KappaWeights { unweighted, linear, quadratic };

/// Weighted Cohen's kappa of two raters over the same items: 1 - sum(w * observed) / sum(w * expected) with
/// disagreement weights w_ij = 0 / |i-j|/(K-1) / ((i-j)/(K-1))^2 and expected = outer product of the marginals.
/// Scores are 1..scale. Throws eti::Error on unequal lengths, no items, scores outside the scale, or when the
/// expected disagreement is zero (both raters constant on one level).
double weighted_kappa(const std::vector<int>& rater_a, const std::vector<int>& rater_b, int scale,
                      KappaWeights weights = KappaWeights::quadratic);

/// ICC(2,1) of Shrout & Fleiss (two-way random effects, absolute agreement, single rater) on a complete
/// items x raters table: (MSR - MSE) / (MSR + (k-1) MSE + k (MSC - MSE) / n). Needs n >= 2 items, k >= 2 raters.
double icc_2_1(const std::vector<std::vector<double>>& items_by_raters);

/// Krippendorff's alpha with the interval metric ((a-b)^2), missing ratings allowed (nullopt): 1 - D_o / D_e from
/// the coincidence matrix of the items with at least two ratings. Throws eti::Error when fewer than two pairable
/// values exist or every value is equal.
double krippendorff_alpha_interval(const std::vector<std::vector<std::optional<double>>>& items_by_raters);

/// Share of items where the two score lists agree exactly.
double exact_agreement(const std::vector<int>& a, const std::vector<int>& b);
}  // namespace eti::cohort
