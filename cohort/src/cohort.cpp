#include "eti/cohort/cohort.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "eti/cohort/outputs.hpp"
#include "eti/cohort/report.hpp"
#include "eti/common/atomic_file.hpp"
#include "eti/common/error.hpp"
#include "eti/features/batch.hpp"
#include "eti/features/features_csv.hpp"
#include "eti/scoring/model.hpp"
#include "eti/scoring/score.hpp"

namespace fs = std::filesystem;

namespace eti::cohort {
namespace {
fs::path cache_dir(const CohortOptions& options) { return options.cache ? *options.cache : options.out / "cache"; }

fs::path cache_entry(const CohortOptions& options, const std::string& hash) {
  // The features version is part of the key: new definitions never reuse old rows.
  return cache_dir(options) / fmt::format("{}-features-{}.csv", hash, features::kFeaturesVersion);
}

// Test hook for the resume test: ETI_COHORT_KILL_AFTER=K kills this process with SIGKILL after K logs were
// extracted and cached in this run (a real, uncatchable kill in the middle of a run).
std::size_t kill_after() {
  const char* text = std::getenv("ETI_COHORT_KILL_AFTER");
  return text ? static_cast<std::size_t>(std::strtoull(text, nullptr, 10)) : 0;
}

nlohmann::json entries_json(const std::vector<LogEntry>& entries) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& e : entries) list.push_back({{"index", e.index}, {"path", e.path}, {"hash", e.hash}});
  return list;
}

std::string scores_csv_all(const scoring::ScoringModel& model, const CohortAnalysis& analysis) {
  return scoring::scores_to_csv(model, analysis.scores);
}

CohortSummary finish(const std::vector<features::FeatureRow>& rows, const std::vector<LogEntry>& entries,
                     CohortSummary summary, const CohortOptions& options) {
  const scoring::ScoringModel model = scoring::load_model(options.model);
  std::vector<std::string> ratings_files;
  for (const auto& r : options.ratings) ratings_files.push_back(r.string());
  const auto ratings = read_ratings(ratings_files, model.scale);
  const CohortAnalysis analysis = analyse_cohort(rows, model, ratings, options.gum_force_limit_N, options.compare);
  for (const auto& s : analysis.scores) summary.scored += s.scored;
  summary.warnings = analysis.warnings;
  fs::create_directories(options.out);
  // Each file atomically; run.json last, so a folder with run.json holds one complete, consistent run.
  fs::remove(options.out / "run.json");
  write_text_atomically(options.out / "features.csv", features::features_csv(rows));
  write_text_atomically(options.out / "scores.csv", scores_csv_all(model, analysis));
  write_text_atomically(options.out / "trainees.csv", trainees_csv(analysis));
  write_text_atomically(options.out / "flags.csv", flags_csv(analysis));
  write_text_atomically(options.out / "agreement.csv", agreement_csv(analysis));
  if (analysis.comparison)
    write_text_atomically(options.out / "compare.txt", comparison_table(*analysis.comparison, *options.compare));
  if (options.report) write_text_atomically(options.out / "report.html", html_report(rows, model, analysis, options));
  nlohmann::json run = {{"schema", "eti-cohort-run"},
                        {"schema_version", "1.0"},
                        {"model", options.model.string()},
                        {"features_version", std::string(features::kFeaturesVersion)},
                        {"logs", summary.logs},
                        {"unreadable", summary.unreadable},
                        {"scored", summary.scored},
                        {"trials", entries_json(entries)}};
  write_text_atomically(options.out / "run.json", run.dump(2) + "\n");
  return summary;
}
}  // namespace

Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  Shard shard;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t used = 0;
    shard.index = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("index");
    shard.count = std::stoi(text.substr(slash + 1), &used);
    if (used != text.size() - slash - 1) throw std::invalid_argument("count");
  } catch (const std::exception&) {
    throw Error(fmt::format("--shard '{}': expected I/N with integers 0 <= I < N", text));
  }
  if (shard.count < 1 || shard.index < 0 || shard.index >= shard.count)
    throw Error(fmt::format("--shard '{}': expected I/N with 0 <= I < N", text));
  return shard;
}

std::string content_hash(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(fmt::format("{}: cannot be read", file.string()));
  std::uint64_t hash = 14695981039346656037ULL;  // FNV-1a 64
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const auto got = static_cast<std::size_t>(in.gcount());
    for (std::size_t i = 0; i < got; ++i) {
      hash ^= static_cast<unsigned char>(buffer[i]);
      hash *= 1099511628211ULL;
    }
  }
  return fmt::format("{:016x}", hash);
}

std::vector<features::FeatureRow> extract_cohort(const CohortOptions& options, std::vector<LogEntry>* entries_out,
                                                 CohortSummary* summary) {
  if (options.inputs.empty()) throw Error("cohort: no input folders or logs");
  for (const fs::path& input : options.inputs)
    if (!fs::exists(input)) throw Error(fmt::format("{}: no such folder or trial log", input.string()));
  const std::vector<fs::path> all = features::collect_trial_logs(options.inputs);
  std::vector<LogEntry> entries;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (options.shard && static_cast<int>(i % static_cast<std::size_t>(options.shard->count)) != options.shard->index)
      continue;
    LogEntry e{i, all[i].string(), ""};
    try {
      e.hash = content_hash(all[i]);
    } catch (const Error&) {
      e.hash = "unreadable";
    }
    entries.push_back(std::move(e));
  }
  summary->logs = entries.size();
  fs::create_directories(cache_dir(options));
  std::vector<features::FeatureRow> rows(entries.size());
  std::vector<std::size_t> uncached_logs;
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const fs::path entry = cache_entry(options, entries[k].hash);
    if (entries[k].hash != "unreadable" && fs::exists(entry)) {
      try {
        auto cached = features::parse_features_csv(read_text_file(entry));
        if (cached.size() == 1) {
          rows[k] = std::move(cached[0]);
          rows[k].source = entries[k].path;
          ++summary->cached;
          continue;
        }
      } catch (const Error&) {
        // A damaged cache entry is recomputed.
      }
    }
    uncached_logs.push_back(k);
  }
  const std::size_t total = entries.size();
  std::size_t done = summary->cached;
  if (options.progress) options.progress(done, total, summary->cached);
  // Chunks of a few logs per worker: every finished chunk is cached at once, so a killed run loses at most one
  // chunk of work.
  const std::size_t chunk = std::max<std::size_t>(4, 4 * std::max(1u, options.workers));
  const std::size_t kill_limit = kill_after();
  std::size_t extracted_here = 0;
  for (std::size_t start = 0; start < uncached_logs.size(); start += chunk) {
    const std::size_t end = std::min(uncached_logs.size(), start + chunk);
    std::vector<fs::path> paths;
    for (std::size_t t = start; t < end; ++t) paths.emplace_back(entries[uncached_logs[t]].path);
    features::BatchOptions batch;
    batch.threads = std::max(1u, options.workers);
    batch.progress = [&](std::size_t finished, std::size_t) {
      if (options.progress) options.progress(done + finished, total, summary->cached);
    };
    std::vector<features::FeatureRow> got = features::extract_batch(paths, {}, batch);
    for (std::size_t t = start; t < end; ++t) {
      const std::size_t k = uncached_logs[t];
      rows[k] = std::move(got[t - start]);
      rows[k].source = entries[k].path;
      ++summary->extracted;
      // Unreadable logs are not cached: the next run tries them again (the file may be complete by then).
      if (rows[k].log_error.empty() && entries[k].hash != "unreadable")
        write_text_atomically(cache_entry(options, entries[k].hash), features::features_csv({rows[k]}));
      if (kill_limit && ++extracted_here >= kill_limit) {
        std::fflush(nullptr);
        ::kill(::getpid(), SIGKILL);
      }
    }
    done += end - start;
  }
  for (const auto& row : rows) summary->unreadable += !row.log_error.empty();
  *entries_out = std::move(entries);
  return rows;
}

CohortSummary run_cohort(const CohortOptions& options) {
  if (options.out.empty()) throw Error("cohort: no output folder (-o)");
  if (!options.shard && !fs::exists(options.model))
    throw Error(fmt::format("{}: model file does not exist", options.model.string()));
  CohortSummary summary;
  std::vector<LogEntry> entries;
  const std::vector<features::FeatureRow> rows = extract_cohort(options, &entries, &summary);
  if (options.shard) {
    fs::create_directories(options.out);
    fs::remove(options.out / "shard.json");
    write_text_atomically(options.out / "features.csv", features::features_csv(rows));
    const nlohmann::json shard = {{"schema", "eti-cohort-shard"},
                                  {"schema_version", "1.0"},
                                  {"shard", options.shard->index},
                                  {"of", options.shard->count},
                                  {"features_version", std::string(features::kFeaturesVersion)},
                                  {"trials", entries_json(entries)}};
    write_text_atomically(options.out / "shard.json", shard.dump(2) + "\n");
    return summary;
  }
  return finish(rows, entries, summary, options);
}

CohortSummary merge_cohort(const std::vector<fs::path>& shard_dirs, const CohortOptions& options) {
  if (shard_dirs.empty()) throw Error("cohort merge: no shard folders");
  struct Indexed {
    LogEntry entry;
    features::FeatureRow row;
  };
  std::vector<Indexed> all;
  std::set<int> shards_seen;
  int count = -1;
  for (const fs::path& dir : shard_dirs) {
    const fs::path manifest = dir / "shard.json";
    if (!fs::exists(manifest)) throw Error(fmt::format("{}: no shard.json (not a finished shard)", dir.string()));
    // Any nlohmann exception below is a malformed manifest (a missing key, a wrong type): one error naming it.
    try {
      const nlohmann::json shard = nlohmann::json::parse(read_text_file(manifest));
      if (!shard.is_object()) throw Error(fmt::format("{}: not a shard", manifest.string()));
      if (shard.value("schema", "") != "eti-cohort-shard")
        throw Error(fmt::format("{}: not a shard", manifest.string()));
      const int of = shard.at("of").get<int>(), index = shard.at("shard").get<int>();
      if (count >= 0 && of != count)
        throw Error(fmt::format("{}: shard of {} mixed with shards of {}", dir.string(), of, count));
      count = of;
      if (!shards_seen.insert(index).second) throw Error(fmt::format("{}: shard {} given twice", dir.string(), index));
      std::vector<features::FeatureRow> rows = features::parse_features_csv(read_text_file(dir / "features.csv"));
      const auto& trials = shard.at("trials");
      if (trials.size() != rows.size())
        throw Error(fmt::format("{}: features.csv and shard.json disagree on the number of trials", dir.string()));
      for (std::size_t k = 0; k < rows.size(); ++k) {
        Indexed item;
        item.entry = {trials[k].at("index").get<std::size_t>(), trials[k].at("path").get<std::string>(),
                      trials[k].at("hash").get<std::string>()};
        item.row = std::move(rows[k]);
        item.row.source = item.entry.path;
        all.push_back(std::move(item));
      }
    } catch (const nlohmann::json::exception& e) {
      throw Error(fmt::format("{}: {}", manifest.string(), e.what()));
    }
  }
  if (static_cast<int>(shards_seen.size()) != count)
    throw Error(fmt::format("cohort merge: {} of {} shards given", shards_seen.size(), count));
  std::sort(all.begin(), all.end(), [](const Indexed& a, const Indexed& b) { return a.entry.index < b.entry.index; });
  std::vector<features::FeatureRow> rows;
  std::vector<LogEntry> entries;
  CohortSummary summary;
  for (auto& item : all) {
    summary.unreadable += !item.row.log_error.empty();
    rows.push_back(std::move(item.row));
    entries.push_back(std::move(item.entry));
  }
  summary.logs = rows.size();
  return finish(rows, entries, summary, options);
}
}  // namespace eti::cohort
