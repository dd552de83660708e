// eti bench scoring: timings of one fit, the whole pipeline at 1 and 2 threads (with a check that both give the
// same result bit for bit), peak memory and scoring throughput on simulated cohorts of 81 to 100,000 trials.
#include <fmt/format.h>
#include <omp.h>
#include <sys/resource.h>

#include <chrono>
#include <iostream>

#include "eti/scoring/pipeline.hpp"
#include "eti/scoring/score.hpp"
#include "eti/scoring/simulate.hpp"
#include "registry.hpp"

namespace {
using Clock = std::chrono::steady_clock;
using eti::scoring::PipelineResult;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

struct BenchOptions {
  std::vector<int> trials = {81, 1000, 10000, 100000};
  int repeats = 3;  // cohorts of 50,000 trials or more run once
};

// The cohort sizes of the targets: small studies, then five trials per subject (a national registry).
int subjects_for(int trials) { return trials <= 100 ? 20 : trials <= 2000 ? 100 : trials / 5; }
double target_s(int trials) { return trials <= 100 ? 0.1 : trials <= 2000 ? 1.0 : trials <= 20000 ? 10.0 : 120.0; }
constexpr double kMemoryTargetMiB = 4096;

double peak_rss_mib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;  // Linux reports KiB
}

// Bit-for-bit equality of everything the pipeline decides and estimates.
bool same_result(const PipelineResult& a, const PipelineResult& b) {
  if (a.best != b.best || a.models.size() != b.models.size() || a.screening.size() != b.screening.size()) return false;
  for (std::size_t k = 0; k < a.screening.size(); ++k)
    if (a.screening[k].chi2 != b.screening[k].chi2 || a.screening[k].significant != b.screening[k].significant)
      return false;
  for (std::size_t k = 0; k < a.models.size(); ++k) {
    const auto &ma = a.models[k], &mb = b.models[k];
    if (ma.terms != mb.terms || ma.correct != mb.correct || ma.failed_folds.size() != mb.failed_folds.size() ||
        ma.fit.parameters() != mb.fit.parameters() || ma.fit.robust_covariance != mb.fit.robust_covariance)
      return false;
  }
  return true;
}

struct PipelineTiming {
  double seconds = 1e300;  // best of the repeats
  PipelineResult result;
};

PipelineTiming time_pipeline(const eti::scoring::TrainingData& data, int threads, int repeats) {
  omp_set_num_threads(threads);
  PipelineTiming timing;
  for (int r = 0; r < repeats; ++r) {
    const auto start = Clock::now();
    timing.result = eti::scoring::run_pipeline(data, eti::scoring::PipelineOptions{});
    timing.seconds = std::min(timing.seconds, seconds_since(start));
  }
  return timing;
}

// One fit: the chosen model on all trials, with the robust covariance.
double one_fit_s(const eti::scoring::TrainingData& data, const PipelineResult& result, int repeats) {
  const auto terms = result.best_terms();
  Eigen::MatrixXd design(data.x.rows(), static_cast<Eigen::Index>(terms.size()));
  for (std::size_t k = 0; k < terms.size(); ++k)
    design.col(static_cast<Eigen::Index>(k)) = eti::scoring::term_column(terms[k], data.x, data.feature_names);
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const auto start = Clock::now();
    (void)eti::scoring::fit_ordinal(design, data.category, data.levels(), data.cluster);
    best = std::min(best, seconds_since(start));
  }
  return best;
}

// Scoring: parse the features CSV, score with explanations, format the output CSV.
double scoring_rate(const eti::scoring::SimulatedCohort& cohort, const eti::scoring::ScoringModel& model, int n) {
  using namespace eti::scoring;
  const int score_repeats = std::max(1, 200000 / n);
  const auto start = Clock::now();
  std::size_t bytes = 0;
  for (int r = 0; r < score_repeats; ++r) {
    const FeatureTable table =
        read_feature_table(eti::parse_csv(cohort.features_csv, "features"), model_feature_names(model));
    bytes += scores_to_csv(model, score_trials(model, table)).size();
  }
  return bytes ? static_cast<double>(n) * score_repeats / seconds_since(start) : 0.0;
}

void run_bench(const BenchOptions& o) {
  using namespace eti::scoring;
  std::cout << fmt::format("{:>7} {:>8} {:>5} {:>4} {:>9} {:>9} {:>9} {:>9} {:>7} {:>10} {:>9} {:>12}  {}\n", "trials",
                           "subjects", "terms", "|S|", "fit [ms]", "1 thr [s]", "2 thr [s]", "us/trial", "same",
                           "peak [MiB]", "target[s]", "score [tr/s]", "verdict");
  for (int n : o.trials) {
    const int subjects = subjects_for(n);
    const SimulatedCohort cohort = simulate_cohort(n, subjects, 3, 20260101 + static_cast<std::uint64_t>(n));
    TrainingOptions training;
    training.scale = 3;
    const TrainingData data = make_training_data(eti::parse_csv(cohort.features_csv, "features"),
                                                 eti::parse_csv(cohort.ratings_csv, "ratings"), training);
    const int repeats = n >= 50000 ? 1 : o.repeats;
    const PipelineTiming one = time_pipeline(data, 1, repeats);
    const PipelineTiming two = time_pipeline(data, 2, repeats);
    const bool same = same_result(one.result, two.result);
    const double fit_s = one_fit_s(data, two.result, 5 * repeats);
    const double score_rate =
        scoring_rate(cohort, model_from_pipeline(two.result, data, PipelineOptions{}, "R1", "bench"), n);
    const double peak = peak_rss_mib();
    const bool ok = two.seconds < target_s(n) && score_rate >= 1e5 && peak < kMemoryTargetMiB && same;
    std::cout << fmt::format(
        "{:>7} {:>8} {:>5} {:>4} {:>9.3f} {:>9.3f} {:>9.3f} {:>9.1f} {:>7} {:>10.0f} {:>9.1f} {:>12.0f}  {}\n", n,
        subjects, two.result.best_terms().size(), two.result.models.size(), 1e3 * fit_s, one.seconds, two.seconds,
        1e6 * two.seconds / n, same ? "yes" : "NO", peak, target_s(n), score_rate,
        ok ? "meets targets" : "MISSES target");
  }
  std::cout << "targets (2 threads): pipeline < 0.1 s (81), < 1 s (~1,000), < 10 s (~10,000), < 120 s (100,000); "
               "peak memory < 4 GiB; 1 and 2 threads give the same result bit for bit; scoring >= 100,000 trials/s "
               "(CSV parse + score + explanation + CSV format). Times are the best of the repeats; peak memory is "
               "the process's so far.\n";
}

const eti::cli::Registration registration("bench scoring", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto o = std::make_shared<BenchOptions>();
  CLI::App* c = bench.add_subcommand("scoring", "Time the scoring pipeline on simulated cohorts");
  c->add_option("--trials", o->trials, "cohort sizes")->capture_default_str()->check(CLI::Range(20, 10000000));
  c->add_option("--repeats", o->repeats, "repetitions below 50,000 trials (best time is reported)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  c->callback([o] { run_bench(*o); });
});
}  // namespace
