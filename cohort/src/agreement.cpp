#include "eti/cohort/agreement.hpp"

#include <fmt/format.h>

#include <cmath>

#include "eti/common/error.hpp"

namespace eti::cohort {

double weighted_kappa(const std::vector<int>& rater_a, const std::vector<int>& rater_b, int scale,
                      KappaWeights weights) {
  if (rater_a.size() != rater_b.size()) throw Error("kappa: the two raters rated different numbers of items");
  if (rater_a.empty()) throw Error("kappa: no items rated by both raters");
  if (scale < 2) throw Error("kappa: the scale needs at least two points");
  const std::size_t k = static_cast<std::size_t>(scale);
  std::vector<double> observed(k * k, 0.0), margin_a(k, 0.0), margin_b(k, 0.0);
  for (std::size_t i = 0; i < rater_a.size(); ++i) {
    const int a = rater_a[i], b = rater_b[i];
    if (a < 1 || a > scale || b < 1 || b > scale)
      throw Error(fmt::format("kappa: item {} has a score outside 1..{}", i + 1, scale));
    observed[static_cast<std::size_t>(a - 1) * k + static_cast<std::size_t>(b - 1)] += 1;
    margin_a[static_cast<std::size_t>(a - 1)] += 1;
    margin_b[static_cast<std::size_t>(b - 1)] += 1;
  }
  const double n = static_cast<double>(rater_a.size());
  double disagree_observed = 0, disagree_expected = 0;
  for (std::size_t i = 0; i < k; ++i)
    for (std::size_t j = 0; j < k; ++j) {
      const double d = (static_cast<double>(i) - static_cast<double>(j)) / static_cast<double>(k - 1);
      const double w = weights == KappaWeights::unweighted ? (i == j ? 0.0 : 1.0)
                       : weights == KappaWeights::linear   ? std::fabs(d)
                                                           : d * d;
      disagree_observed += w * observed[i * k + j] / n;
      disagree_expected += w * (margin_a[i] / n) * (margin_b[j] / n);
    }
  if (!(disagree_expected > 0)) throw Error("kappa: undefined (no expected disagreement: both raters use one level)");
  return 1.0 - disagree_observed / disagree_expected;
}

double icc_2_1(const std::vector<std::vector<double>>& table) {
  const std::size_t n = table.size();
  if (n < 2) throw Error("ICC: needs at least two items");
  const std::size_t k = table[0].size();
  if (k < 2) throw Error("ICC: needs at least two raters");
  double grand = 0;
  for (const auto& row : table) {
    if (row.size() != k) throw Error("ICC: every item needs a rating by every rater");
    for (double v : row) {
      if (!std::isfinite(v)) throw Error("ICC: non-finite rating");
      grand += v;
    }
  }
  const double nd = static_cast<double>(n), kd = static_cast<double>(k);
  grand /= nd * kd;
  std::vector<double> row_mean(n, 0.0), col_mean(k, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < k; ++j) {
      row_mean[i] += table[i][j] / kd;
      col_mean[j] += table[i][j] / nd;
    }
  double ss_rows = 0, ss_cols = 0, ss_total = 0;
  for (double m : row_mean) ss_rows += kd * (m - grand) * (m - grand);
  for (double m : col_mean) ss_cols += nd * (m - grand) * (m - grand);
  for (const auto& row : table)
    for (double v : row) ss_total += (v - grand) * (v - grand);
  const double ss_error = ss_total - ss_rows - ss_cols;
  const double msr = ss_rows / (nd - 1), msc = ss_cols / (kd - 1), mse = ss_error / ((nd - 1) * (kd - 1));
  const double denominator = msr + (kd - 1) * mse + kd * (msc - mse) / nd;
  if (!(denominator > 0)) throw Error("ICC: undefined (no variance in the ratings)");
  return (msr - mse) / denominator;
}

double krippendorff_alpha_interval(const std::vector<std::vector<std::optional<double>>>& table) {
  // Pairable values: items with at least two ratings; each ordered pair within an item weighs 1/(m_u - 1).
  double n_pairable = 0, observed = 0;
  std::vector<double> values;
  for (const auto& item : table) {
    std::vector<double> v;
    for (const auto& r : item)
      if (r) v.push_back(*r);
    if (v.size() < 2) continue;
    const double m = static_cast<double>(v.size());
    for (std::size_t a = 0; a < v.size(); ++a)
      for (std::size_t b = 0; b < v.size(); ++b)
        if (a != b) observed += (v[a] - v[b]) * (v[a] - v[b]) / (m - 1);
    n_pairable += m;
    values.insert(values.end(), v.begin(), v.end());
  }
  if (n_pairable < 2) throw Error("Krippendorff's alpha: fewer than two pairable ratings");
  double expected = 0;
  for (std::size_t a = 0; a < values.size(); ++a)
    for (std::size_t b = 0; b < values.size(); ++b)
      if (a != b) expected += (values[a] - values[b]) * (values[a] - values[b]);
  expected /= n_pairable - 1;
  if (!(expected > 0)) throw Error("Krippendorff's alpha: undefined (every rating is equal)");
  // D_o = observed / n, D_e = expected / n: the n cancels.
  return 1.0 - observed / expected;
}

double exact_agreement(const std::vector<int>& a, const std::vector<int>& b) {
  if (a.size() != b.size() || a.empty()) throw Error("agreement: the score lists differ in length or are empty");
  std::size_t same = 0;
  for (std::size_t i = 0; i < a.size(); ++i) same += a[i] == b[i];
  return static_cast<double>(same) / static_cast<double>(a.size());
}
}  // namespace eti::cohort
