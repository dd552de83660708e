#pragma once
// A team of worker threads that share loops with the calling thread, built for machines where other programs run.
// - The caller always works: it starts on its own chunks at once and never waits for a worker to wake up.
// - Chunks are claimed, not assigned: a worker that the OS has descheduled simply claims nothing, and the others
//   take its chunks. The caller waits only for chunks a worker has already started.
// - Idle workers spin briefly, then yield, then sleep on a futex: a busy machine loses no core to spinning.
// - The team measures whether sharing pays (the caller's share of the work against the run's wall time) and runs
//   loops on the caller alone for a while when it does not, probing again later.
// Which thread runs a chunk changes no result as long as chunk bodies write disjoint memory.
#include <cstdint>
#include <memory>

namespace eti {
/// A chunk body passed by reference: `body(chunk)`; valid while the run that receives it lasts.
class ChunkBody {
 public:
  template <class F>
  explicit ChunkBody(F& body)
      : object_(&body), call_([](void* object, std::int64_t chunk) { (*static_cast<F*>(object))(chunk); }) {}
  void operator()(std::int64_t chunk) const { call_(object_, chunk); }

 private:
  void* object_;
  void (*call_)(void*, std::int64_t);
};

/// What a team did, counted since it started (benchmarks and tests read it).
struct WorkerTeamCounters {
  std::uint64_t shared_runs = 0;        // runs offered to workers
  std::uint64_t solo_runs = 0;          // runs kept on the caller because sharing did not pay
  std::uint64_t chunks_by_workers = 0;  // chunks run by a thread other than the caller
  std::uint64_t chunks_total = 0;       // chunks of shared runs
  double caller_wait_s = 0.0;           // the caller's time waiting for workers' chunks to finish
};

/// When a run stays on the caller. Both are on by default; tests of thread-count invariance turn them off so that
/// every loop is shared even on a busy machine.
struct WorkerTeamPolicy {
  bool watch_load = true;    // solo while the machine has fewer free cores than the run's threads
  bool judge_timing = true;  // solo for a while after a window of runs whose sharing did not pay
  static constexpr WorkerTeamPolicy always_share() { return {false, false}; }
};

class WorkerTeam {
 public:
  WorkerTeam();
  ~WorkerTeam();
  WorkerTeam(const WorkerTeam&) = delete;
  WorkerTeam& operator=(const WorkerTeam&) = delete;

  /// Runs `body(c)` once for every c in [0, chunks) on the calling thread and up to `threads - 1` workers, and
  /// returns when every chunk has run. A second thread calling while a run is under way runs its loop alone.
  void run(std::int64_t chunks, int threads, ChunkBody body, WorkerTeamPolicy policy = {});

  WorkerTeamCounters counters() const;

  /// The process's team (workers start on first use, as many as runs ask for, at most 63).
  static WorkerTeam& shared();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Cores this process may use that no other runnable task occupies now (the CPU affinity mask less the other
/// runnable tasks in /proc/stat), at least 1: the default thread count of commands that parallelise.
int free_cores();
}  // namespace eti
