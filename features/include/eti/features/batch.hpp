#pragma once
// Features of many logs in parallel. One bad log never stops the others: its row carries the reason.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <vector>

#include "eti/features/features.hpp"

namespace eti::features {

/// Expands the inputs: a file is itself, a directory gives every *.h5 below it (recursively, sorted). A path that
/// does not exist is kept (its row will say so). Throws eti::Error when a directory holds no *.h5 at all.
std::vector<std::filesystem::path> collect_trial_logs(const std::vector<std::filesystem::path>& inputs);

struct BatchOptions {
  unsigned threads = 2;  // worker processes (HDF5 1.10 serialises threads within one process)
  /// Called after each finished log with (finished, total), in the calling thread.
  std::function<void(std::size_t finished, std::size_t total)> progress;
};

/// Rows in the order of `logs`.
std::vector<FeatureRow> extract_batch(const std::vector<std::filesystem::path>& logs,
                                      const FeatureParameters& params = {}, const BatchOptions& options = {});
}  // namespace eti::features
