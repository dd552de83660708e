// eti bench accuracy: the particle engine's error against its run time on the standard problems of issue 4
// (hanging chain with tip masses, cantilever, cloth, soft block, rigid pendulum, PBF column and dam break), swept
// over substeps and iterations for XPBD and classic PBD at frame dt 1/60 s. Writes a CSV and a PNG per problem and
// summary.md into --output.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>

#include "eti/bench/problem.hpp"
#include "eti/bench/summary.hpp"
#include "eti/bench/sweep.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "registry.hpp"

namespace {
struct AccuracyOptions {
  bool quick = false;
  bool full = false;
  std::filesystem::path out = "bench-accuracy";
  int threads = 1;
  std::vector<std::string> problems;
  bool no_side_studies = false;
};

void run_accuracy(const AccuracyOptions& options) {
  if (options.quick && options.full) throw eti::Error("bench accuracy: --quick and --full exclude each other");
  if (options.threads < 1) throw eti::Error("bench accuracy: --threads must be >= 1");
  eti::bench::SweepOptions sweep;
  sweep.threads = options.threads;
  std::string mode = "";
  if (options.quick) {
    sweep.max_substeps = sweep.max_iterations = 8;
    sweep.runs = 1;
    mode = " --quick";
  } else if (options.full) {
    sweep.max_substeps = sweep.max_iterations = 128;
    sweep.runs = 5;
    mode = " --full";
  }
  std::filesystem::create_directories(options.out);
  std::vector<eti::bench::SweepResult> results;
  const auto started = std::chrono::steady_clock::now();
  for (const auto& problem : eti::bench::accuracy_problems()) {
    if (!options.problems.empty() &&
        std::find(options.problems.begin(), options.problems.end(), problem.id) == options.problems.end())
      continue;
    const auto t0 = std::chrono::steady_clock::now();
    results.push_back(eti::bench::run_sweep(problem, sweep));
    const auto& r = results.back();
    eti::bench::write_csv(r, options.out / (problem.id + ".csv"));
    eti::bench::write_plot(r, options.out / (problem.id + ".png"));
    std::cout << fmt::format("{:<18} {:>3} points {:>7.1f} s  ->  {}.csv/.png\n", problem.id, r.points.size(),
                             std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                             (options.out / problem.id).string());
  }
  if (results.empty()) throw eti::Error("bench accuracy: no problem matches --problem");
  const std::string side =
      options.no_side_studies ? std::string() : eti::bench::side_studies_markdown(options.threads, options.quick);
  const std::string command = fmt::format("eti bench accuracy{} --threads {}", mode, options.threads);
  eti::write_text_atomically(options.out / "summary.md", eti::bench::summary_markdown(results, sweep, command, side));
  std::cout << fmt::format("summary: {} ({:.1f} s in all)\n", (options.out / "summary.md").string(),
                           std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
}

const eti::cli::Registration registration("bench accuracy", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<AccuracyOptions>();
  CLI::App* command = bench.add_subcommand(
      "accuracy", "Particle engine error against run time (substeps vs iterations, PBD vs XPBD); CSV, PNG, summary");
  command->add_flag("--quick", options->quick, "n, k up to 8, one run per point (about a minute)");
  command->add_flag("--full", options->full, "n, k up to 128, five runs per point");
  command->add_option("-o,--output", options->out, "output folder")->capture_default_str();
  command->add_option("--threads", options->threads, "solver threads")->capture_default_str()->check(CLI::Range(1, 64));
  command->add_option("--problem", options->problems, "only these problem ids (e.g. chain_1to100 pendulum)");
  command->add_flag("--no-side-studies", options->no_side_studies, "skip the fixed-setting side studies");
  command->callback([options] { run_accuracy(*options); });
});
}  // namespace
