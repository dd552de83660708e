#pragma once
// The figures of `eti bench report`: which commands measure them and how each figure is read from the output, declared
// once here so that the README's figures table is whatever these commands print on the machine at hand.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace eti::cli::report {
/// A figure and how it is read from the output of its run's last command (throws eti::Error when it is not there).
struct FigureReader {
  std::string figure;
  std::function<std::string(const std::string& output)> read;
};

/// One run: the `eti` command lines it runs in order (the token "{dir}" stands for a scratch folder) and the figures it
/// gives.
struct BenchRun {
  std::string id;
  std::vector<std::vector<std::string>> commands;
  std::vector<FigureReader> figures;
};

struct FigureRow {
  std::string figure;
  std::string value;
  std::string command;   // as a user types it, the scratch folder left out
  std::string measured;  // when and on what load ("2026-12-25, load 0.41-1.02")
  bool ok = true;        // false: the run failed and `value` says how
};

/// Every run of the report, in the order of the table.
const std::vector<BenchRun>& bench_runs();
/// The command lines of a run as a user types them ("eti bench scene --frames 60", joined by " && ").
std::string command_text(const BenchRun& run);
/// Runs a run's commands with `scratch` for "{dir}" and reads its figures; a command that fails leaves its figures not
/// ok, with the command's last error line as their value.
std::vector<FigureRow> measure(const BenchRun& run, const std::filesystem::path& scratch);

/// The rows as a Markdown table (figure | value | command | measured).
std::string markdown_table(const std::vector<FigureRow>& rows);
/// The rows of the table between the report's markers in `text` (none when it has no such table).
std::vector<FigureRow> rows_in_section(const std::string& text);
/// Every declared figure in declaration order: the fresh row where there is one, else the old row of that figure
/// (figures measured neither now nor before are left out).
std::vector<FigureRow> merge_rows(const std::vector<FigureRow>& fresh, const std::vector<FigureRow>& old);
/// `text` with the part between the report's begin and end markers replaced by `table`; throws eti::Error naming
/// `what` when the markers are missing or out of order.
std::string replace_report_section(const std::string& text, const std::string& table, const std::string& what);
inline constexpr const char* kBeginMarker = "<!-- eti bench report: begin -->";
inline constexpr const char* kEndMarker = "<!-- eti bench report: end -->";

/// The numbers captured by `pattern`'s groups on the first line of `output` it matches (std::regex ECMAScript, matched
/// against each line); throws eti::Error when no line matches.
std::vector<std::string> line_captures(const std::string& output, const std::string& pattern);
}  // namespace eti::cli::report
