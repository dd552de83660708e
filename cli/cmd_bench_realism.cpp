// eti bench realism: how close the synthetic operator's trials come to the seed's subjects. Records K trials per
// preset and scene with the synthetic operator (trial k: seed base + k), extracts their features, scores them with
// the seed's model, and prints per row of the seed's table 5.5 the seed's mean ± SD, the expert's mean ± SD, the
// z-distance and the spread ratio with pass/miss, the other presets' means and the skill gradient, and the outcome
// and score counts per preset (markdown; eti::bench::realism). The logs go to a temporary folder removed at the end
// (--keep DIR keeps them).
#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <exception>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "eti/airway/scene.hpp"
#include "eti/bench/realism.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/csv.hpp"
#include "eti/common/error.hpp"
#include "eti/common/version.hpp"
#include "eti/features/batch.hpp"
#include "eti/features/features_csv.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "eti/scoring/score.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Options {
  std::vector<std::string> scenes = {"term-default"};
  std::vector<std::string> presets = {"expert", "intermediate", "novice"};
  long long trials = 3;
  long long seed = 1;
  int threads = 1;
  int workers = 2;
  std::string output, plot, keep;
};

struct Job {
  std::string scene, preset;
  std::int64_t seed = 0;
  fs::path log;
  std::string trial_id;
};

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

void check_unique(const std::vector<std::string>& names, const std::string& option) {
  for (std::size_t k = 0; k < names.size(); ++k)
    for (std::size_t j = 0; j < k; ++j)
      if (names[j] == names[k]) throw CLI::ValidationError(option, fmt::format("'{}' is listed twice", names[k]));
}

// Longest first (novice, then intermediate, then expert; preterm-difficult before the term scenes), so that the
// workers finish together.
std::vector<Job> plan_jobs(const Options& options, const fs::path& dir) {
  const auto rank = [](const std::string& preset) { return preset == "novice" ? 0 : preset == "intermediate" ? 1 : 2; };
  std::vector<Job> jobs;
  for (const std::string& scene : options.scenes)
    for (const std::string& preset : options.presets)
      for (long long k = 0; k < options.trials; ++k) {
        Job job{scene, preset, options.seed + k, {}, fmt::format("{}-{}-s{}", scene, preset, options.seed + k)};
        job.log = dir / scene / fmt::format("{}-s{}.h5", preset, job.seed);
        jobs.push_back(std::move(job));
      }
  std::stable_sort(jobs.begin(), jobs.end(), [&](const Job& a, const Job& b) {
    if (rank(a.preset) != rank(b.preset)) return rank(a.preset) < rank(b.preset);
    return (a.scene == "preterm-difficult") > (b.scene == "preterm-difficult");
  });
  return jobs;
}

eti::recorder::RecordResult record_job(const Job& job, const std::string& scene_text, int threads) {
  // One subject per trial: the seed draws its style around the preset, as `eti record --seed` does.
  const eti::recorder::OperatorSkill skill =
      eti::recorder::subject_skill(eti::recorder::operator_preset(job.preset), static_cast<std::uint64_t>(job.seed));
  const eti::airway::AirwayScene scene =
      eti::airway::build_airway_scene(eti::schema::parse_scene(scene_text, job.scene));
  eti::recorder::SyntheticOperator source(eti::recorder::make_operator_scene(scene, skill), skill,
                                          static_cast<std::uint64_t>(job.seed));
  auto simulation = eti::recorder::make_simulation(scene_text);
  eti::recorder::RecordOptions record;
  record.scene_text = scene_text;
  record.trial_id = job.trial_id;
  record.subject_id = job.preset;
  record.session_id = "realism";
  record.condition = job.scene;
  record.seed = job.seed;
  record.threads = threads;
  fs::create_directories(job.log.parent_path());
  return eti::recorder::record_trial(job.log, *simulation, source, record);
}

// Records every job on `workers` threads (each trial on `threads` simulation threads); the first failure stops the
// workers after their current trial and is rethrown.
void record_jobs(const std::vector<Job>& jobs, const Options& options) {
  std::map<std::string, std::string> scene_texts;
  for (const std::string& scene : options.scenes) scene_texts[scene] = eti::schema::load_scene_text(scene);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex mutex;
  std::size_t done = 0;
  const auto start = Clock::now();
  const auto work = [&] {
    for (std::size_t k = next++; k < jobs.size() && !failed; k = next++) {
      try {
        const auto trial_start = Clock::now();
        const auto result = record_job(jobs[k], scene_texts.at(jobs[k].scene), options.threads);
        const std::lock_guard lock(mutex);
        std::cerr << fmt::format(
            "eti bench realism: [{}/{}] {} {} seed {}: {}, {:.1f} s of trial in {:.1f} s ({:.0f} s elapsed)\n", ++done,
            jobs.size(), jobs[k].scene, jobs[k].preset, jobs[k].seed, eti::schema::name(result.outcome.result),
            result.outcome.end_time_s, seconds_since(trial_start), seconds_since(start));
      } catch (...) {
        const std::lock_guard lock(mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> workers;
  const int count = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(options.workers), jobs.size()));
  for (int w = 0; w < count; ++w) workers.emplace_back(work);
  for (std::thread& worker : workers) worker.join();
  if (error) std::rethrow_exception(error);
}

// Features of every log (worker processes), scored with the seed's model, grouped by scene and preset.
std::map<std::string, std::vector<eti::bench::PresetTrials>> measure(const std::vector<Job>& jobs,
                                                                     const Options& options) {
  std::vector<fs::path> logs;
  for (const Job& job : jobs) logs.push_back(job.log);
  eti::features::BatchOptions batch;
  batch.threads = static_cast<unsigned>(options.workers);
  const std::vector<eti::features::FeatureRow> rows = eti::features::extract_batch(logs, {}, batch);
  for (const auto& row : rows)
    if (!row.log_error.empty()) throw eti::Error(fmt::format("{}: {}", row.source, row.log_error));
  const auto model =
      eti::scoring::model_from_json(eti::schema::embedded_text("seed-table-6.2.json"), "models/seed-table-6.2.json");
  const auto table = eti::scoring::read_feature_table(
      eti::parse_csv(eti::features::features_csv(rows), "recorded features"), eti::scoring::model_feature_names(model));
  const auto scores = eti::scoring::score_trials(model, table, false);
  std::map<std::string, std::vector<eti::bench::PresetTrials>> by_scene;
  for (const std::string& scene : options.scenes)
    for (const std::string& preset : options.presets) by_scene[scene].push_back({preset, {}});
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    eti::bench::RealismTrial trial{rows[k].trial_id, rows[k].outcome, {}, std::nullopt};
    for (std::size_t f = 0; f < eti::features::kFeatureCount; ++f)
      trial.features[std::string(eti::features::kFeatureColumns[f].name)] = rows[k].values[f];
    if (scores[k].scored) trial.score = scores[k].predicted_score;
    for (eti::bench::PresetTrials& preset : by_scene[jobs[k].scene])
      if (preset.preset == jobs[k].preset) {
        preset.trials.push_back(std::move(trial));
        break;
      }
  }
  return by_scene;
}

std::string join(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : ",") + name;
  return text;
}

std::string document(const Options& options, const std::vector<eti::bench::RealismReport>& reports, double wall_s,
                     std::size_t trials) {
  std::string text = fmt::format(
      "# eti bench realism\n\n`eti bench realism --scenes {} --presets {} --trials {} --seed {} --workers {} "
      "--threads {}` (eti {}, git {}): trials recorded, measured and scored: {} (seeds {}-{} per preset and scene), "
      "in {:.0f} s wall.\n\n",
      join(options.scenes), join(options.presets), options.trials, options.seed, options.workers, options.threads,
      eti::tool_version(), eti::git_hash(), trials, options.seed, options.seed + options.trials - 1, wall_s);
  for (const auto& report : reports) text += eti::bench::realism_markdown(report, eti::bench::seed_table_5_5()) + "\n";
  return text;
}

void run(const Options& options) {
  check_unique(options.scenes, "--scenes");
  check_unique(options.presets, "--presets");
  const auto start = Clock::now();
  const bool keep = !options.keep.empty();
  const fs::path dir =
      keep ? fs::path(options.keep) : fs::temp_directory_path() / fmt::format("eti-bench-realism-{}", getpid());
  fs::create_directories(dir);
  const std::vector<Job> jobs = plan_jobs(options, dir);
  std::cerr << fmt::format(
      "eti bench realism: {} trials ({} scene(s) x {} preset(s) x {}), {} worker(s) x {} "
      "thread(s), logs in {}\n",
      jobs.size(), options.scenes.size(), options.presets.size(), options.trials, options.workers, options.threads,
      dir.string());
  std::map<std::string, std::vector<eti::bench::PresetTrials>> by_scene;
  try {
    record_jobs(jobs, options);
    by_scene = measure(jobs, options);
  } catch (...) {
    if (!keep) fs::remove_all(dir);
    throw;
  }
  if (!keep) fs::remove_all(dir);
  std::vector<eti::bench::RealismReport> reports;
  for (const std::string& scene : options.scenes)
    reports.push_back(eti::bench::realism(eti::bench::seed_table_5_5(), scene, by_scene.at(scene)));
  const std::string text = document(options, reports, seconds_since(start), jobs.size());
  if (!options.output.empty()) eti::write_text_atomically(options.output, text);
  if (!options.plot.empty()) eti::bench::write_realism_svg(reports, options.plot);
  std::cout << text;
}

const eti::cli::Registration registration("bench realism", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<Options>();
  CLI::App* command = bench.add_subcommand(
      "realism",
      "Synthetic trials against the seed's subjects (table 5.5): per feature z and spread, gradient, scores");
  command->add_option("--scenes", options->scenes, "scenes, comma-separated (term-coarse stands for condition (2))")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::IsMember({"term-default", "preterm-difficult", "term-coarse"}));
  command->add_option("--presets", options->presets, "synthetic operator presets, comma-separated")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::IsMember({"expert", "intermediate", "novice"}));
  command->add_option("--trials", options->trials, "trials K per preset and scene")
      ->capture_default_str()
      ->check(eti::cli::whole_number_in(1, 1000));
  command->add_option("--seed", options->seed, "seed of the first trial (trial k: seed + k)")
      ->capture_default_str()
      ->check(eti::cli::whole_number_in(0, 1'000'000'000'000));
  command->add_option("--threads", options->threads, "simulation threads per trial (results identical at any count)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  command->add_option("--workers", options->workers, "trials recorded at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  command->add_option("-o,--output", options->output, "also write the markdown to this file");
  command->add_option("--plot", options->plot, "SVG: per feature the seed's mean ± SD against the synthetic ones");
  command->add_option("--keep", options->keep, "record the logs into this folder and keep them");
  command->callback([options] { run(*options); });
});
}  // namespace
