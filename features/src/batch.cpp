#include "eti/features/batch.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>

#include "eti/common/error.hpp"

namespace eti::features {
namespace fs = std::filesystem;

std::vector<fs::path> collect_trial_logs(const std::vector<fs::path>& inputs) {
  std::vector<fs::path> logs;
  for (const fs::path& input : inputs) {
    std::error_code error;
    if (!fs::is_directory(input, error)) {
      logs.push_back(input);
      continue;
    }
    std::vector<fs::path> found;
    for (fs::recursive_directory_iterator it(input, fs::directory_options::skip_permission_denied, error), end;
         !error && it != end; it.increment(error))
      if (it->path().extension() == ".h5" && !it->is_directory()) found.push_back(it->path());
    if (error) throw Error(fmt::format("{}: cannot list directory ({})", input.string(), error.message()));
    if (found.empty()) throw Error(fmt::format("{}: no *.h5 trial logs in this directory", input.string()));
    std::sort(found.begin(), found.end());
    logs.insert(logs.end(), found.begin(), found.end());
  }
  return logs;
}

std::vector<FeatureRow> extract_batch(const std::vector<fs::path>& logs, const FeatureParameters& params,
                                      const BatchOptions& options) {
  std::vector<FeatureRow> rows(logs.size());
  std::atomic<std::size_t> next{0};
  std::size_t finished = 0;
  std::mutex progress_mutex;
  auto work = [&] {
    for (std::size_t i = next++; i < logs.size(); i = next++) {
      rows[i] = extract_features(logs[i], params);
      std::lock_guard lock(progress_mutex);
      ++finished;
      if (options.progress) options.progress(finished, logs.size());
    }
  };
  const unsigned threads =
      std::clamp<unsigned>(options.threads, 1, static_cast<unsigned>(std::max<std::size_t>(1, logs.size())));
  {
    std::vector<std::jthread> workers;
    for (unsigned t = 1; t < threads; ++t) workers.emplace_back(work);
    work();
  }
  return rows;
}
}  // namespace eti::features
