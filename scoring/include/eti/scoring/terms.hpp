#pragma once
// Model terms: a feature, a left-closed piece of a feature (F * I(lower <= F < upper)), or the product of two.
#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

namespace eti::scoring {

struct TermFactor {
  std::string feature;
  std::optional<double> lower;  // inclusive bound of the piece; none = unbounded below
  std::optional<double> upper;  // exclusive bound of the piece; none = unbounded above

  bool is_piece() const { return lower.has_value() || upper.has_value(); }
  /// F * I(lower <= F < upper), or F for a linear factor.
  double value(double feature_value) const {
    if ((lower && feature_value < *lower) || (upper && feature_value >= *upper)) return 0.0;
    return feature_value;
  }
  /// e.g. "trial_time_s", "trial_time_s*I(24<=trial_time_s<36)", "yaw_rocking_deg*I(yaw_rocking_deg>=4.6)".
  std::string name() const;
};

struct Term {
  std::vector<TermFactor> factors;  // one (main effect) or two (interaction)
  /// Factors joined by " : ".
  std::string name() const;
  bool is_interaction() const { return factors.size() > 1; }
};

/// Number formatting used in names: shortest text that reads back as the same double, at most 10 significant
/// digits when that is exact enough for a label.
std::string format_cut(double value);

/// The term's column over a data matrix whose columns are `feature_names`; throws eti::Error when a feature is
/// missing.
Eigen::VectorXd term_column(const Term& term, const Eigen::MatrixXd& x, const std::vector<std::string>& feature_names);

/// The pieces of one feature for sorted breakpoints t1 < ... < tk: F*I(F<t1), F*I(t1<=F<t2), ..., F*I(F>=tk).
std::vector<Term> piece_terms(const std::string& feature, const std::vector<double>& breakpoints);
}  // namespace eti::scoring
