#pragma once
// The program director's cohort run: find trial logs, extract features in parallel (cached by log content hash,
// resumable), score them with a model, and write features.csv, scores.csv, trainees.csv, agreement.csv and
// report.html into an output folder. Every file is written atomically; run.json is written last.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "eti/cohort/compare.hpp"
#include "eti/features/features.hpp"

namespace eti::cohort {

struct Shard {
  int index = 0;  // 0-based
  int count = 1;
};
/// Parses "I/N" with 0 <= I < N.
Shard parse_shard(const std::string& text);

struct CohortOptions {
  std::vector<std::filesystem::path> inputs;  // folders (searched recursively for *.h5) or log files
  std::filesystem::path model;
  std::vector<std::filesystem::path> ratings;  // ratings CSVs (data-schema/ratings-v1.md); any number of raters
  std::filesystem::path out;
  std::optional<std::filesystem::path> cache;  // default: <out>/cache
  unsigned workers = 2;
  std::optional<Shard> shard;             // only features of this shard (then `eti cohort merge`)
  double gum_force_limit_N = 10.0;        // flag trials whose gum_force_max_N exceeds this
  std::optional<CompareOptions> compare;  // a condition comparison in the report
  bool report = true;
  std::function<void(std::size_t done, std::size_t total, std::size_t cached)> progress;
};

/// One log found under the inputs: its position in the sorted list of all logs and its content hash.
struct LogEntry {
  std::size_t index = 0;
  std::string path;
  std::string hash;  // 16 hex digits (FNV-1a 64 of the bytes)
};

struct CohortSummary {
  std::size_t logs = 0, cached = 0, extracted = 0, unreadable = 0, scored = 0;
  std::vector<std::string> warnings;  // the analysis's warnings (eti/cohort/warnings.hpp), also in the report
};

/// FNV-1a 64-bit hash of a file's bytes, as 16 hex digits; throws eti::Error when it cannot be read.
std::string content_hash(const std::filesystem::path& file);

/// Finds the logs (sorted), keeps this shard's (index % N == I) and extracts their rows (from the cache when the
/// log's hash is there; every new row is cached atomically as soon as its chunk finishes, so a killed run resumes).
std::vector<features::FeatureRow> extract_cohort(const CohortOptions& options, std::vector<LogEntry>* entries,
                                                 CohortSummary* summary);

/// The whole run. With a shard, writes only features.csv and shard.json (for `merge_cohort`).
CohortSummary run_cohort(const CohortOptions& options);

/// Merges shard folders (each written by run_cohort with a shard) into the outputs of a single-machine run:
/// rows in the global log order, then scoring and the report exactly as run_cohort does.
CohortSummary merge_cohort(const std::vector<std::filesystem::path>& shard_dirs, const CohortOptions& options);
}  // namespace eti::cohort
