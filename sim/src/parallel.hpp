#pragma once
// Deterministic parallel loops: every index is computed by exactly the same code whatever thread runs it, and no
// two indices write the same memory, so results do not depend on the thread count or on which thread ran what.
// They run on the process's WorkerTeam (eti/common/worker_team.hpp): chunks are claimed, so a descheduled thread
// costs the loop little, and loops stay on the caller when sharing does not pay.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <vector>

#include "eti/common/worker_team.hpp"

namespace eti::sim::detail {
/// How loops may split: `threads` workers, and loops shorter than `min_items` run on the calling thread (waking the
/// team costs more than it saves). Neither changes any result.
struct Parallelism {
  int threads = 1;
  std::int64_t min_items = 1024;
  eti::WorkerTeamPolicy policy;  // when the team keeps a loop on the caller
  bool serial(std::int64_t count) const { return threads <= 1 || count < min_items; }
  /// For loops whose items each cost about `items_each` of the cheap ones (a cluster fit: dozens of members and a
  /// rotation), so they go parallel at proportionally shorter lengths.
  Parallelism heavier(std::int64_t items_each) const {
    return {threads, std::max<std::int64_t>(1, min_items / items_each), policy};
  }
};

/// Chunks a loop of `count` items is cut into: a few per thread, so that one late thread delays the loop by a
/// fraction of its share only.
inline std::int64_t chunk_count(std::int64_t count, int threads) {
  return std::min<std::int64_t>(count, 4 * static_cast<std::int64_t>(threads));
}

/// Runs `chunk_body(c)` for every chunk c in [0, chunks) on the process's team.
template <class Body>
void run_chunks(std::int64_t chunks, const Parallelism& threads, Body& chunk_body) {
  eti::WorkerTeam::shared().run(chunks, threads.threads, eti::ChunkBody(chunk_body), threads.policy);
}

/// Runs `range_body(begin, end)` over `chunks` contiguous ranges of [0, count) on the team.
template <class RangeBody>
void run_ranges(std::int64_t count, std::int64_t chunks, const Parallelism& threads, RangeBody&& range_body) {
  auto chunk_body = [&](std::int64_t c) { range_body(count * c / chunks, count * (c + 1) / chunks); };
  run_chunks(chunks, threads, chunk_body);
}

template <class Body>
void parallel_for(std::int64_t count, const Parallelism& threads, Body&& body) {
  if (threads.serial(count)) {  // no team at all: small loops stay cheap
    for (std::int64_t i = 0; i < count; ++i) body(i);
    return;
  }
  run_ranges(count, chunk_count(count, threads.threads), threads, [&](std::int64_t begin, std::int64_t end) {
    for (std::int64_t i = begin; i < end; ++i) body(i);
  });
}

/// parallel_for in runs of `chunk` indices claimed one run at a time: for loops whose cost varies along the index
/// range. Which thread computes an index still changes no result.
template <class Body>
void parallel_for_interleaved(std::int64_t count, const Parallelism& threads, std::int64_t chunk, Body&& body) {
  if (threads.serial(count)) {
    for (std::int64_t i = 0; i < count; ++i) body(i);
    return;
  }
  auto chunk_body = [&](std::int64_t c) {
    for (std::int64_t i = c * chunk; i < std::min(count, (c + 1) * chunk); ++i) body(i);
  };
  run_chunks((count + chunk - 1) / chunk, threads, chunk_body);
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

/// Ranges for parallel_for_ranges: balanced_splits into a few parts per thread.
inline std::vector<std::int64_t> balanced_chunks(const std::vector<std::int64_t>& cost_prefix, int threads) {
  const auto rows = static_cast<std::int64_t>(cost_prefix.size()) - 1;
  return balanced_splits(cost_prefix, static_cast<int>(std::max<std::int64_t>(1, chunk_count(rows, threads))));
}

/// parallel_for over contiguous ranges chosen by balanced_chunks: for loops whose rows cost unequally.
template <class Body>
void parallel_for_ranges(const std::vector<std::int64_t>& splits, const Parallelism& threads, Body&& body) {
  const std::int64_t count = splits.back();
  const auto parts = static_cast<std::int64_t>(splits.size()) - 1;
  if (threads.serial(count) || parts <= 1) {
    for (std::int64_t i = 0; i < count; ++i) body(i);
    return;
  }
  auto chunk_body = [&](std::int64_t part) {
    const auto k = static_cast<std::size_t>(part);
    for (std::int64_t i = splits[k]; i < splits[k + 1]; ++i) body(i);
  };
  run_chunks(parts, threads, chunk_body);
}

/// Items that are each a whole job for one thread (`body(i)` runs on a single thread, with whatever it computes
/// inside serial), claimed as threads come free: for a few unequal, independent jobs, e.g. building several hashes.
/// Give them in descending cost so the largest start first.
template <class Body>
void parallel_jobs(std::int64_t count, const Parallelism& threads, Body&& body) {
  if (threads.threads <= 1 || count <= 1) {
    for (std::int64_t i = 0; i < count; ++i) body(i);
    return;
  }
  run_chunks(count, threads, body);
}

/// Smallest index for which `failed(i)` is true, or -1. Each chunk stops at its own first failure and the minimum
/// over chunks is exact, so the answer does not depend on the schedule.
template <class Predicate>
std::int64_t parallel_first_failure(std::int64_t count, const Parallelism& threads, Predicate&& failed) {
  if (threads.serial(count)) {
    for (std::int64_t i = 0; i < count; ++i)
      if (failed(i)) return i;
    return -1;
  }
  std::atomic<std::int64_t> first{count};
  run_ranges(count, chunk_count(count, threads.threads), threads, [&](std::int64_t begin, std::int64_t end) {
    if (begin >= first.load(std::memory_order_relaxed)) return;  // an earlier chunk already failed
    for (std::int64_t i = begin; i < end; ++i) {
      if (!failed(i)) continue;
      std::int64_t seen = first.load();
      while (i < seen && !first.compare_exchange_weak(seen, i)) {
      }
      return;
    }
  });
  return first.load() == count ? -1 : first.load();
}
}  // namespace eti::sim::detail
