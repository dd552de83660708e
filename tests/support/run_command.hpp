#pragma once
// Runs a shell command for CLI tests, capturing exit status, stdout and stderr separately.
#include <string>

namespace eti::test {
struct CommandResult {
  int exit_status = -1;
  std::string stdout_text;
  std::string stderr_text;
};

/// Runs `command` through /bin/sh. Never throws for a failing command; the status says what happened.
CommandResult run_command(const std::string& command);

/// Single-quotes a string for /bin/sh.
std::string shell_quote(const std::string& text);
}  // namespace eti::test
