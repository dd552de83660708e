// eti validate FILE...: checks trial logs against data-schema/trial-log-v1.json.
#include <fmt/format.h>

#include <iostream>

#include "eti/schema/trial_log.hpp"
#include "registry.hpp"

namespace {
struct ValidateOptions {
  std::vector<std::string> files;
  bool quiet = false;
};

int run_validate(const ValidateOptions& options) {
  int failures = 0;
  for (const std::string& file : options.files) {
    const eti::schema::ValidationReport report = eti::schema::validate_trial_log(file);
    for (const auto& issue : report.issues) {
      std::string message = issue.message;
      if (message.rfind(file + ": ", 0) == 0) message.erase(0, file.size() + 2);
      const bool is_error = issue.severity == eti::schema::ValidationIssue::Severity::error;
      std::cerr << fmt::format("{}: {}: {}\n", file, is_error ? "error" : "warning", message);
    }
    if (report.ok()) {
      if (!options.quiet)
        std::cout << fmt::format("{}: ok (trial-log schema {}, {} frames)\n", file, report.schema_version,
                                 report.frame_count);
    } else {
      ++failures;
    }
  }
  return failures == 0 ? 0 : 1;
}

const eti::cli::Registration registration("validate", [](CLI::App& root) {
  auto options = std::make_shared<ValidateOptions>();
  CLI::App* command = root.add_subcommand("validate", "Check trial logs against the data schema");
  command->add_option("files", options->files, "trial logs (.h5)")->required();
  command->add_flag("-q,--quiet", options->quiet, "print only problems");
  command->callback([options] {
    const int status = run_validate(*options);
    if (status != 0) throw eti::cli::ExitStatus{status};
  });
});
}  // namespace
