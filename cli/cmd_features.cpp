// eti features LOG... [-o features.csv] [--json] [--strict] [-j N]: the performance features of trial logs, one row
// per trial (data-schema/features-v1.md). eti features --plot LOG... -o DIR: PNG plots of each trial.
#include <fmt/format.h>
#include <unistd.h>

#include <iostream>
#include <memory>

#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/features/batch.hpp"
#include "eti/features/features_csv.hpp"
#include "eti/features/plot.hpp"
#include "json_summary.hpp"
#include "progress.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;
using namespace eti::features;

struct FeaturesOptions {
  std::vector<std::string> inputs;
  std::string output;
  bool json = false;
  bool plot = false;
  bool strict = false;
  bool progress = false;
  unsigned threads = 2;
};

using Failures = std::vector<std::pair<std::string, std::string>>;  // log, reason

// The reason without the log's name in front.
std::string reason_of(const std::string& log, const std::string& reason) {
  return reason.rfind(log + ": ", 0) == 0 ? reason.substr(log.size() + 2) : reason;
}

void print_failures(const Failures& failures, std::size_t total, const char* what) {
  if (failures.empty()) return;
  std::cerr << fmt::format("eti features: {} of {} logs {}:\n", failures.size(), total, what);
  for (const auto& [log, reason] : failures) std::cerr << fmt::format("  {}: {}\n", log, reason_of(log, reason));
}

nlohmann::ordered_json failures_json(const Failures& failures) {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const auto& [log, reason] : failures) list.push_back({{"log", log}, {"reason", reason_of(log, reason)}});
  return list;
}

int run_plots(const FeaturesOptions& options, const std::vector<fs::path>& logs) {
  if (options.output.empty()) throw eti::Error("--plot needs -o DIR (the directory for the PNG files)");
  Failures failures;
  nlohmann::ordered_json images = nlohmann::ordered_json::array();
  for (const fs::path& log : logs) {
    try {
      for (const fs::path& png : write_trial_plots(log, options.output)) {
        images.push_back(png.string());
        if (!options.json) std::cout << png.string() << "\n";
      }
    } catch (const eti::Error& e) {
      if (options.strict) throw;
      failures.emplace_back(log.string(), e.what());
    }
  }
  release_plot_caches();  // the process ends soon: lets leak checkers see only real leaks
  print_failures(failures, logs.size(), "could not be plotted");
  if (options.json)
    eti::cli::print_json({{"output_path", options.output},
                          {"logs", logs.size()},
                          {"images", images},
                          {"failed_logs", failures_json(failures)}});
  return failures.empty() ? 0 : 1;
}

int run_features(const FeaturesOptions& options) {
  const std::vector<fs::path> logs = collect_trial_logs({options.inputs.begin(), options.inputs.end()});
  if (options.plot) return run_plots(options, logs);

  eti::cli::Progress progress("eti features", "logs", static_cast<double>(logs.size()), options.progress);
  const std::vector<FeatureRow> rows =
      extract_batch(logs, {}, {.threads = options.threads, .progress = [&](std::size_t finished, std::size_t) {
                                 progress.update(static_cast<double>(finished));
                               }});
  progress.finish();

  Failures failures;
  std::size_t rows_with_na = 0;
  for (const FeatureRow& row : rows) {
    if (!row.log_error.empty())
      failures.emplace_back(row.source, row.log_error);
    else if (!row.na_reasons_text().empty())
      ++rows_with_na;
  }
  print_failures(failures, rows.size(),
                 options.strict ? "could not be read (--strict: no output written)"
                                : "could not be read (their rows are NA with the reason)");
  if (rows_with_na > 0)
    std::cerr << fmt::format("eti features: {} of {} trials have NA features (see na_reasons)\n", rows_with_na,
                             rows.size());
  if (options.strict && !failures.empty()) return 1;

  const std::string text = options.json ? features_json(rows) + "\n" : features_csv(rows);
  if (options.output.empty() || options.output == "-") {
    std::cout << text << std::flush;
  } else {
    eti::write_text_atomically(options.output, text);
    if (options.json)
      eti::cli::print_json({{"output_path", options.output},
                            {"logs", logs.size()},
                            {"trials", rows.size() - failures.size()},
                            {"trials_with_na", rows_with_na},
                            {"failed_logs", failures_json(failures)}});
  }
  return 0;
}

const eti::cli::Registration registration("features", [](CLI::App& root) {
  auto options = std::make_shared<FeaturesOptions>();
  CLI::App* command = root.add_subcommand(
      "features",
      "Performance features of trial logs (one CSV row per trial; definitions in data-schema/features-v1.md)");
  command->add_option("logs", options->inputs, "trial logs (.h5) or directories searched for *.h5")->required();
  command->add_option("-o,--output", options->output,
                      "output file (default stdout); with --plot the directory for the PNG files");
  command->add_flag("--json", options->json,
                    "write the features as JSON instead of CSV (data-schema/features-v1.md); with -o FILE, also print "
                    "the summary as one JSON object on stdout (keys: data-schema/cli-summaries-v1.json)");
  command->add_flag("--plot", options->plot, "write PNG plots (angles with denoised curve and peaks; depth and force)");
  command->add_flag("--strict", options->strict, "a log that cannot be read is fatal (exit 1, nothing written)");
  command->add_flag("--progress", options->progress, "show progress on stderr also when it is not a terminal");
  command->add_option("--threads", options->threads, "worker threads for a batch")
      ->default_val(2)
      ->check(CLI::Range(1u, 64u));
  command->callback([options] {
    const int status = run_features(*options);
    if (status != 0) throw eti::cli::ExitStatus{status};
  });
});
}  // namespace
