#include <fmt/format.h>

#include <algorithm>
#include <iostream>

#include "eti/common/error.hpp"
#include "eti/common/version.hpp"
#include "registry.hpp"
#include "suggestions.hpp"

namespace eti::cli {
std::vector<CommandEntry>& command_registry() {
  static std::vector<CommandEntry> registry;
  return registry;
}
}  // namespace eti::cli

int main(int argc, char** argv) {
  CLI::App app{"eti: physics-based neonatal endotracheal intubation training toolchain"};
  app.set_version_flag("--version",
                       fmt::format("eti {} (git {}, {})", eti::tool_version(), eti::git_hash(), eti::build_flags()));
  app.require_subcommand(1);
  auto& registry = eti::cli::command_registry();
  std::sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& entry : registry) entry.setup(app);
  if (const auto misspelled = eti::cli::misspelled_word(app, std::vector<std::string>(argv + 1, argv + argc))) {
    std::cerr << *misspelled << "\n";
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version end here with status 0; every usage error is status 2.
    const int status = app.exit(e);
    return status == 0 ? 0 : 2;
  } catch (const eti::cli::ExitStatus& status) {
    return status.code;
  } catch (const eti::Error& e) {
    std::cerr << "eti: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "eti: internal error: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
