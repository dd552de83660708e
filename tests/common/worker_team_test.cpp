// The worker team: every chunk runs exactly once whatever the participation, nested and concurrent runs are safe,
// and a loop that does not pay for sharing is kept on the caller.
#include "eti/common/worker_team.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <thread>
#include <vector>

namespace {
std::uint64_t busy_work(std::int64_t seed, int rounds) {
  std::uint64_t x = static_cast<std::uint64_t>(seed) * 0x9E3779B97F4A7C15ull + 1;
  for (int r = 0; r < rounds; ++r) x ^= x << 13, x ^= x >> 7, x ^= x << 17;
  return x;
}

TEST(WorkerTeam, EveryChunkRunsExactlyOnceAtEveryThreadCount) {
  eti::WorkerTeam team;
  for (int threads : {1, 2, 3, 8}) {
    for (std::int64_t chunks : {1, 2, 7, 64, 1000}) {
      std::vector<std::atomic<int>> runs(static_cast<std::size_t>(chunks));
      auto body = [&](std::int64_t c) { runs[static_cast<std::size_t>(c)].fetch_add(1); };
      for (int repeat = 0; repeat < 50; ++repeat)
        team.run(chunks, threads, eti::ChunkBody(body), eti::WorkerTeamPolicy::always_share());
      for (std::int64_t c = 0; c < chunks; ++c)
        ASSERT_EQ(runs[static_cast<std::size_t>(c)].load(), 50)
            << "chunk " << c << " of " << chunks << ", " << threads << " threads";
    }
  }
}

TEST(WorkerTeam, ResultsWrittenPerChunkAreThoseOfASerialLoop) {
  eti::WorkerTeam team;
  constexpr std::int64_t kChunks = 256;
  std::vector<std::uint64_t> serial(kChunks), shared(kChunks);
  for (std::int64_t c = 0; c < kChunks; ++c) serial[static_cast<std::size_t>(c)] = busy_work(c, 2000);
  auto body = [&](std::int64_t c) { shared[static_cast<std::size_t>(c)] = busy_work(c, 2000); };
  team.run(kChunks, 2, eti::ChunkBody(body), eti::WorkerTeamPolicy::always_share());
  EXPECT_EQ(shared, serial);
}

TEST(WorkerTeam, ANestedRunRunsOnItsCaller) {
  eti::WorkerTeam team;
  std::atomic<int> inner_runs{0};
  auto outer = [&](std::int64_t) {
    auto inner = [&](std::int64_t) { inner_runs.fetch_add(1); };
    team.run(10, 2, eti::ChunkBody(inner));
  };
  team.run(8, 2, eti::ChunkBody(outer), eti::WorkerTeamPolicy::always_share());
  EXPECT_EQ(inner_runs.load(), 80);
}

TEST(WorkerTeam, TwoCallersAtOnceEachGetEveryChunk) {
  eti::WorkerTeam team;
  std::atomic<std::int64_t> sum_a{0}, sum_b{0};
  auto caller = [&](std::atomic<std::int64_t>& sum) {
    auto body = [&](std::int64_t c) { sum.fetch_add(c); };
    for (int repeat = 0; repeat < 2000; ++repeat)
      team.run(100, 2, eti::ChunkBody(body), eti::WorkerTeamPolicy::always_share());
  };
  std::thread a([&] { caller(sum_a); });
  std::thread b([&] { caller(sum_b); });
  a.join();
  b.join();
  EXPECT_EQ(sum_a.load(), 2000 * 4950);
  EXPECT_EQ(sum_b.load(), 2000 * 4950);
}

TEST(WorkerTeam, WorkersTakeChunksOfALongLoop) {
  eti::WorkerTeam team;
  std::vector<std::uint64_t> out(64);
  auto body = [&](std::int64_t c) { out[static_cast<std::size_t>(c)] = busy_work(c, 200'000); };
  for (int repeat = 0; repeat < 20; ++repeat)
    team.run(64, 2, eti::ChunkBody(body), eti::WorkerTeamPolicy::always_share());
  const eti::WorkerTeamCounters counters = team.counters();
  EXPECT_EQ(counters.shared_runs, 20u);
  // The worker may lose its core to another program, but over 20 runs of ~1 ms of work per chunk it takes some.
  EXPECT_GT(counters.chunks_by_workers, 0u);
  EXPECT_LE(counters.chunks_by_workers, counters.chunks_total);
}

TEST(WorkerTeam, ALoopTooShortToShareGoesSolo) {
  eti::WorkerTeam team;
  std::atomic<std::int64_t> total{0};
  auto body = [&](std::int64_t) { total.fetch_add(1, std::memory_order_relaxed); };
  std::int64_t runs = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
  for (; std::chrono::steady_clock::now() < until; ++runs)
    team.run(2, 2, eti::ChunkBody(body), {.watch_load = false, .judge_timing = true});
  const eti::WorkerTeamCounters counters = team.counters();
  EXPECT_EQ(total.load(), 2 * runs);
  EXPECT_EQ(counters.shared_runs + counters.solo_runs, static_cast<std::uint64_t>(runs));
  // Two increments per run cannot pay for sharing: after the first judged windows the team runs them alone.
  EXPECT_GT(counters.solo_runs, 4 * counters.shared_runs);
}

TEST(WorkerTeam, ABusyMachineKeepsLoopsOnTheCaller) {
  // Two busy threads per core of this process: whatever else runs, fewer cores are free than the run's threads.
  std::atomic<bool> stop{false};
  std::vector<std::thread> busy;
  const int spinners = 2 * static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int k = 0; k < spinners; ++k)
    busy.emplace_back([&] {
      while (!stop.load(std::memory_order_relaxed)) {
      }
    });
  eti::WorkerTeam team;
  std::vector<std::uint64_t> out(16);
  auto body = [&](std::int64_t c) { out[static_cast<std::size_t>(c)] = busy_work(c, 20'000); };
  const eti::WorkerTeamPolicy policy{.watch_load = true, .judge_timing = false};
  // The load is read every 10 ms and counts after two readings in a row: 40 ms of loops to notice it.
  const auto noticed = std::chrono::steady_clock::now() + std::chrono::milliseconds(40);
  while (std::chrono::steady_clock::now() < noticed) team.run(16, 2, eti::ChunkBody(body), policy);
  const eti::WorkerTeamCounters before = team.counters();
  for (int repeat = 0; repeat < 50; ++repeat) team.run(16, 2, eti::ChunkBody(body), policy);
  stop.store(true);
  for (std::thread& t : busy) t.join();
  EXPECT_EQ(team.counters().shared_runs - before.shared_runs, 0u);
  EXPECT_EQ(team.counters().solo_runs - before.solo_runs, 50u);
}

TEST(WorkerTeam, AChunkThatThrowsReachesTheCallerAfterTheRunEnds) {
  eti::WorkerTeam team;
  std::atomic<int> ran{0};
  auto body = [&](std::int64_t c) {
    ran.fetch_add(1);
    if (c == 5) throw std::runtime_error("chunk 5");
  };
  EXPECT_THROW(team.run(64, 2, eti::ChunkBody(body), eti::WorkerTeamPolicy::always_share()), std::runtime_error);
  EXPECT_EQ(ran.load(), 64);
  // The team is usable afterwards.
  std::atomic<int> again{0};
  auto count = [&](std::int64_t) { again.fetch_add(1); };
  team.run(64, 2, eti::ChunkBody(count), eti::WorkerTeamPolicy::always_share());
  EXPECT_EQ(again.load(), 64);
}

TEST(WorkerTeam, FreeCoresIsBetweenOneAndTheAllowedCores) {
  const int free = eti::free_cores();
  EXPECT_GE(free, 1);
  EXPECT_LE(free, static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
}
}  // namespace
