#pragma once
// Template body of build_neighbour_rows (included by spatial_hash.hpp).
#include <algorithm>

#include "parallel.hpp"

namespace eti::sim::detail {
/// Fills the rows [begin, end) into `buffer` (offsets local to the buffer) and returns the entries used.
template <class Query>
std::int32_t fill_neighbour_rows(const std::vector<std::int32_t>& rows, std::int64_t begin, std::int64_t end,
                                 std::size_t max_kept, NeighbourLists& lists, std::vector<std::int32_t>& buffer,
                                 std::int64_t& capped, Query& query) {
  std::size_t used = 0;  // entries of `buffer` in use (it keeps room for one more full row)
  for (std::int64_t r = begin; r < end; ++r) {
    lists.offsets[static_cast<std::size_t>(r)] = static_cast<std::int32_t>(used);
    if (buffer.size() < used + max_kept + 1) buffer.resize(std::max(2 * buffer.size(), used + max_kept + 1));
    RowFill row{buffer.data() + used, max_kept};
    query(rows[static_cast<std::size_t>(r)], row);
    used += row.kept;
    if (row.capped) ++capped;
  }
  return static_cast<std::int32_t>(used);
}

/// Rows are filled chunk by chunk into the chunk's own buffer, then the buffers are concatenated in row order: the
/// lists are the same however many threads filled them.
template <class Query>
void build_neighbour_rows(const std::vector<std::int32_t>& rows, const Parallelism& threads, std::size_t max_kept,
                          NeighbourLists& lists, Query&& query) {
  const auto row_count = static_cast<std::int64_t>(rows.size());
  const std::int64_t chunks =
      threads.serial(row_count) ? 1 : std::max<std::int64_t>(1, chunk_count(row_count, threads.threads));
  lists.offsets.resize(rows.size() + 1);
  if (lists.chunk_buffers.size() < static_cast<std::size_t>(chunks)) lists.chunk_buffers.resize(chunks);
  lists.chunk_totals.assign(static_cast<std::size_t>(chunks) + 1, 0);
  lists.chunk_capped.assign(static_cast<std::size_t>(chunks), 0);
  const auto range = [&](std::int64_t c) { return std::pair{row_count * c / chunks, row_count * (c + 1) / chunks}; };
  auto fill = [&](std::int64_t c) {
    const auto [begin, end] = range(c);
    const auto k = static_cast<std::size_t>(c);
    lists.chunk_totals[k + 1] =
        fill_neighbour_rows(rows, begin, end, max_kept, lists, lists.chunk_buffers[k], lists.chunk_capped[k], query);
  };
  run_chunks(chunks, threads, fill);
  for (std::int64_t c = 0; c < chunks; ++c) lists.chunk_totals[c + 1] += lists.chunk_totals[c];
  lists.indices.resize(static_cast<std::size_t>(lists.chunk_totals[chunks]));
  lists.offsets[rows.size()] = lists.chunk_totals[chunks];
  auto place = [&](std::int64_t c) {
    const auto [begin, end] = range(c);
    const auto k = static_cast<std::size_t>(c);
    const std::int32_t base = lists.chunk_totals[k];
    for (std::int64_t r = begin; r < end; ++r) lists.offsets[static_cast<std::size_t>(r)] += base;
    const std::vector<std::int32_t>& buffer = lists.chunk_buffers[k];
    std::copy(buffer.begin(), buffer.begin() + (lists.chunk_totals[k + 1] - base), lists.indices.begin() + base);
  };
  run_chunks(chunks, threads, place);
  lists.capped_rows = 0;
  for (const std::int64_t count : lists.chunk_capped) lists.capped_rows += count;
}

}  // namespace eti::sim::detail
