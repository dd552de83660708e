// eti bench features: trials per second of the feature extraction including the HDF5 read, for one synthetic
// trial (default 60 s at 60 Hz frames), single-threaded and as a 2-thread batch, with the ratio to real time.
#include <fmt/format.h>
#include <time.h>

#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <thread>

#include "eti/common/error.hpp"
#include "eti/features/batch.hpp"
#include "eti/features/synthetic_trial.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;
using namespace eti::features;
using Clock = std::chrono::steady_clock;

struct BenchOptions {
  double duration_s = 60.0;
  double rate_hz = 60.0;
  unsigned trials = 200;
  unsigned threads = 2;
};

class ScratchDir {
 public:
  ScratchDir() {
    std::random_device entropy;
    path_ = fs::temp_directory_path() / fmt::format("eti-bench-features-{}{}", entropy(), entropy());
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

struct Timing {
  double wall_s = 0.0;
  double cpu_s = 0.0;  // CPU time of the whole process (all threads): what other load on the machine cannot inflate
};

double process_cpu_s() {
  timespec now{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
}

template <class F>
Timing time_of(F&& work) {
  const auto start = Clock::now();
  const double cpu_start = process_cpu_s();
  work();
  return {std::chrono::duration<double>(Clock::now() - start).count(), process_cpu_s() - cpu_start};
}

void report(const std::string& what, const Timing& timing, unsigned trials, double trial_s) {
  const double per_trial = timing.wall_s / trials;
  std::cout << fmt::format("  {:<34} {:8.3f} ms/trial  {:9.1f} trials/s  {:8.0f}x real time  (cpu {:.3f} ms/trial)\n",
                           what, 1e3 * per_trial, trials / timing.wall_s, trial_s / per_trial,
                           1e3 * timing.cpu_s / trials);
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string one_minute;
  return in >> one_minute ? one_minute : std::string("unknown");
}

void run_bench(const BenchOptions& options) {
  if (options.trials == 0) throw eti::Error("--trials must be at least 1");
  ScratchDir scratch;
  // Two copies so that the batch's threads read different files, as in a real batch.
  const TrialLogContent content =
      make_synthetic_trial({.duration_s = options.duration_s, .frame_rate_hz = options.rate_hz});
  const std::vector<fs::path> copies = {scratch.path() / "trial_a.h5", scratch.path() / "trial_b.h5"};
  for (const fs::path& copy : copies) write_trial_log(copy, content);
  const FeatureRow check = extract_features(copies[0]);
  if (!check.log_error.empty()) throw eti::Error("bench: the synthetic log is unreadable: " + check.log_error);

  std::cout << fmt::format("eti bench features: {:.0f}-s trial, {} frames at {:.0f} Hz, {} KiB log, {} trials\n",
                           options.duration_s, content.frame_count, options.rate_hz, fs::file_size(copies[0]) / 1024,
                           options.trials);
  const std::string load = load_average();
  for (int warm = 0; warm < 3; ++warm) (void)extract_features(copies[0]);

  const Timing serial = time_of([&] {
    for (unsigned i = 0; i < options.trials; ++i) (void)extract_features(copies[i % 2]);
  });
  const Timing read_only = time_of([&] {
    for (unsigned i = 0; i < options.trials; ++i) (void)read_trial_streams(copies[i % 2]);
  });
  const TrialStreams streams = read_trial_streams(copies[0]);
  const Timing compute_only = time_of([&] {
    for (unsigned i = 0; i < options.trials; ++i) (void)analyze_trial(streams);
  });
  std::vector<fs::path> batch(options.trials);
  for (unsigned i = 0; i < options.trials; ++i) batch[i] = copies[i % 2];
  const Timing parallel =
      time_of([&] { (void)extract_batch(batch, {}, {.threads = options.threads, .progress = {}}); });

  report("read + features, 1 thread", serial, options.trials, options.duration_s);
  report("  of which HDF5 read", read_only, options.trials, options.duration_s);
  report("  of which features (in memory)", compute_only, options.trials, options.duration_s);
  report(fmt::format("batch, {} threads", options.threads), parallel, options.trials, options.duration_s);
  std::cout << fmt::format("  batch speed-up over 1 thread: {:.2f}x (load average before: {}, {} cores)\n",
                           serial.wall_s / parallel.wall_s, load, std::thread::hardware_concurrency());
  const double per_trial_ms = 1e3 * serial.wall_s / options.trials;
  std::cout << fmt::format("  target: a {:.0f}-s trial in under {:.0f} ms (1000x real time): {} ({:.2f} ms)\n",
                           options.duration_s, options.duration_s,
                           per_trial_ms < options.duration_s ? "met" : "NOT met", per_trial_ms);
}

const eti::cli::Registration registration("bench features", [](CLI::App& root) {
  auto options = std::make_shared<BenchOptions>();
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  CLI::App* command = bench.add_subcommand("features", "Feature extraction throughput (including the HDF5 read)");
  command->add_option("--duration", options->duration_s, "trial length, s")
      ->default_val(60.0)
      ->check(CLI::Range(10.0, 3600.0));
  command->add_option("--rate", options->rate_hz, "frame rate, Hz")->default_val(60.0)->check(CLI::Range(10.0, 1000.0));
  command->add_option("--trials", options->trials, "trials per measurement")
      ->default_val(200)
      ->check(CLI::Range(1u, 100000u));
  command->add_option("--threads", options->threads, "batch threads")->default_val(2)->check(CLI::Range(1u, 64u));
  command->callback([options] { run_bench(*options); });
});
}  // namespace
