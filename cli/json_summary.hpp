#pragma once
// `--json`: a command's summary as one JSON object on stdout instead of its human summary. The keys of every
// command's summary are declared in data-schema/cli-summaries-v1.json; errors, warnings and progress stay on stderr.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>

namespace eti::cli {
/// Adds `--json` to `command`.
inline CLI::Option* add_json_flag(CLI::App& command, bool& json) {
  return command.add_flag("--json", json,
                          "print the summary as one JSON object on stdout instead of text (keys: "
                          "data-schema/cli-summaries-v1.json)");
}

/// Prints `summary` (2-space indent) and a newline on stdout, and flushes.
void print_json(const nlohmann::ordered_json& summary);

/// A JSON number, or null for a value that is not finite (JSON has no NaN).
nlohmann::ordered_json number_or_null(double value);
}  // namespace eti::cli
