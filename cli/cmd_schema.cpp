// eti schema: prints the machine-readable trial-log schema this build was made with.
#include <iostream>

#include "eti/schema/trial_log.hpp"
#include "registry.hpp"

namespace {
const eti::cli::Registration registration("schema", [](CLI::App& root) {
  CLI::App* command = root.add_subcommand("schema", "Print the trial-log schema (JSON) this build reads and writes");
  auto markdown = std::make_shared<bool>(false);
  command->add_flag("--markdown", *markdown, "print it as the Markdown tables of data-schema/trial-log-v1.md");
  command->callback([markdown] {
    if (*markdown) {
      std::cout << eti::schema::trial_log_schema_markdown();
    } else {
      std::cout << eti::schema::embedded_text("trial-log-v1.json");
    }
  });
});
}  // namespace
