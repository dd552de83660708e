// eti bench record: frames per second of recording and of replay verification, log size per minute and flush
// cost, at 1 and 2 threads; on the capsule-pusher test scene (the machinery alone) or on an ETI scene driven by the
// synthetic operator (--scene term-default), where it also prints where the recording's frame time went.
#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include "eti/airway/scene.hpp"
#include "eti/common/error.hpp"
#include "eti/recorder/capsule_pusher.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/synthetic_operator.hpp"
#include "eti/recorder/verify.hpp"
#include "eti/schema/scene.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;

struct Options {
  std::string scene = "capsule-pusher";
  std::string preset = "expert";
  double duration_s = 20.0;
  std::vector<int> block = {12, 10, 6};
  std::vector<int> threads = {1, 2};
};

bool is_pusher(const Options& options) { return options.scene == "capsule-pusher"; }

// CPU seconds of this process so far (all threads, user + system): the cost of a trial on a shared machine, where
// wall time also counts the other processes.
double process_cpu_s() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

std::unique_ptr<eti::recorder::InputSource> make_source(const Options& options, const std::string& scene_text) {
  if (is_pusher(options)) return eti::recorder::capsule_pusher_source(options.duration_s);
  const eti::recorder::OperatorSkill skill = eti::recorder::operator_preset(options.preset);
  const eti::airway::AirwayScene scene =
      eti::airway::build_airway_scene(eti::schema::parse_scene(scene_text, options.scene));
  return std::make_unique<eti::recorder::SyntheticOperator>(eti::recorder::make_operator_scene(scene, skill), skill, 1);
}

void run(const Options& options) {
  if (options.block.size() != 3) throw eti::Error("--block takes three counts");
  const std::string scene = is_pusher(options) ? eti::recorder::capsule_pusher_scene_text(
                                                     options.block[0], options.block[1], options.block[2])
                                               : eti::schema::load_scene_text(options.scene);
  const fs::path dir = fs::temp_directory_path() / fmt::format("eti-bench-record-{}", getpid());
  fs::create_directories(dir);
  if (is_pusher(options))
    std::cout << fmt::format(
        "scene capsule-pusher, {}x{}x{} = {} particles, {:.0f} s trial at 60 frames/s, pusher at "
        "120 Hz (the record / verify machinery on a small scene; --scene term-default for the ETI scene)\n",
        options.block[0], options.block[1], options.block[2], options.block[0] * options.block[1] * options.block[2],
        options.duration_s);
  else
    std::cout << fmt::format(
        "scene {}, synthetic operator '{}' (seed 1), the trial up to {:.1f} s (the whole trial when it ends sooner)\n",
        options.scene, options.preset, options.duration_s);
  std::cout
      << "threads  trial s  outcome    record frames/s  x real time  CPU s/trial s  flush ms/flush  flush ms/trial s  "
         "flush share  log MiB/min  verify frames/s  x real time  CPU s/trial s  verify setup s\n";
  try {
    for (int threads : options.threads) {
      auto simulation = eti::recorder::make_simulation(scene);
      auto source = make_source(options, scene);
      eti::recorder::RecordOptions record;
      record.scene_text = scene;
      record.threads = threads;
      record.max_duration_s = options.duration_s;
      const fs::path path = dir / fmt::format("t{}.h5", threads);
      const double record_cpu_start = process_cpu_s();
      const auto result = eti::recorder::record_trial(path, *simulation, *source, record);
      const double record_cpu_s = process_cpu_s() - record_cpu_start;
      const double trial_s = result.outcome.end_time_s;
      const double flushes = std::ceil(result.frames / double(record.flush_every_frames));
      const double mib_per_min = fs::file_size(path) / (1024.0 * 1024.0) / (trial_s / 60.0);
      const double verify_cpu_start = process_cpu_s();
      eti::recorder::VerifyOptions verify_options;
      verify_options.threads = threads;
      const auto verify = eti::recorder::verify_log(path, eti::recorder::make_simulation, verify_options);
      const double verify_cpu_s = process_cpu_s() - verify_cpu_start;
      if (!verify.identical) throw eti::Error("replay differs: " + verify.message);
      std::cout << fmt::format(
          "{:>7}  {:>7.2f}  {:<9}  {:>15.1f}  {:>11.2f}  {:>13.2f}  {:>14.3f}  {:>16.2f}  {:>10.2f}%  {:>11.2f}  "
          "{:>15.1f}  "
          "{:>11.2f}  {:>13.2f}  {:>14.2f}\n",
          threads, trial_s, eti::schema::name(result.outcome.result), result.frames / result.wall_s,
          trial_s / result.wall_s, record_cpu_s / trial_s, 1e3 * result.flush_wall_s / flushes,
          1e3 * result.flush_wall_s / trial_s, 100.0 * result.flush_wall_s / result.wall_s, mib_per_min,
          verify.frames_checked / verify.replay_wall_s, trial_s / verify.replay_wall_s, verify_cpu_s / trial_s,
          verify.setup_wall_s);
      const std::string cost = simulation->cost_summary();
      if (!cost.empty()) std::cout << fmt::format("         recording: {}\n", cost);
    }
  } catch (...) {
    fs::remove_all(dir);
    throw;
  }
  fs::remove_all(dir);
}

const eti::cli::Registration registration("bench record", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<Options>();
  CLI::App* command = bench.add_subcommand("record", "Record and replay-verify throughput, log size, flush cost");
  command->add_option("--scene", options->scene, "capsule-pusher, or an ETI scene (built-in name or .json file)");
  command->add_option("--preset", options->preset, "synthetic operator preset on an ETI scene")
      ->check(CLI::IsMember({"novice", "intermediate", "expert"}));
  command->add_option("--duration", options->duration_s, "trial time per run (s)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 3600.0));
  command->add_option("--block", options->block, "particle block NX NY NZ of the capsule-pusher scene")
      ->expected(3)
      ->capture_default_str()
      ->check(CLI::Range(1, 200));
  command->add_option("--threads", options->threads, "thread counts to measure")
      ->expected(1, 8)
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  command->callback([options] { run(*options); });
});
}  // namespace
