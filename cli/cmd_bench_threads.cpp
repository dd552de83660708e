// eti bench threads: does a second thread pay on an idle machine, and does it never hurt on a busy one? Runs the
// cloth, the dam break and a term-default recording at 1 and 2 threads, idle and while busy processes it starts and
// stops itself compete for the cores, and prints the 2-thread / 1-thread time ratios against the targets.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <iostream>
#include <thread>
#include <vector>

#include "eti/airway/scene.hpp"
#include "eti/bench/competing_load.hpp"
#include "eti/bench/timing_scenes.hpp"
#include "eti/common/error.hpp"
#include "eti/common/worker_team.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/schema/scene.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;

struct Options {
  int repeats = 7;         // measurements per thread count; the median counts
  double trial_s = 3.0;    // trial time of the recording row
  int load_processes = 0;  // 0: one per core
  bool idle = true;
  bool loaded = true;
};

/// A row: what one measurement at `threads` threads costs, in ms per frame (or step).
struct Row {
  std::string name;
  std::function<double(int threads)> ms_per_frame;
};

double recording_ms_per_frame(const std::string& scene_text, double trial_s, int threads, const fs::path& dir) {
  const eti::recorder::OperatorSkill skill = eti::recorder::operator_preset("expert");
  const eti::airway::AirwayScene scene =
      eti::airway::build_airway_scene(eti::schema::parse_scene(scene_text, "term-default"));
  eti::recorder::SyntheticOperator source(eti::recorder::make_operator_scene(scene, skill), skill, 1);
  auto simulation = eti::recorder::make_simulation(scene_text);
  eti::recorder::RecordOptions record;
  record.scene_text = scene_text;
  record.threads = threads;
  record.max_duration_s = trial_s;
  const fs::path path = dir / fmt::format("t{}-{}.h5", threads, getpid());
  const auto result = eti::recorder::record_trial(path, *simulation, source, record);
  fs::remove(path);
  return 1e3 * result.wall_s / static_cast<double>(std::max<std::int64_t>(1, result.frames));
}

/// Mean ms/step over whole runs of `frames` steps from rest, repeated until at least `min_s` has passed: long enough
/// that the OS's moving of tasks between cores under load averages out.
double scene_ms_per_step(const eti::bench::TimingScene& scene, int threads, int frames, double min_s) {
  double total_ms = 0.0;
  int runs = 0;
  while (total_ms < 1e3 * min_s || runs == 0) {
    total_ms += eti::bench::time_scene(scene, threads, frames).ms_per_step * frames;
    ++runs;
  }
  return total_ms / (runs * frames);
}

std::vector<Row> rows(const Options& options, const fs::path& dir) {
  auto cloth = std::make_shared<eti::bench::TimingScene>(eti::bench::cloth_timing_scene(false));
  auto dam = std::make_shared<eti::bench::TimingScene>(eti::bench::dam_break_timing_scene());
  const std::string scene_text = eti::schema::load_scene_text("term-default");
  return {
      {"cloth 64x64", [cloth](int t) { return scene_ms_per_step(*cloth, t, 100, 0.6); }},
      {"dam break 4500", [dam](int t) { return scene_ms_per_step(*dam, t, 20, 0.6); }},
      {fmt::format("term-default recording, {:g} s", options.trial_s),
       [=](int t) { return recording_ms_per_frame(scene_text, options.trial_s, t, dir); }},
  };
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

struct Ratio {
  double one_ms = 0.0, two_ms = 0.0;
  double solo_share = 0.0;    // of the team's runs during the 2-thread measurements
  double worker_share = 0.0;  // of the chunks of shared runs, run by the worker
};

/// 1 and 2 threads alternated `repeats` times (so a change of the machine's load hits both alike).
Ratio measure(const Row& row, int repeats) {
  std::vector<double> one, two;
  eti::WorkerTeamCounters during{};
  for (int r = 0; r < repeats; ++r) {
    one.push_back(row.ms_per_frame(1));
    const eti::WorkerTeamCounters start = eti::WorkerTeam::shared().counters();
    two.push_back(row.ms_per_frame(2));
    const eti::WorkerTeamCounters end = eti::WorkerTeam::shared().counters();
    during.shared_runs += end.shared_runs - start.shared_runs;
    during.solo_runs += end.solo_runs - start.solo_runs;
    during.caller_wait_s += end.caller_wait_s - start.caller_wait_s;
    during.chunks_total += end.chunks_total - start.chunks_total;
    during.chunks_by_workers += end.chunks_by_workers - start.chunks_by_workers;
  }
  const double runs = static_cast<double>(during.shared_runs + during.solo_runs);
  return {median(one), median(two), runs > 0 ? static_cast<double>(during.solo_runs) / runs : 0.0,
          during.chunks_total > 0
              ? static_cast<double>(during.chunks_by_workers) / static_cast<double>(during.chunks_total)
              : 0.0};
}

void print_condition(const std::string& condition, const std::vector<Row>& table, const Options& options, bool loaded) {
  for (const Row& row : table) {
    const int free = eti::free_cores();
    const Ratio r = measure(row, options.repeats);
    const double ratio = r.two_ms / r.one_ms;
    const bool recording = row.name.starts_with("term-default");
    std::string target = "-";
    if (loaded) target = ratio <= 1.1 ? "<= 1.1: met" : "<= 1.1: MISSED";
    if (!loaded && recording) target = ratio <= 1.0 / 1.5 ? "speed-up >= 1.5: met" : "speed-up >= 1.5: MISSED";
    std::cout << fmt::format("{:<28} {:<8} {:>4} {:>12.3f} {:>12.3f} {:>8.3f} {:>8.2f} {:>5.0f}% {:>7.0f}%  {}\n",
                             row.name, condition, free, r.one_ms, r.two_ms, ratio, r.one_ms / r.two_ms,
                             100.0 * r.solo_share, 100.0 * r.worker_share, target);
  }
}

void run(const Options& options) {
  if (options.repeats < 1) throw eti::Error("bench threads: --repeats must be >= 1");
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int load = options.load_processes > 0 ? options.load_processes : cores;
  const fs::path dir = fs::temp_directory_path();
  const std::vector<Row> table = rows(options, dir);
  std::cout << fmt::format(
      "{} cores, {} free at the start; loaded = {} busy processes started and stopped by the benchmark; "
      "median of {} alternated runs\n",
      cores, eti::free_cores(), load, options.repeats);
  std::cout << fmt::format("{:<28} {:<8} {:>4} {:>12} {:>12} {:>8} {:>8} {:>6} {:>8}  {}\n", "row", "machine", "free",
                           "1 thread ms", "2 threads ms", "2t / 1t", "speed-up", "solo", "worker", "target");
  if (options.idle) print_condition("idle", table, options, false);
  if (options.loaded) {
    const eti::bench::CompetingLoad competing(load);
    print_condition("loaded", table, options, true);
  }
  std::cout << "(ms per step or per recorded frame; free: cores free as the row started; solo: share of the 2-thread "
               "loops kept on the calling thread (busy machine, or sharing did not pay); worker: share of the shared "
               "loops' chunks the second thread ran)\n";
}

const eti::cli::Registration registration("bench threads", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<Options>();
  CLI::App* command = bench.add_subcommand(
      "threads", "1 against 2 threads (cloth, dam break, term-default recording), idle and under a competing load");
  command->add_option("--repeats", options->repeats, "runs per thread count (the median counts)")
      ->capture_default_str()
      ->check(CLI::Range(1, 99));
  command->add_option("--trial", options->trial_s, "trial time of the recording row (s)")
      ->capture_default_str()
      ->check(eti::cli::finite_in(1.0, 120.0, "s"));
  command->add_option("--load", options->load_processes, "busy processes of the loaded rows (default: one per core)")
      ->check(CLI::Range(0, 64));
  command->add_flag("!--no-idle", options->idle, "skip the idle rows");
  command->add_flag("!--no-loaded", options->loaded, "skip the loaded rows");
  command->callback([options] { run(*options); });
});
}  // namespace
