#include "eti/cohort/warnings.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <set>

namespace eti::cohort {
namespace {
// "a, b, c and 4 more"
std::string listed(const std::vector<std::string>& ids) {
  constexpr std::size_t kShown = 5;
  std::vector<std::string> shown(ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(std::min(kShown, ids.size())));
  std::string text = fmt::format("{}", fmt::join(shown, ", "));
  if (ids.size() > kShown) text += fmt::format(" and {} more", ids.size() - kShown);
  return text;
}

void rating_coverage(const std::vector<features::FeatureRow>& rows,
                     const std::map<std::string, std::map<std::string, int>>& ratings,
                     std::vector<std::string>* warnings) {
  std::set<std::string> trials;
  std::vector<std::string> unrated;
  for (const auto& row : rows) {
    if (!row.log_error.empty()) continue;
    trials.insert(row.trial_id);
    if (!ratings.contains(row.trial_id)) unrated.push_back(row.trial_id);
  }
  std::vector<std::string> unmatched;
  for (const auto& [trial, by_rater] : ratings)
    if (!trials.contains(trial)) unmatched.push_back(trial);
  if (!unmatched.empty())
    warnings->push_back(fmt::format("{} of {} rated trials are not in this cohort (ratings ignored): {}",
                                    unmatched.size(), ratings.size(), listed(unmatched)));
  if (!unrated.empty())
    warnings->push_back(
        fmt::format("{} of {} trials have no rating: {}", unrated.size(), trials.size(), listed(unrated)));
}

void agreement_sizes(const CohortAnalysis& analysis, std::vector<std::string>* warnings) {
  std::vector<std::string> small;
  for (const auto& a : analysis.agreement)
    if (a.items < kMinimumAgreementItems)
      small.push_back(fmt::format("{} {} ({} items)", a.statistic, a.raters, a.items));
  if (!small.empty())
    warnings->push_back(fmt::format("{} agreement statistics rest on fewer than {} items, so they say little: {}",
                                    small.size(), kMinimumAgreementItems, listed(small)));
}
}  // namespace

std::string comparison_warning(const std::vector<FeatureComparison>& rows) {
  int fewest = kMinimumComparedSubjects;
  for (const auto& r : rows) fewest = std::min(fewest, r.paired_subjects);
  if (fewest >= kMinimumComparedSubjects) return {};
  return fmt::format(
      "the condition comparison pairs as few as {} subjects (fewer than {}): its p-values are not to be trusted",
      fewest, kMinimumComparedSubjects);
}

std::vector<std::string> cohort_warnings(const std::vector<features::FeatureRow>& rows,
                                         const std::map<std::string, std::map<std::string, int>>& ratings,
                                         const CohortAnalysis& analysis) {
  std::vector<std::string> warnings;
  if (!ratings.empty()) rating_coverage(rows, ratings, &warnings);
  agreement_sizes(analysis, &warnings);
  if (analysis.comparison)
    if (std::string w = comparison_warning(*analysis.comparison); !w.empty()) warnings.push_back(std::move(w));
  return warnings;
}
}  // namespace eti::cohort
