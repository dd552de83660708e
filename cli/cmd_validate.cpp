// eti validate FILE...: checks trial logs against data-schema/trial-log-v1.json.
#include <fmt/format.h>

#include <iostream>

#include "eti/common/error.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "registry.hpp"

namespace {
struct ValidateOptions {
  std::vector<std::string> files;
  bool quiet = false;
};

// A .json file is a scene description; anything else is a trial log.
bool check_scene_file(const std::string& file, bool quiet) {
  try {
    const auto scene = eti::schema::parse_scene(eti::schema::load_scene_text(file), file);
    if (!quiet) std::cout << fmt::format("{}: ok (scene '{}', version {})\n", file, scene.name, scene.version);
    return true;
  } catch (const eti::Error& e) {
    std::string message = e.what();
    if (message.rfind(file + ": ", 0) == 0) message.erase(0, file.size() + 2);
    std::cerr << fmt::format("{}: error: {}\n", file, message);
    return false;
  }
}

int run_validate(const ValidateOptions& options) {
  int failures = 0;
  for (const std::string& file : options.files) {
    if (file.size() > 5 && file.ends_with(".json")) {
      failures += check_scene_file(file, options.quiet) ? 0 : 1;
      continue;
    }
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
  CLI::App* command =
      root.add_subcommand("validate", "Check trial logs (.h5) and scene descriptions (.json) against the data schema");
  command->add_option("files", options->files, "trial logs (.h5) or scene files (.json)")->required();
  command->add_flag("-q,--quiet", options->quiet, "print only problems");
  command->callback([options] {
    const int status = run_validate(*options);
    if (status != 0) throw eti::cli::ExitStatus{status};
  });
});
}  // namespace
