#include "eti/scoring/terms.hpp"

#include <fmt/format.h>

#include <charconv>

#include "eti/common/error.hpp"

namespace eti::scoring {

std::string format_cut(double value) {
  const std::string short_text = fmt::format("{:.10g}", value);
  if (std::stod(short_text) == value) return short_text;
  return fmt::format("{}", value);  // fmt's default is the shortest round-trip representation
}

std::string TermFactor::name() const {
  if (!is_piece()) return feature;
  if (lower && upper) return fmt::format("{0}*I({1}<={0}<{2})", feature, format_cut(*lower), format_cut(*upper));
  if (lower) return fmt::format("{0}*I({0}>={1})", feature, format_cut(*lower));
  return fmt::format("{0}*I({0}<{1})", feature, format_cut(*upper));
}

std::string Term::name() const {
  std::string text;
  for (const TermFactor& f : factors) text += (text.empty() ? "" : " : ") + f.name();
  return text;
}

Eigen::VectorXd term_column(const Term& term, const Eigen::MatrixXd& x, const std::vector<std::string>& feature_names) {
  Eigen::VectorXd column = Eigen::VectorXd::Ones(x.rows());
  for (const TermFactor& factor : term.factors) {
    Eigen::Index index = -1;
    for (std::size_t k = 0; k < feature_names.size(); ++k)
      if (feature_names[k] == factor.feature) index = static_cast<Eigen::Index>(k);
    if (index < 0)
      throw Error(fmt::format("term '{}' needs feature '{}', which is not in the data", term.name(), factor.feature));
    for (Eigen::Index i = 0; i < x.rows(); ++i) column[i] *= factor.value(x(i, index));
  }
  return column;
}

std::vector<Term> piece_terms(const std::string& feature, const std::vector<double>& breakpoints) {
  std::vector<Term> pieces;
  for (std::size_t k = 0; k <= breakpoints.size(); ++k) {
    TermFactor factor{feature, std::nullopt, std::nullopt};
    if (k > 0) factor.lower = breakpoints[k - 1];
    if (k < breakpoints.size()) factor.upper = breakpoints[k];
    pieces.push_back(Term{{factor}});
  }
  return pieces;
}
}  // namespace eti::scoring
