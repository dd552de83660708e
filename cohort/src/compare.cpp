#include "eti/cohort/compare.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>

#include "eti/cohort/warnings.hpp"
#include "eti/common/error.hpp"

namespace eti::cohort {
namespace {
const std::string& id_value(const features::FeatureRow& row, const std::string& by) {
  if (by == "condition") return row.condition;
  if (by == "session_id") return row.session_id;
  if (by == "outcome") return row.outcome;
  if (by == "subject_id") return row.subject_id;
  throw Error(fmt::format("compare: unknown column '{}' (use condition, session_id or outcome)", by));
}

void mean_sd(const std::vector<double>& v, double* mean, double* sd) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (v.empty()) {
    *mean = *sd = nan;
    return;
  }
  double sum = 0;
  for (double x : v) sum += x;
  *mean = sum / static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - *mean) * (x - *mean);
  *sd = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : nan;  // sample SD
}
}  // namespace

double bootstrap_paired_p(const std::vector<double>& differences, int resamples, std::uint64_t seed) {
  if (resamples < 1) throw Error("compare: the number of bootstrap resamples must be >= 1");
  if (differences.size() < 2) throw Error("compare: the paired test needs at least two subjects");
  double mean = 0;
  for (double d : differences) mean += d;
  mean /= static_cast<double>(differences.size());
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, differences.size() - 1);
  int extreme = 0;
  // Tolerance so that a resample equal to the observed mean up to rounding counts as extreme.
  const double threshold = std::fabs(mean) * (1 - 1e-12);
  for (int r = 0; r < resamples; ++r) {
    double sum = 0;
    for (std::size_t i = 0; i < differences.size(); ++i) sum += differences[pick(rng)] - mean;
    if (std::fabs(sum / static_cast<double>(differences.size())) >= threshold) ++extreme;
  }
  return (1.0 + extreme) / (1.0 + resamples);
}

std::vector<FeatureComparison> compare_conditions(const std::vector<features::FeatureRow>& rows,
                                                  const CompareOptions& options) {
  if (options.resamples < 1) throw Error("compare: the number of bootstrap resamples must be >= 1");
  int count_a = 0, count_b = 0;
  for (const auto& row : rows) {
    const std::string& level = id_value(row, options.by);
    count_a += level == options.level_a;
    count_b += level == options.level_b;
  }
  if (rows.empty()) (void)id_value(features::FeatureRow{}, options.by);  // validates `by`
  if (count_a == 0) throw Error(fmt::format("compare: no trial has {} = '{}'", options.by, options.level_a));
  if (count_b == 0) throw Error(fmt::format("compare: no trial has {} = '{}'", options.by, options.level_b));
  std::vector<FeatureComparison> out;
  for (std::size_t f = 0; f < features::kFeatureCount; ++f) {
    FeatureComparison c;
    c.feature = std::string(features::kFeatureColumns[f].name);
    c.unit = std::string(features::kFeatureColumns[f].unit);
    std::vector<double> a, b;
    std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_subject;  // sorted: fixed order
    for (const auto& row : rows) {
      if (!row.values[f]) continue;
      const std::string& level = id_value(row, options.by);
      if (level == options.level_a) {
        a.push_back(*row.values[f]);
        by_subject[row.subject_id].first.push_back(*row.values[f]);
      } else if (level == options.level_b) {
        b.push_back(*row.values[f]);
        by_subject[row.subject_id].second.push_back(*row.values[f]);
      }
    }
    c.trials_a = static_cast<int>(a.size());
    c.trials_b = static_cast<int>(b.size());
    mean_sd(a, &c.mean_a, &c.sd_a);
    mean_sd(b, &c.mean_b, &c.sd_b);
    std::vector<double> differences;
    for (const auto& [subject, pair] : by_subject) {
      if (pair.first.empty() || pair.second.empty()) continue;
      double ma = 0, mb = 0, unused = 0;
      mean_sd(pair.first, &ma, &unused);
      mean_sd(pair.second, &mb, &unused);
      differences.push_back(ma - mb);
    }
    c.paired_subjects = static_cast<int>(differences.size());
    if (!differences.empty()) {
      double unused = 0;
      mean_sd(differences, &c.mean_difference, &unused);
    }
    // One seed per feature (seed + column index) so that each row is reproducible on its own.
    if (differences.size() >= 2) c.p = bootstrap_paired_p(differences, options.resamples, options.seed + f);
    out.push_back(std::move(c));
  }
  return out;
}

std::string comparison_table(const std::vector<FeatureComparison>& rows, const CompareOptions& options) {
  std::string text = fmt::format(
      "{} = {} vs {}: mean ± SD over trials; p: two-sided bootstrap paired mean test over subjects (subject means, "
      "{} resamples, seed {} + feature index)\n",
      options.by, options.level_a, options.level_b, options.resamples, options.seed);
  text +=
      fmt::format("{:<28} {:>22} {:>22} {:>9} {:>8}\n", "feature", options.level_a, options.level_b, "subjects", "p");
  for (const auto& r : rows) {
    const std::string a = fmt::format("{:.3g} ± {:.3g}", r.mean_a, r.sd_a);
    const std::string b = fmt::format("{:.3g} ± {:.3g}", r.mean_b, r.sd_b);
    const std::string p = r.p ? (*r.p < 0.001 ? std::string("<0.001") : fmt::format("{:.3f}", *r.p)) : "NA";
    text += fmt::format("{:<28} {:>22} {:>22} {:>9} {:>8}{}\n", r.feature, a, b, r.paired_subjects, p,
                        r.paired_subjects < kMinimumComparedSubjects ? "  few subjects" : "");
  }
  if (const std::string warning = comparison_warning(rows); !warning.empty()) text += "caution: " + warning + "\n";
  return text;
}
}  // namespace eti::cohort
