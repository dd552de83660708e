// eti bench cohort: trials per second of a whole cohort run (features + scoring + report) on a synthetic
// 100-trial cohort (20 trainees x 5 trials, analytic generator), with 1 and 2 feature workers, cold cache.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <iostream>

#include "eti/cohort/cohort.hpp"
#include "eti/cohort/synthetic_cohort.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/h5.hpp"
#include "eti/features/plot.hpp"
#include "eti/schema/trial_log.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchOptions {
  int trainees = 20, trials_per_trainee = 5, repeats = 2;
  std::string model;  // default: the seed's published model (table 6.2), embedded in the binary
};

// The cost of reading outside logs guarded (each read whole once in a child process first, see h5::check_readable),
// which the cold runs above include: the same checks alone, one process, every log.
void print_guard_cost(const fs::path& logs, double one_worker_run_s) {
  eti::h5::forget_checked_files();
  std::size_t count = 0;
  const auto start = Clock::now();
  for (const auto& entry : fs::recursive_directory_iterator(logs))
    if (entry.path().extension() == ".h5") {
      eti::h5::check_readable(entry.path());
      ++count;
    }
  const double guard_s = std::chrono::duration<double>(Clock::now() - start).count();
  std::cout << fmt::format("guarded reads: {} logs in {:.3f} s ({:.2f} ms a log) = {:.1f} % of the 1-worker run\n",
                           count, guard_s, 1e3 * guard_s / static_cast<double>(std::max<std::size_t>(count, 1)),
                           100.0 * guard_s / one_worker_run_s);
}

void run(const BenchOptions& o) {
  const fs::path root = fs::temp_directory_path() / fmt::format("eti-bench-cohort-{}", ::getpid());
  fs::create_directories(root);
  struct Cleanup {
    fs::path path;
    ~Cleanup() {
      std::error_code ignored;
      fs::remove_all(path, ignored);
    }
  } cleanup{root};
  eti::cohort::SyntheticCohortOptions cohort;
  cohort.trainees = o.trainees;
  cohort.trials_per_trainee = o.trials_per_trainee;
  eti::cohort::write_synthetic_cohort(root / "logs", cohort);
  std::string model = o.model;
  if (model.empty()) {
    model = (root / "seed-table-6.2.json").string();
    eti::write_text_atomically(model, eti::schema::embedded_text("seed-table-6.2.json"));
  }
  const int trials = o.trainees * o.trials_per_trainee;
  std::cout << fmt::format(
      "synthetic cohort: {} trainees x {} trials = {} logs (analytic generator, 30 Hz, "
      "12-63 s); model {}\n",
      o.trainees, o.trials_per_trainee, trials, o.model.empty() ? "seed table 6.2 (embedded)" : o.model);
  std::cout << fmt::format("{:>8} {:>10} {:>12} {:>14}\n", "workers", "run [s]", "trials/s", "cached run [s]");
  double one_worker_s = 0;
  for (unsigned workers : {1u, 2u}) {
    double best = 1e300, cached_best = 1e300;
    for (int r = 0; r < o.repeats; ++r) {
      eti::cohort::CohortOptions options;
      options.inputs = {root / "logs"};
      options.model = model;
      options.ratings = {root / "logs" / "ratings_R1.csv", root / "logs" / "ratings_R2.csv"};
      options.out = root / fmt::format("out-{}-{}", workers, r);
      options.workers = workers;
      auto start = Clock::now();
      eti::cohort::run_cohort(options);
      best = std::min(best, std::chrono::duration<double>(Clock::now() - start).count());
      start = Clock::now();
      eti::cohort::run_cohort(options);  // every log from the cache
      cached_best = std::min(cached_best, std::chrono::duration<double>(Clock::now() - start).count());
    }
    std::cout << fmt::format("{:>8} {:>10.3f} {:>12.1f} {:>14.3f}\n", workers, best, trials / best, cached_best);
    if (workers == 1) one_worker_s = best;
  }
  print_guard_cost(root / "logs", one_worker_s);
  std::cout << "run = find logs + hash + extract features (worker processes) + score + trainee summary + agreement "
               "+ HTML report with PNG charts; best of the repeats; cold cache except the last column.\n";
}

const eti::cli::Registration registration("bench cohort", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto o = std::make_shared<BenchOptions>();
  CLI::App* c = bench.add_subcommand("cohort", "Trials per second of eti cohort on a synthetic 100-trial cohort");
  c->add_option("--trainees", o->trainees, "synthetic trainees")->capture_default_str()->check(CLI::Range(1, 100000));
  c->add_option("--trials-per-trainee", o->trials_per_trainee, "trials of each trainee")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  c->add_option("--repeats", o->repeats, "runs per measurement (the best counts)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  c->add_option("--model", o->model, "scoring model")->capture_default_str();
  c->callback([o] {
    run(*o);
    eti::features::release_plot_caches();  // the process ends: leak checkers see only real leaks
  });
});
}  // namespace
