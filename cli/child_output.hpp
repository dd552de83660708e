#pragma once
// Runs this executable (`eti ARGS...`) as a child process and captures what it prints, for commands that gather
// other commands' figures (eti bench report).
#include <string>
#include <vector>

namespace eti::cli {
struct ChildOutput {
  int exit_status = 0;  // the child's exit status; 128 + N when signal N ended it
  std::string out;      // everything it wrote to stdout
  std::string err;      // everything it wrote to stderr
};

/// Runs `/proc/self/exe args...` and waits for it. Throws eti::Error when the child cannot be started.
ChildOutput run_self(const std::vector<std::string>& args);
}  // namespace eti::cli
