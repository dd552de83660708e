#include "eti/schema/trial_log.hpp"

#include <fmt/chrono.h>
#include <fmt/format.h>

#include <charconv>
#include <chrono>

#include "eti/common/error.hpp"
#include "eti/common/version.hpp"
#include "trial_log_h5.hpp"

namespace eti::schema {

const nlohmann::json& trial_log_schema() {
  static const nlohmann::json schema = nlohmann::json::parse(embedded_text("trial-log-v1.json"));
  return schema;
}

SchemaVersion parse_schema_version(std::string_view text) {
  SchemaVersion version;
  const size_t dot = text.find('.');
  auto parse_int = [&](std::string_view part, int& out) {
    auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), out);
    return ec == std::errc() && end == part.data() + part.size() && !part.empty() && out >= 0;
  };
  if (dot == std::string_view::npos || !parse_int(text.substr(0, dot), version.major) ||
      !parse_int(text.substr(dot + 1), version.minor))
    throw Error(fmt::format("malformed schema_version '{}' (expected MAJOR.MINOR)", text));
  return version;
}

h5::Handle open_trial_log(const std::filesystem::path& path) {
  h5::Handle file = h5::open_file_read(path);
  const hid_t root = file.get();
  if (!h5::has_attribute(root, "schema_name") || !h5::has_attribute(root, "schema_version"))
    throw Error(fmt::format("{}: not a trial log (no schema_name / schema_version attribute)", path.string()));
  const std::string name = h5::read_string_attribute(root, "schema_name");
  if (name != kTrialLogName) throw Error(fmt::format("{}: schema '{}' is not {}", path.string(), name, kTrialLogName));
  const std::string version_text = h5::read_string_attribute(root, "schema_version");
  const SchemaVersion version = parse_schema_version(version_text);
  if (version.major > kTrialLogMajor)
    throw Error(fmt::format("{}: trial-log schema {} is newer than this tool reads ({}.x); upgrade eti", path.string(),
                            version_text, kTrialLogMajor));
  if (version.major < kTrialLogMajor)
    throw Error(fmt::format("{}: trial-log schema {} is older than this tool reads ({}.x)", path.string(), version_text,
                            kTrialLogMajor));
  return file;
}

void write_trial_log_header(hid_t file) {
  h5::write_attribute(file, "schema_name", kTrialLogName);
  h5::write_attribute(file, "schema_version", fmt::format("{}.{}", kTrialLogMajor, kTrialLogMinor));
  const auto now = std::chrono::floor<std::chrono::seconds>(std::chrono::system_clock::now());
  h5::write_attribute(file, "created_utc", fmt::format("{:%Y-%m-%dT%H:%M:%SZ}", now));
}

void write_outcome(hid_t file, const LoggedOutcome& outcome) {
  h5::Handle group = h5::require_group(file, "outcome");
  h5::write_attribute(group.get(), "result", name(outcome.result));
  h5::write_attribute(group.get(), "end_time_s", outcome.end_time_s);
  if (outcome.placement_time_s.has_value())
    h5::write_attribute(group.get(), "placement_time_s", *outcome.placement_time_s);
  if (outcome.recovered) h5::write_attribute(group.get(), "recovered", std::int64_t{1});
}

bool ValidationReport::ok() const { return error_count() == 0; }

size_t ValidationReport::error_count() const {
  size_t count = 0;
  for (const auto& issue : issues) count += issue.severity == ValidationIssue::Severity::error ? 1 : 0;
  return count;
}
}  // namespace eti::schema
