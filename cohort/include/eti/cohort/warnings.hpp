#pragma once
// What a director must know before trusting a cohort's numbers: ratings that join no trial, trials nobody rated,
// agreement statistics and condition tests that rest on too few items or subjects. Each warning is one line, shown
// on the terminal and at the top of the report.
#include <map>
#include <string>
#include <vector>

#include "eti/cohort/compare.hpp"
#include "eti/cohort/outputs.hpp"
#include "eti/features/features.hpp"

namespace eti::cohort {
/// Below this many items an agreement statistic is shown with a caution (its confidence interval spans most of the
/// scale: a quadratic kappa over 5 items moves by ~0.2 when one rating changes).
inline constexpr int kMinimumAgreementItems = 10;
/// Below this many paired subjects a bootstrap p-value is shown with a caution: the bootstrap distribution of a mean
/// over a handful of subjects is too coarse (with 2 identical differences every resample equals the mean, so p is as
/// small as the resamples allow).
inline constexpr int kMinimumComparedSubjects = 10;

/// The warnings of a cohort analysis with the ratings it was given (empty ratings: none about ratings).
std::vector<std::string> cohort_warnings(const std::vector<features::FeatureRow>& rows,
                                         const std::map<std::string, std::map<std::string, int>>& ratings,
                                         const CohortAnalysis& analysis);

/// The warning about a comparison whose features have fewer than kMinimumComparedSubjects paired subjects (empty
/// when none has).
std::string comparison_warning(const std::vector<FeatureComparison>& rows);
}  // namespace eti::cohort
