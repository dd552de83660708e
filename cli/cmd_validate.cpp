// eti validate FILE...: checks trial logs against data-schema/trial-log-v1.json.
#include <fmt/format.h>

#include <iostream>

#include "eti/common/error.hpp"
#include "eti/schema/scene.hpp"
#include "eti/schema/trial_log.hpp"
#include "json_summary.hpp"
#include "registry.hpp"

namespace {
struct ValidateOptions {
  std::vector<std::string> files;
  bool quiet = false;
  bool json = false;
};

// The message without the file's name in front.
std::string message_of(const std::string& file, const std::string& message) {
  return message.rfind(file + ": ", 0) == 0 ? message.substr(file.size() + 2) : message;
}

// A .json file is a scene description; anything else is a trial log. Problems go to stderr; `entry` gets the file's
// line of the --json summary.
bool check_scene_file(const std::string& file, bool quiet, nlohmann::ordered_json* entry) {
  try {
    const auto scene = eti::schema::parse_scene(eti::schema::load_scene_text(file), file);
    if (!quiet) std::cout << fmt::format("{}: ok (scene '{}', version {})\n", file, scene.name, scene.version);
    *entry = {{"path", file}, {"kind", "scene"}, {"ok", true}, {"issues", nlohmann::ordered_json::array()}};
    (*entry)["scene"] = scene.name;
    (*entry)["schema_version"] = scene.version;
    return true;
  } catch (const eti::Error& e) {
    const std::string message = message_of(file, e.what());
    std::cerr << fmt::format("{}: error: {}\n", file, message);
    nlohmann::ordered_json issues = nlohmann::ordered_json::array();
    issues.push_back({{"severity", "error"}, {"message", message}});
    *entry = {{"path", file}, {"kind", "scene"}, {"ok", false}, {"issues", issues}};
    return false;
  }
}

bool check_trial_log(const std::string& file, bool quiet, nlohmann::ordered_json* entry) {
  const eti::schema::ValidationReport report = eti::schema::validate_trial_log(file);
  nlohmann::ordered_json issues = nlohmann::ordered_json::array();
  for (const auto& issue : report.issues) {
    const std::string message = message_of(file, issue.message);
    const bool is_error = issue.severity == eti::schema::ValidationIssue::Severity::error;
    std::cerr << fmt::format("{}: {}: {}\n", file, is_error ? "error" : "warning", message);
    issues.push_back({{"severity", is_error ? "error" : "warning"}, {"message", message}});
  }
  if (report.ok() && !quiet)
    std::cout << fmt::format("{}: ok (trial-log schema {}, {} frames)\n", file, report.schema_version,
                             report.frame_count);
  *entry = {
      {"path", file},
      {"kind", "trial_log"},
      {"ok", report.ok()},
      {"issues", issues},
      {"schema_version",
       report.schema_version.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(report.schema_version)},
      {"frames", report.frame_count >= 0 ? nlohmann::ordered_json(report.frame_count) : nlohmann::ordered_json()}};
  return report.ok();
}

int run_validate(const ValidateOptions& options) {
  int failures = 0;
  nlohmann::ordered_json files = nlohmann::ordered_json::array();
  for (const std::string& file : options.files) {
    nlohmann::ordered_json entry;
    const bool scene = file.size() > 5 && file.ends_with(".json");
    const bool quiet = options.quiet || options.json;
    failures += (scene ? check_scene_file(file, quiet, &entry) : check_trial_log(file, quiet, &entry)) ? 0 : 1;
    files.push_back(std::move(entry));
  }
  if (options.json) eti::cli::print_json({{"files", files}, {"failed", failures}});
  return failures == 0 ? 0 : 1;
}

const eti::cli::Registration registration("validate", [](CLI::App& root) {
  auto options = std::make_shared<ValidateOptions>();
  CLI::App* command =
      root.add_subcommand("validate", "Check trial logs (.h5) and scene descriptions (.json) against the data schema");
  command->add_option("files", options->files, "trial logs (.h5) or scene files (.json)")->required();
  command->add_flag("-q,--quiet", options->quiet, "print only problems");
  eti::cli::add_json_flag(*command, options->json);
  command->callback([options] {
    const int status = run_validate(*options);
    if (status != 0) throw eti::cli::ExitStatus{status};
  });
});
}  // namespace
