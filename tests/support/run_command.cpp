#include "run_command.hpp"

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace eti::test {
namespace {
std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}
}  // namespace

std::string shell_quote(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

CommandResult run_command(const std::string& command) {
  std::random_device entropy;
  const auto base = std::filesystem::temp_directory_path() / ("eti-cmd-" + std::to_string(entropy()));
  const auto out_path = base.string() + ".out";
  const auto err_path = base.string() + ".err";
  const std::string full = command + " >" + shell_quote(out_path) + " 2>" + shell_quote(err_path);
  const int raw = std::system(full.c_str());
  CommandResult result;
  result.exit_status = raw == -1 ? -1 : WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  result.stdout_text = slurp(out_path);
  result.stderr_text = slurp(err_path);
  std::filesystem::remove(out_path);
  std::filesystem::remove(err_path);
  return result;
}
}  // namespace eti::test
