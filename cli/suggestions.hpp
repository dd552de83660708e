#pragma once
// A mistyped command or long option, found before CLI11 parses (CLI11 reports a missing required option first and
// never says what was meant): one line naming the word and the closest name.
#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <vector>

namespace eti::cli {
/// The error line for the first word of `args` (argv without the program) that is neither a subcommand where only
/// subcommands may come nor a long option of the command it follows; nullopt when there is none. The closest name
/// within two edits is suggested.
std::optional<std::string> misspelled_word(const CLI::App& root, const std::vector<std::string>& args);
}  // namespace eti::cli
