// eti bench record: frames per second of recording and of replay verification, log size per minute and flush
// cost, at 1 and 2 threads.
#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include "eti/common/error.hpp"
#include "eti/recorder/capsule_pusher.hpp"
#include "eti/recorder/record.hpp"
#include "eti/recorder/simulation_factory.hpp"
#include "eti/recorder/verify.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;

struct Options {
  double duration_s = 20.0;
  std::vector<int> block = {12, 10, 6};
  std::vector<int> threads = {1, 2};
};

void run(const Options& options) {
  if (options.block.size() != 3) throw eti::Error("--block takes three counts");
  const std::string scene =
      eti::recorder::capsule_pusher_scene_text(options.block[0], options.block[1], options.block[2]);
  const fs::path dir = fs::temp_directory_path() / fmt::format("eti-bench-record-{}", getpid());
  fs::create_directories(dir);
  std::cout << fmt::format(
      "scene capsule-pusher, {}x{}x{} = {} particles, {:.0f} s trial at 60 frames/s, pusher at "
      "120 Hz (the record / verify machinery on a small scene; the ETI scene costs what its step costs)\n",
      options.block[0], options.block[1], options.block[2], options.block[0] * options.block[1] * options.block[2],
      options.duration_s);
  std::cout << "threads  record frames/s  x real time  flush ms/flush  flush share  log MiB/min  verify frames/s  x "
               "real time\n";
  try {
    for (int threads : options.threads) {
      auto simulation = eti::recorder::make_simulation(scene);
      auto source = eti::recorder::capsule_pusher_source(options.duration_s);
      eti::recorder::RecordOptions record;
      record.scene_text = scene;
      record.threads = threads;
      const fs::path path = dir / fmt::format("t{}.h5", threads);
      const auto result = eti::recorder::record_trial(path, *simulation, *source, record);
      const double trial_s = result.outcome.end_time_s;
      const double flushes = std::ceil(result.frames / double(record.flush_every_frames));
      const double mib_per_min = fs::file_size(path) / (1024.0 * 1024.0) / (trial_s / 60.0);
      const auto verify = eti::recorder::verify_log(path, eti::recorder::make_simulation, {threads, std::nullopt});
      if (!verify.identical) throw eti::Error("replay differs: " + verify.message);
      std::cout << fmt::format("{:>7}  {:>15.1f}  {:>11.2f}  {:>14.3f}  {:>10.2f}%  {:>11.2f}  {:>15.1f}  {:>11.2f}\n",
                               threads, result.frames / result.wall_s, trial_s / result.wall_s,
                               1e3 * result.flush_wall_s / flushes, 100.0 * result.flush_wall_s / result.wall_s,
                               mib_per_min, verify.frames_checked / verify.wall_s, trial_s / verify.wall_s);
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
  command->add_option("--duration", options->duration_s, "trial time per run (s)")->check(CLI::Range(1.0, 3600.0));
  command->add_option("--block", options->block, "particle block NX NY NZ of the capsule-pusher scene")->expected(3);
  command->add_option("--threads", options->threads, "thread counts to measure")->expected(1, 8);
  command->callback([options] { run(*options); });
});
}  // namespace
