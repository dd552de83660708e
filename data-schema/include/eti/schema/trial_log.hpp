#pragma once
// The trial-log contract (data-schema/trial-log-v1.json) for readers and writers, and the validator.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace eti::schema {

inline constexpr int kTrialLogMajor = 1;
inline constexpr int kTrialLogMinor = 2;
inline constexpr std::string_view kTrialLogName = "eti-trial-log";

/// Text of an embedded schema file by name (e.g. "trial-log-v1.json"); generated at build time.
std::string_view embedded_text(std::string_view name);

struct SchemaVersion {
  int major = 0;
  int minor = 0;
};
/// Parses "MAJOR.MINOR"; throws eti::Error on anything else.
SchemaVersion parse_schema_version(std::string_view text);

struct ValidationIssue {
  enum class Severity { error, warning };
  Severity severity;
  std::string message;  // one line, naming the object
};

struct ValidationReport {
  std::vector<ValidationIssue> issues;
  std::string schema_version;  // as found in the file, empty if unreadable
  long long frame_count = -1;  // complete rows along 'frames' (the shortest in an incomplete log), -1 if unknown
  /// In an incomplete log: datasets longer than their dimension's complete rows, with that row count.
  std::vector<std::pair<std::string, long long>> rows_beyond_complete;
  bool ok() const;
  size_t error_count() const;
};

/// Checks a file against the machine-readable schema: HDF5 at all, version, required groups / datasets /
/// attributes, dtypes, shapes (with named dimensions), units attributes, monotonic time, finite values, enums and
/// ranges. Never throws for a bad file: every problem becomes an issue.
ValidationReport validate_trial_log(const std::filesystem::path& path);
}  // namespace eti::schema

namespace eti::schema {
/// Renders the machine-readable trial-log schema as Markdown tables (groups, attributes, datasets with dtype,
/// shape, units, rules; dimensions; enums). data-schema/trial-log-v1.md embeds exactly this text, and a test keeps
/// the two equal, so the document can never drift from the schema the validator uses.
std::string trial_log_schema_markdown();
}  // namespace eti::schema
