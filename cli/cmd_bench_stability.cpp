// eti bench stability: the stiff and extreme cases of issue 4 with a pass/fail table (and the deciding figure);
// exits 1 when a counted case fails. --output writes the table as markdown (atomically).
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "eti/bench/stability.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "registry.hpp"

namespace {
struct StabilityCliOptions {
  eti::bench::StabilityOptions bench;
  std::filesystem::path out;
};

void run_stability(const StabilityCliOptions& options) {
  if (options.bench.many_particles < 1) throw eti::Error("bench stability: --particles must be >= 1");
  if (!(options.bench.hang_timeout_s > 0.0)) throw eti::Error("bench stability: --timeout must be > 0");
  const auto cases = eti::bench::run_stability(options.bench);
  const std::string command = fmt::format("eti bench stability --particles {} --timeout {:g}",
                                          options.bench.many_particles, options.bench.hang_timeout_s);
  const std::string table = eti::bench::stability_markdown(cases, command);
  std::cout << table;
  if (!options.out.empty()) eti::write_text_atomically(options.out, table);
  for (const auto& c : cases)
    if (!c.demonstration && !c.passed) throw eti::cli::ExitStatus{1};
}

const eti::cli::Registration registration("bench stability", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<StabilityCliOptions>();
  CLI::App* command = bench.add_subcommand("stability", "Stiff and extreme cases of the particle engine: pass/fail");
  command->add_option("--particles", options->bench.many_particles, "particles on one grid cell")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000000));
  command->add_option("--timeout", options->bench.hang_timeout_s, "seconds before a case counts as a hang")
      ->capture_default_str()
      ->check(eti::cli::finite_in(1, 86400, "s"));
  command->add_option("-o,--output", options->out, "also write the table to this markdown file");
  command->callback([options] { run_stability(*options); });
});
}  // namespace
