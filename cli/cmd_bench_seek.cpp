// eti bench seek: how long a re-simulated view (eti view, eti render --from) takes to reach a frame of a recorded
// trial: random seeks forward and back, each from wherever the previous one left the trial, and the last frame.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <random>

#include "eti/schema/trial_log_reader.hpp"
#include "registry.hpp"
#include "replay_states.hpp"

namespace {
struct BenchSeekOptions {
  std::string log;
  int seeks = 20;
  int threads = 1;
  std::uint64_t seed = 1;
};

std::size_t frame_count_of(const std::string& log) { return eti::schema::TrialLogReader(log).frame_rows(); }

void run_seek_bench(const BenchSeekOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto ms_since = [](Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  };
  const std::size_t frames = frame_count_of(options.log);
  auto start = Clock::now();
  auto states = eti::cli::open_replayed_states(options.log, options.threads);
  std::cout << fmt::format("{}: {} frames; opened (scene built, inputs read) in {:.0f} ms; {} thread(s)\n", options.log,
                           frames, ms_since(start), options.threads);
  std::mt19937_64 random(options.seed);
  std::vector<std::size_t> targets{frames - 1};
  for (int k = 0; k < options.seeks; ++k) targets.push_back(static_cast<std::size_t>(random() % frames));
  std::vector<double> times_ms;
  for (std::size_t frame : targets) {
    start = Clock::now();
    states->state_at(frame);
    times_ms.push_back(ms_since(start));
    std::cout << fmt::format("  frame {:>6} ({:>7.2f} s): {:>7.1f} ms\n", frame, static_cast<double>(frame + 1) / 60.0,
                             times_ms.back());
  }
  std::sort(times_ms.begin(), times_ms.end());
  std::cout << fmt::format("seek to a frame: median {:.0f} ms, max {:.0f} ms over {} seeks\n",
                           times_ms[times_ms.size() / 2], times_ms.back(), times_ms.size());
}

const eti::cli::Registration registration("bench seek", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<BenchSeekOptions>();
  CLI::App* app = bench.add_subcommand("seek", "Time to reach frames of a recorded trial in a re-simulated view");
  app->add_option("log", options->log, "trial log (.h5)")->required()->check(CLI::ExistingFile);
  app->add_option("--seeks", options->seeks, "random seeks after the one to the last frame")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  app->add_option("--threads", options->threads, "simulation threads")->capture_default_str()->check(CLI::Range(1, 64));
  app->add_option("--seed", options->seed, "seed of the random frames")
      ->capture_default_str()
      ->check(eti::cli::whole_number_in(0, 1000000000000));
  app->callback([options] { run_seek_bench(*options); });
});
}  // namespace
