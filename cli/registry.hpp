#pragma once
// Self-registration of subcommands: a cmd_*.cpp file defines a setup function and a static Registration.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace eti::cli {
/// Adds a subcommand (and its callback) to the root app.
using CommandSetup = std::function<void(CLI::App& root)>;

struct CommandEntry {
  std::string name;
  CommandSetup setup;
};

std::vector<CommandEntry>& command_registry();

struct Registration {
  Registration(std::string name, CommandSetup setup) {
    command_registry().push_back({std::move(name), std::move(setup)});
  }
};

/// Returns the subcommand `name` of `parent`, creating it (with `description`) the first time. Lets several files
/// add sub-subcommands to one group, e.g. `eti bench sim` and `eti bench scoring`.
inline CLI::App& subcommand_group(CLI::App& parent, const std::string& name, const std::string& description) {
  for (CLI::App* existing : parent.get_subcommands([](CLI::App*) { return true; }))
    if (existing->get_name() == name) return *existing;
  CLI::App* group = parent.add_subcommand(name, description);
  group->require_subcommand(1);
  return *group;
}

/// Exit status for a command callback: thrown from a callback to end the program with this status after its own
/// message has been printed.
struct ExitStatus {
  int code;
};
}  // namespace eti::cli
