#pragma once
// Simulated data with a known model, for tests and `eti bench scoring`.
#include <Eigen/Dense>
#include <cstdint>
#include <string>
#include <vector>

namespace eti::scoring {

/// Draws from a known cumulative-logit model: x ~ N(0,1) columns (with an optional shared subject effect in x
/// so that clustering matters), Y from logit P(Y <= j) = thresholds_j + coefficients'x (+ subject random effect
/// on the logit with sd `subject_sd`).
struct SimulatedOrdinal {
  Eigen::MatrixXd x;
  std::vector<int> category;
  std::vector<int> cluster;
};
SimulatedOrdinal simulate_ordinal(int subjects, int trials_per_subject, const Eigen::VectorXd& thresholds,
                                  const Eigen::VectorXd& coefficients, double subject_sd, std::uint64_t seed);

/// A synthetic cohort in the features-CSV and ratings-CSV formats (the 17 contract features), with the score
/// drawn from a known model that has piecewise and linear terms, so the whole pipeline has something to find.
struct SimulatedCohort {
  std::string features_csv;
  std::string ratings_csv;
};
SimulatedCohort simulate_cohort(int trials, int subjects, int scale, std::uint64_t seed);
}  // namespace eti::scoring
