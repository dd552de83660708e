#pragma once
// Deterministic parallel loops: every index is computed by exactly the same code whatever thread runs it, and no
// two indices write the same memory, so results do not depend on the thread count or the schedule.
#include <omp.h>

#include <cstdint>

namespace eti::sim::detail {
/// Below this many items a loop runs on the calling thread (waking the team costs more than it saves).
inline constexpr std::int64_t parallel_threshold = 1024;

template <class Body>
void parallel_for(std::int64_t count, int threads, Body&& body) {
  if (threads <= 1 || count < parallel_threshold) {  // no OpenMP call at all: small loops stay cheap
    for (std::int64_t i = 0; i < count; ++i) body(i);
    return;
  }
#pragma omp parallel for schedule(static) num_threads(threads)
  for (std::int64_t i = 0; i < count; ++i) body(i);
}

/// Smallest index for which `failed(i)` is true, or -1. Integer min is exact, so the answer is schedule-free.
template <class Predicate>
std::int64_t parallel_first_failure(std::int64_t count, int threads, Predicate&& failed) {
  std::int64_t first = count;
  if (threads <= 1 || count < parallel_threshold) {
    for (std::int64_t i = 0; i < count; ++i)
      if (failed(i)) return i;
    return -1;
  }
#pragma omp parallel for schedule(static) num_threads(threads) \
    reduction(min                                              \
              : first) if (threads > 1 && count >= parallel_threshold)
  for (std::int64_t i = 0; i < count; ++i)
    if (failed(i) && i < first) first = i;
  return first == count ? -1 : first;
}
}  // namespace eti::sim::detail
