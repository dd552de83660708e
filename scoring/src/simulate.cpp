#include "eti/scoring/simulate.hpp"

#include <fmt/format.h>

#include <cmath>
#include <random>

#include "eti/scoring/dataset.hpp"

namespace eti::scoring {
namespace {
int draw_category(std::mt19937_64& rng, const Eigen::VectorXd& thresholds, double eta) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double u = uniform(rng);
  for (Eigen::Index j = 0; j < thresholds.size(); ++j)
    if (u <= 1.0 / (1.0 + std::exp(-(thresholds[j] + eta)))) return static_cast<int>(j);
  return static_cast<int>(thresholds.size());
}
}  // namespace

SimulatedOrdinal simulate_ordinal(int subjects, int trials_per_subject, const Eigen::VectorXd& thresholds,
                                  const Eigen::VectorXd& coefficients, double subject_sd, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int n = subjects * trials_per_subject;
  const Eigen::Index p = coefficients.size();
  SimulatedOrdinal sim;
  sim.x.resize(n, p);
  for (int s = 0; s < subjects; ++s) {
    Eigen::VectorXd subject_mean(p);
    for (Eigen::Index k = 0; k < p; ++k) subject_mean[k] = 0.7 * normal(rng);
    const double effect = subject_sd * normal(rng);
    for (int t = 0; t < trials_per_subject; ++t) {
      const int i = s * trials_per_subject + t;
      for (Eigen::Index k = 0; k < p; ++k) sim.x(i, k) = subject_mean[k] + 0.7 * normal(rng);
      sim.category.push_back(draw_category(rng, thresholds, sim.x.row(i).dot(coefficients) + effect));
      sim.cluster.push_back(s);
    }
  }
  return sim;
}

SimulatedCohort simulate_cohort(int trials, int subjects, int scale, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const std::vector<std::string>& names = contract_feature_names();
  SimulatedCohort cohort;
  std::string& f = cohort.features_csv;
  f = "trial_id,subject_id,session_id,condition,outcome,features_version";
  for (const std::string& name : names) f += "," + name;
  f += ",na_reasons\n";
  cohort.ratings_csv = "rater_id,trial_id,score,scale,time_utc,comment\n";
  // Thresholds spread so that every level is used.
  Eigen::VectorXd thresholds(scale - 1);
  for (int j = 0; j < scale - 1; ++j) thresholds[j] = -1.5 + 3.0 * j / std::max(1, scale - 2);
  std::vector<double> skill(static_cast<std::size_t>(subjects));
  for (double& s : skill) s = normal(rng);
  for (int i = 0; i < trials; ++i) {
    const int subject = i % subjects;
    const double s = skill[static_cast<std::size_t>(subject)];
    const double force = std::max(0.5, 4.0 - 0.8 * s + 1.2 * normal(rng));
    const double time = std::max(8.0, 30.0 - 6.0 * s + 8.0 * normal(rng));
    const double yaw_rocking = std::max(0.2, 4.0 - 0.8 * s + 1.5 * normal(rng));
    const double attempts = 1 + std::floor(std::max(0.0, 0.6 - 0.4 * s + 0.7 * normal(rng)));
    const double head = 15 + 6 * normal(rng);
    const double glottic = std::clamp(70 + 10 * s + 12 * normal(rng), 5.0, 100.0);
    const double pitch_peaks = std::max(0.0, std::round(6 - s + 2 * normal(rng)));
    std::vector<double> v = {force,
                             0.5 * force + 0.3 * normal(rng),
                             std::max(1.0, 6 + normal(rng)),
                             std::max(0.5, 4 + 0.8 * normal(rng)),
                             pitch_peaks,
                             std::max(0.0, std::round(0.8 * pitch_peaks + 1.5 * normal(rng))),
                             std::max(0.5, 8 + 2 * normal(rng)),
                             yaw_rocking,
                             attempts,
                             time,
                             glottic,
                             0.6 * glottic + 5 * normal(rng),
                             std::max(0.1, 3 + normal(rng)),
                             std::max(0.05, 1.2 + 0.4 * normal(rng)),
                             head,
                             std::floor(std::max(0.0, 1 + 0.5 * normal(rng))),
                             std::floor(std::max(0.0, 0.5 + 0.7 * normal(rng)))};
    // Known score model (seed convention: positive -> lower score), with a breakpoint in time and yaw rocking.
    const double eta = 0.6 * (force - 4) + 1.0 * (attempts - 1) + 0.12 * (time - 30) + 0.1 * std::max(0.0, time - 36) +
                       0.5 * std::max(0.0, yaw_rocking - 4.6) - 0.02 * (glottic - 70);
    const int score = scale - draw_category(rng, thresholds, -eta);  // high eta -> low score
    const std::string trial = fmt::format("T{:05d}", i + 1);
    const std::string subject_id = fmt::format("S{:03d}", subject + 1);
    f += fmt::format("{},{},1,sim,trachea,1.0", trial, subject_id);
    for (double value : v) f += fmt::format(",{}", value);
    f += ",\n";
    cohort.ratings_csv += fmt::format("R1,{},{},{},2026-01-01T00:00:00Z,\n", trial, score, scale);
    (void)uniform;
  }
  return cohort;
}
}  // namespace eti::scoring
