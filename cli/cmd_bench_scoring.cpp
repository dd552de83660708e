// eti bench scoring: timings of one fit, the whole pipeline and scoring throughput on simulated cohorts of
// 81, ~1,000 and ~10,000 trials, printed against the issue-10 targets.
#include <fmt/format.h>

#include <chrono>
#include <iostream>

#include "eti/scoring/pipeline.hpp"
#include "eti/scoring/score.hpp"
#include "eti/scoring/simulate.hpp"
#include "registry.hpp"

namespace {
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

struct BenchOptions {
  std::vector<int> trials = {81, 1000, 10000};
  int repeats = 3;
};

void run_bench(const BenchOptions& o) {
  using namespace eti::scoring;
  std::cout << fmt::format("{:>7} {:>8} {:>11} {:>7} {:>10} {:>13} {:>10} {:>14}  {}\n", "trials", "subjects",
                           "terms(best)", "|S|", "fit [ms]", "pipeline [s]", "target [s]", "score [tr/s]", "verdict");
  for (int n : o.trials) {
    const int subjects = n <= 100 ? 20 : n <= 2000 ? 100 : 500;
    const SimulatedCohort cohort = simulate_cohort(n, subjects, 3, 20260101 + static_cast<std::uint64_t>(n));
    TrainingOptions training;
    training.scale = 3;
    PipelineOptions options;
    double pipeline_s = 1e300;
    PipelineResult result;
    TrainingData data;
    for (int r = 0; r < o.repeats; ++r) {
      const auto start = Clock::now();
      data = make_training_data(parse_csv(cohort.features_csv, "features"), parse_csv(cohort.ratings_csv, "ratings"),
                                training);
      result = run_pipeline(data, options);
      pipeline_s = std::min(pipeline_s, seconds_since(start));
    }
    // One fit: the chosen model on all trials, with the robust covariance.
    const auto terms = result.best_terms();
    Eigen::MatrixXd design(data.x.rows(), static_cast<Eigen::Index>(terms.size()));
    for (std::size_t k = 0; k < terms.size(); ++k)
      design.col(static_cast<Eigen::Index>(k)) = term_column(terms[k], data.x, data.feature_names);
    double fit_s = 1e300;
    for (int r = 0; r < 5 * o.repeats; ++r) {
      const auto start = Clock::now();
      const OrdinalFit fit = fit_ordinal(design, data.category, data.levels(), data.cluster);
      fit_s = std::min(fit_s, seconds_since(start));
    }
    // Scoring: parse the features CSV, score with explanations, format the output CSV.
    const ScoringModel model = model_from_pipeline(result, data, options, "R1", "bench");
    const int score_repeats = std::max(1, 200000 / n);
    const auto start = Clock::now();
    std::size_t bytes = 0;
    for (int r = 0; r < score_repeats; ++r) {
      const FeatureTable table =
          read_feature_table(parse_csv(cohort.features_csv, "features"), model_feature_names(model));
      bytes += scores_to_csv(model, score_trials(model, table)).size();
    }
    const double score_rate = static_cast<double>(n) * score_repeats / seconds_since(start);
    const double target = n <= 100 ? 0.1 : n <= 2000 ? 1.0 : 10.0;
    const bool ok = pipeline_s < target && score_rate >= 1e5;
    std::cout << fmt::format("{:>7} {:>8} {:>11} {:>7} {:>10.3f} {:>13.3f} {:>10.1f} {:>14.0f}  {}\n", n, subjects,
                             terms.size(), result.models.size(), 1e3 * fit_s, pipeline_s, target, score_rate,
                             ok ? "meets targets" : "MISSES target");
    (void)bytes;
  }
  std::cout << "targets: pipeline < 0.1 s (81), < 1 s (~1,000), < 10 s (~10,000); scoring >= 100,000 trials/s "
               "(CSV parse + score + explanation + CSV format). Times are the best of the repeats.\n";
}

const eti::cli::Registration registration("bench scoring", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto o = std::make_shared<BenchOptions>();
  CLI::App* c = bench.add_subcommand("scoring", "Time the scoring pipeline on simulated cohorts");
  c->add_option("--trials", o->trials, "cohort sizes")->capture_default_str();
  c->add_option("--repeats", o->repeats, "repetitions (best time is reported)")->capture_default_str();
  c->callback([o] { run_bench(*o); });
});
}  // namespace
