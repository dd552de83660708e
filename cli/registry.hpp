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

/// Exit status for a command callback: thrown from a callback to end the program with this status after its own
/// message has been printed.
struct ExitStatus {
  int code;
};
}  // namespace eti::cli
