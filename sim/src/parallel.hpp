#pragma once
// Deterministic parallel loops: every index is computed by exactly the same code whatever thread runs it, and no
// two indices write the same memory, so results do not depend on the thread count or the schedule.
#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace eti::sim::detail {
/// How loops may split: `threads` workers, and loops shorter than `min_items` run on the calling thread (waking the
/// team costs more than it saves). Neither changes any result.
struct Parallelism {
  int threads = 1;
  std::int64_t min_items = 1024;
  bool serial(std::int64_t count) const { return threads <= 1 || count < min_items; }
  /// For loops whose items each cost about `items_each` of the cheap ones (a cluster fit: dozens of members and a
  /// rotation), so they go parallel at proportionally shorter lengths.
  Parallelism heavier(std::int64_t items_each) const {
    return {threads, std::max<std::int64_t>(1, min_items / items_each)};
  }
};

template <class Body>
void parallel_for(std::int64_t count, const Parallelism& threads, Body&& body) {
  if (threads.serial(count)) {  // no OpenMP call at all: small loops stay cheap
    for (std::int64_t i = 0; i < count; ++i) body(i);
    return;
  }
#pragma omp parallel for schedule(static) num_threads(threads.threads)
  for (std::int64_t i = 0; i < count; ++i) body(i);
}

/// parallel_for with the indices dealt to the threads in runs of `chunk` (round robin) instead of one block each:
/// for loops whose cost varies along the index range. Which thread computes an index still changes no result.
template <class Body>
void parallel_for_interleaved(std::int64_t count, const Parallelism& threads, std::int64_t chunk, Body&& body) {
  if (threads.serial(count)) {
    for (std::int64_t i = 0; i < count; ++i) body(i);
    return;
  }
#pragma omp parallel for schedule(static, chunk) num_threads(threads.threads)
  for (std::int64_t i = 0; i < count; ++i) body(i);
}

/// Boundaries of `parts` contiguous ranges of rows [0, count) with about equal summed cost, where
/// `cost_prefix[r]` is the cost of the rows before r (size count + 1, ascending): range k is [splits[k], splits[k+1]).
inline std::vector<std::int64_t> balanced_splits(const std::vector<std::int64_t>& cost_prefix, int parts) {
  const auto count = static_cast<std::int64_t>(cost_prefix.size()) - 1;
  std::vector<std::int64_t> splits(static_cast<std::size_t>(parts) + 1, count);
  splits[0] = 0;
  for (int k = 1; k < parts; ++k) {
    const std::int64_t target = cost_prefix.back() * k / parts;
    splits[static_cast<std::size_t>(k)] =
        std::lower_bound(cost_prefix.begin(), cost_prefix.end(), target) - cost_prefix.begin();
  }
  return splits;
}

/// parallel_for over contiguous ranges chosen by balanced_splits (one per thread): for loops whose rows cost unequally
/// but whose data should stay with one thread (contiguous rows, as the other loops over the same particles split).
template <class Body>
void parallel_for_ranges(const std::vector<std::int64_t>& splits, const Parallelism& threads, Body&& body) {
  const std::int64_t count = splits.back();
  const auto parts = static_cast<int>(splits.size()) - 1;
  if (threads.serial(count) || parts <= 1) {
    for (std::int64_t i = 0; i < count; ++i) body(i);
    return;
  }
#pragma omp parallel num_threads(std::min(threads.threads, parts))
  for (int part = omp_get_thread_num(); part < parts; part += omp_get_num_threads())
    for (std::int64_t i = splits[static_cast<std::size_t>(part)]; i < splits[static_cast<std::size_t>(part) + 1]; ++i)
      body(i);
}

/// Items that are each a whole job for one thread (`body(i)` runs on a single thread, with whatever it computes
/// inside serial), dealt as threads come free: for a few unequal, independent jobs, e.g. building several hashes.
/// Give them in descending cost so the largest start first.
template <class Body>
void parallel_jobs(std::int64_t count, const Parallelism& threads, Body&& body) {
  if (threads.threads <= 1 || count <= 1) {
    for (std::int64_t i = 0; i < count; ++i) body(i);
    return;
  }
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads.threads)
  for (std::int64_t i = 0; i < count; ++i) body(i);
}

/// Smallest index for which `failed(i)` is true, or -1. Integer min is exact, so the answer is schedule-free.
template <class Predicate>
std::int64_t parallel_first_failure(std::int64_t count, const Parallelism& threads, Predicate&& failed) {
  std::int64_t first = count;
  if (threads.serial(count)) {
    for (std::int64_t i = 0; i < count; ++i)
      if (failed(i)) return i;
    return -1;
  }
#pragma omp parallel for schedule(static) num_threads(threads.threads) reduction(min : first)
  for (std::int64_t i = 0; i < count; ++i)
    if (failed(i) && i < first) first = i;
  return first == count ? -1 : first;
}
}  // namespace eti::sim::detail
