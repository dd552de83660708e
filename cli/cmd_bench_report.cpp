// eti bench report: runs the benchmarks behind the README's figures table and prints that table (figure, value, the
// command that measured it), or writes it into the README between its markers.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <thread>

#include "bench_report.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "registry.hpp"

namespace {
namespace fs = std::filesystem;
namespace report = eti::cli::report;

struct ReportOptions {
  std::vector<std::string> only;
  std::string output;
  std::string readme;
  bool list = false;
};

std::vector<const report::BenchRun*> selected_runs(const ReportOptions& options) {
  std::vector<const report::BenchRun*> runs;
  for (const report::BenchRun& run : report::bench_runs())
    if (options.only.empty() || std::find(options.only.begin(), options.only.end(), run.id) != options.only.end())
      runs.push_back(&run);
  return runs;
}

double load_average() {
  double load[1] = {-1.0};
  getloadavg(load, 1);
  return load[0];
}

// When a run was made and how busy the machine was, as the 1-minute load average at its start and end:
// "2026-12-25, load 0.41-1.02".
std::string measured(double load_at_start) {
  const std::time_t now = std::time(nullptr);
  char day[16];
  std::strftime(day, sizeof day, "%Y-%m-%d", std::gmtime(&now));
  return fmt::format("{}, load {:.2f}-{:.2f}", day, load_at_start, load_average());
}

// A scratch folder for runs that record a log first, removed at the end.
struct ScratchFolder {
  fs::path path = fs::temp_directory_path() / fmt::format("eti-bench-report-{}", getpid());
  ScratchFolder() { fs::create_directories(path); }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
  ~ScratchFolder() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
};

std::vector<report::FigureRow> measure_all(const std::vector<const report::BenchRun*>& runs) {
  using Clock = std::chrono::steady_clock;
  ScratchFolder scratch;
  std::vector<report::FigureRow> rows;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    std::cerr << fmt::format("[{}/{}] {}: {}\n", i + 1, runs.size(), runs[i]->id, report::command_text(*runs[i]));
    const auto start = Clock::now();
    const double load_at_start = load_average();
    std::vector<report::FigureRow> measured_rows = report::measure(*runs[i], scratch.path);
    for (report::FigureRow& row : measured_rows) row.measured = measured(load_at_start);
    rows.insert(rows.end(), measured_rows.begin(), measured_rows.end());
    std::cerr << fmt::format("      {:.0f} s\n", std::chrono::duration<double>(Clock::now() - start).count());
  }
  return rows;
}

// The README keeps its rows of figures this run did not measure.
void write_outputs(const ReportOptions& options, const std::vector<report::FigureRow>& rows) {
  if (!options.readme.empty()) {
    const std::string text = eti::read_text_file(options.readme);
    const std::string table = report::markdown_table(report::merge_rows(rows, report::rows_in_section(text)));
    eti::write_text_atomically(options.readme, report::replace_report_section(text, table, options.readme));
  }
  if (!options.output.empty()) eti::write_text_atomically(options.output, report::markdown_table(rows));
  if (options.output.empty() && options.readme.empty()) std::cout << report::markdown_table(rows);
}

void run_report(const ReportOptions& options) {
  const std::vector<const report::BenchRun*> runs = selected_runs(options);
  if (options.list) {
    for (const auto* run : runs) std::cout << fmt::format("{:<10} {}\n", run->id, report::command_text(*run));
    return;
  }
  const std::vector<report::FigureRow> rows = measure_all(runs);
  const auto missing = std::count_if(rows.begin(), rows.end(), [](const auto& row) { return !row.ok; });
  if (missing > 0) {
    std::cout << report::markdown_table(rows);
    throw eti::Error(fmt::format("{} of {} figures not measured; nothing written", missing, rows.size()));
  }
  write_outputs(options, rows);
}

const eti::cli::Registration registration("bench report", [](CLI::App& root) {
  CLI::App& bench = eti::cli::subcommand_group(root, "bench", "Benchmarks");
  auto options = std::make_shared<ReportOptions>();
  CLI::App* app = bench.add_subcommand("report", "Run the benchmarks behind the README's figures and print the table");
  std::vector<std::string> ids;
  for (const report::BenchRun& run : report::bench_runs()) ids.push_back(run.id);
  app->add_option("--only", options->only, "runs to do, comma-separated (default: all)")
      ->delimiter(',')
      ->check(CLI::IsMember(ids));
  app->add_option("-o,--output", options->output, "write the table to this file (atomically) instead of stdout");
  app->add_option(
      "--readme", options->readme,
      fmt::format("replace the table between '{}' and '{}' in this file", report::kBeginMarker, report::kEndMarker));
  app->add_flag("--list", options->list, "print the runs and their commands, measure nothing");
  app->callback([options] { run_report(*options); });
});
}  // namespace
