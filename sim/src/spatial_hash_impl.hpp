#pragma once
// Template body of build_neighbour_lists (included by spatial_hash.hpp).
#include <omp.h>

#include <algorithm>

#include "parallel.hpp"

namespace eti::sim::detail {
template <class Query>
void build_neighbour_rows(const std::vector<std::int32_t>& rows, const Parallelism& threads, std::size_t max_kept,
                          NeighbourLists& lists, Query&& query) {
  const auto row_count = static_cast<std::int64_t>(rows.size());
  const int team = threads.serial(row_count) ? 1 : threads.threads;
  lists.offsets.resize(rows.size() + 1);
  if (lists.thread_buffers.size() < static_cast<std::size_t>(team)) lists.thread_buffers.resize(team);
  lists.thread_totals.assign(static_cast<std::size_t>(team) + 1, 0);
  lists.thread_capped.assign(static_cast<std::size_t>(team), 0);
#pragma omp parallel num_threads(team) if (team > 1)
  {
    const int thread = omp_get_thread_num();
    const int thread_count = omp_get_num_threads();
    const std::int64_t begin = row_count * thread / thread_count;
    const std::int64_t end = row_count * (thread + 1) / thread_count;
    std::vector<std::int32_t>& buffer = lists.thread_buffers[static_cast<std::size_t>(thread)];
    std::size_t used = 0;  // entries of `buffer` in use (it keeps room for one more full row)
    std::int64_t capped = 0;
    for (std::int64_t r = begin; r < end; ++r) {
      lists.offsets[static_cast<std::size_t>(r)] = static_cast<std::int32_t>(used);  // local for now
      if (buffer.size() < used + max_kept + 1) buffer.resize(std::max(2 * buffer.size(), used + max_kept + 1));
      RowFill row{buffer.data() + used, max_kept};
      query(rows[static_cast<std::size_t>(r)], row);
      used += row.kept;
      if (row.capped) ++capped;
    }
    lists.thread_capped[static_cast<std::size_t>(thread)] = capped;
    lists.thread_totals[static_cast<std::size_t>(thread) + 1] = static_cast<std::int32_t>(used);
#pragma omp barrier
#pragma omp single
    {
      for (int t = 0; t < thread_count; ++t) lists.thread_totals[t + 1] += lists.thread_totals[t];
      lists.indices.resize(static_cast<std::size_t>(lists.thread_totals[thread_count]));
      lists.offsets[rows.size()] = lists.thread_totals[thread_count];
    }
    const std::int32_t base = lists.thread_totals[static_cast<std::size_t>(thread)];
    for (std::int64_t r = begin; r < end; ++r) lists.offsets[static_cast<std::size_t>(r)] += base;
    std::copy(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(used), lists.indices.begin() + base);
  }
  lists.capped_rows = 0;
  for (const std::int64_t count : lists.thread_capped) lists.capped_rows += count;
}

}  // namespace eti::sim::detail
