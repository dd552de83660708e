#pragma once
// Self-registration of subcommands: a cmd_*.cpp file defines a setup function and a static Registration.
#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "eti/common/worker_team.hpp"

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

/// `--threads` of a command that simulates: by default the cores free as the command starts (eti::free_cores). The
/// thread count never changes a result.
inline CLI::Option* add_threads_option(CLI::App& command, int& threads, const std::string& what) {
  threads = eti::free_cores();
  return command
      .add_option("--threads", threads,
                  what + " (default: the cores free as the command starts; results are identical at any count)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
}

/// A number option that must be finite and in [low, high] (CLI11's Range lets NaN through).
inline CLI::Validator finite_in(double low, double high, const std::string& unit) {
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        std::size_t used = 0;
        double value = 0;
        try {
          value = std::stod(text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != text.size()) return "'" + text + "' is not a number";
        if (!std::isfinite(value) || value < low || value > high)
          return text + " is outside [" + CLI::detail::to_string(low) + ", " + CLI::detail::to_string(high) + "]" +
                 (unit.empty() ? "" : " " + unit);
        return "";
      },
      "in [" + CLI::detail::to_string(low) + ", " + CLI::detail::to_string(high) + "]" +
          (unit.empty() ? "" : " " + unit));
}

/// A whole-number option in [low, high], refusing what CLI11's conversion lets through (a 20-digit number
/// saturates to the largest one instead of failing).
inline CLI::Validator whole_number_in(long long low, long long high) {
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        long long value = 0;
        const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
        if (error == std::errc::result_out_of_range || (error == std::errc() && (value < low || value > high)))
          return text + " is outside [" + std::to_string(low) + ", " + std::to_string(high) + "]";
        if (error != std::errc() || end != text.data() + text.size()) return "'" + text + "' is not a whole number";
        return "";
      },
      "in [" + std::to_string(low) + ", " + std::to_string(high) + "]");
}

/// Exit status for a command callback: thrown from a callback to end the program with this status after its own
/// message has been printed.
struct ExitStatus {
  int code;
};
}  // namespace eti::cli
