#include "eti/common/worker_team.hpp"

#include <fcntl.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace eti {
namespace {
using Clock = std::chrono::steady_clock;
constexpr int kMaxParticipants = 64;
// Spinning before a sleep: long enough to bridge the gaps between a substep's loops (tens of microseconds), short
// enough that a worker with nothing to do gives its core back at once on a busy machine.
constexpr auto kPauseSpin = std::chrono::microseconds(50);
constexpr auto kYieldSpin = std::chrono::microseconds(1000);
// Sharing is judged over windows of runs; a window whose wall time is above this fraction of the estimated
// one-thread time (a speed-up under 1.1) sends the team solo for a while, doubling up to the cap while it keeps
// failing. The first run of a window is not judged: workers that slept through the solo time join it late.
constexpr int kWindowRuns = 32;
constexpr double kPayingWallFraction = 1.0 / 1.1;
constexpr auto kFirstSolo = std::chrono::milliseconds(4);
constexpr auto kMaxSolo = std::chrono::milliseconds(512);
// How often the caller looks at the machine's load: with fewer free cores than threads, a spinning or late worker
// only takes CPU time from the caller, so loops run on the caller alone.
constexpr auto kLoadCheckPeriod = std::chrono::milliseconds(10);

void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

/// Spins (pause, then yield) until `done()` or the spin budget is spent; true when done.
template <class Done>
bool spin_until(Done&& done) {
  const auto started = Clock::now();
  for (int round = 0;; ++round) {
    if (done()) return true;
    if ((round & 63) != 63) {
      cpu_relax();
      continue;
    }
    const auto spent = Clock::now() - started;
    if (spent > kYieldSpin) return false;
    if (spent > kPauseSpin) std::this_thread::yield();
  }
}

/// Runnable tasks on the machine now (the kernel's count in /proc/loadavg, "a b c RUNNABLE/TOTAL pid"); 1 when it
/// cannot be read.
int runnable_tasks() {
  const int fd = ::open("/proc/loadavg", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 1;
  char text[128] = {};
  const ssize_t size = ::read(fd, text, sizeof(text) - 1);
  ::close(fd);
  if (size <= 0) return 1;
  int field = 0;
  const char* c = text;
  for (; *c != '\0' && field < 3; ++c)
    if (*c == ' ') ++field;
  int running = 0;
  for (; *c >= '0' && *c <= '9'; ++c) running = 10 * running + (*c - '0');
  return *c == '/' ? std::max(running, 1) : 1;
}

int allowed_cores() {
  static const int count = [] {
    cpu_set_t mask;
    CPU_ZERO(&mask);
    if (sched_getaffinity(0, sizeof(mask), &mask) == 0) return CPU_COUNT(&mask);
    return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  }();
  return count;
}

struct alignas(64) Slot {
  std::atomic<std::int64_t> next{0};
  std::int64_t end = 0;
};
}  // namespace

struct WorkerTeam::Impl {
  // The published run: written by the caller before `open_epoch` is set, read by workers after they see it.
  const ChunkBody* body = nullptr;
  std::int64_t chunks = 0;
  int participants = 0;
  std::array<Slot, kMaxParticipants> slots;
  alignas(64) std::atomic<std::int64_t> done{0};
  alignas(64) std::atomic<std::int64_t> by_workers{0};
  alignas(64) std::atomic<std::uint32_t> epoch{0};
  std::atomic<std::uint32_t> open_epoch{0};  // the epoch workers may join; 0 once the caller closes the run
  std::atomic<int> active{0};                // workers inside a run
  std::atomic<int> sleepers{0};
  std::atomic<bool> stopping{false};
  std::atomic<bool> busy{false};  // a caller owns the team
  std::mutex failure_mutex;
  std::exception_ptr failure;  // the first exception a chunk of the current run threw

  std::mutex workers_mutex;
  std::vector<std::thread> workers;
  std::atomic<int> worker_count{0};

  // Whether sharing pays (owned by the caller that holds `busy`).
  int window_runs = -1;  // -1: the next run warms the workers up and is not judged
  double window_wall_s = 0.0;
  double window_serial_s = 0.0;
  Clock::time_point solo_until{};
  Clock::duration next_solo = kFirstSolo;
  Clock::time_point next_load_check{};
  bool contended = false;
  bool busy_before = false;
  WorkerTeamCounters totals;

  void ensure_workers(int count);
  void worker_loop(int slot);
  std::uint32_t await_epoch(std::uint32_t seen);
  std::int64_t work(int slot);
  std::int64_t claim_and_run(int slot);
  void publish(std::int64_t chunk_count, int participant_count, const ChunkBody* run_body);
  void close_run();
  void judge(double wall_s, double caller_s, std::int64_t caller_chunks, WorkerTeamPolicy policy);
  bool solo(int participant_count, WorkerTeamPolicy policy);
};

void WorkerTeam::Impl::ensure_workers(int count) {
  count = std::min(count, kMaxParticipants - 1);
  if (worker_count.load() >= count) return;
  const std::lock_guard lock(workers_mutex);
  while (static_cast<int>(workers.size()) < count) {
    const int slot = static_cast<int>(workers.size()) + 1;
    workers.emplace_back([this, slot] { worker_loop(slot); });
  }
  worker_count.store(static_cast<int>(workers.size()));
}

std::uint32_t WorkerTeam::Impl::await_epoch(std::uint32_t seen) {
  const auto changed = [&] { return epoch.load(std::memory_order_acquire) != seen || stopping.load(); };
  if (spin_until(changed)) return epoch.load(std::memory_order_acquire);
  sleepers.fetch_add(1);
  while (!changed()) epoch.wait(seen);
  sleepers.fetch_sub(1);
  return epoch.load(std::memory_order_acquire);
}

void WorkerTeam::Impl::worker_loop(int slot) {
  std::uint32_t seen = epoch.load();
  while (!stopping.load()) {
    seen = await_epoch(seen);
    if (stopping.load()) return;
    active.fetch_add(1);
    // Join only the run that is still open (a late worker must not touch a finished run's body).
    if (open_epoch.load() == seen && slot < participants) by_workers.fetch_add(work(slot));
    active.fetch_sub(1);
  }
}

std::int64_t WorkerTeam::Impl::claim_and_run(int slot) {
  Slot& s = slots[static_cast<std::size_t>(slot)];
  std::int64_t ran = 0;
  for (std::int64_t chunk = s.next.fetch_add(1); chunk < s.end; chunk = s.next.fetch_add(1)) {
    try {
      (*body)(chunk);
    } catch (...) {  // kept for the caller; the chunk still counts as done so the run ends
      const std::lock_guard lock(failure_mutex);
      if (!failure) failure = std::current_exception();
    }
    done.fetch_add(1, std::memory_order_release);
    ++ran;
  }
  return ran;
}

/// The participant's own chunks first (so each thread keeps to the same part of the data), then the others'.
std::int64_t WorkerTeam::Impl::work(int slot) {
  std::int64_t ran = claim_and_run(slot);
  for (int k = 1; k < participants; ++k) ran += claim_and_run((slot + k) % participants);
  return ran;
}

void WorkerTeam::Impl::publish(std::int64_t chunk_count, int participant_count, const ChunkBody* run_body) {
  body = run_body;
  chunks = chunk_count;
  participants = participant_count;
  for (int p = 0; p < participant_count; ++p) {
    Slot& s = slots[static_cast<std::size_t>(p)];
    s.next.store(chunk_count * p / participant_count, std::memory_order_relaxed);
    s.end = chunk_count * (p + 1) / participant_count;
  }
  done.store(0, std::memory_order_relaxed);
  by_workers.store(0, std::memory_order_relaxed);
  std::uint32_t next_epoch = epoch.load() + 1;
  if (next_epoch == 0) next_epoch = 1;  // 0 means "closed"
  open_epoch.store(next_epoch);
  epoch.store(next_epoch);
  if (sleepers.load() > 0) epoch.notify_all();
}

/// After every chunk is done: no worker may enter the run any more, and the ones inside leave.
void WorkerTeam::Impl::close_run() {
  open_epoch.store(0);
  while (active.load() != 0) cpu_relax();
}

void WorkerTeam::Impl::judge(double wall_s, double caller_s, std::int64_t caller_chunks, WorkerTeamPolicy policy) {
  if (!policy.judge_timing || window_runs++ < 0) return;
  window_wall_s += wall_s;
  // The caller's rate applied to every chunk estimates the one-thread time of the run.
  window_serial_s +=
      caller_chunks > 0 ? caller_s * static_cast<double>(chunks) / static_cast<double>(caller_chunks) : wall_s;
  if (window_runs < kWindowRuns) return;
  if (window_wall_s > kPayingWallFraction * window_serial_s) {
    solo_until = Clock::now() + next_solo;
    next_solo = std::min<Clock::duration>(kMaxSolo, 2 * next_solo);
    window_runs = -1;
  } else {
    next_solo = kFirstSolo;
    window_runs = 0;
  }
  window_wall_s = window_serial_s = 0.0;
}

/// Whether this run stays on the caller: the machine has fewer free cores than participants, or sharing was judged
/// not to pay a moment ago.
bool WorkerTeam::Impl::solo(int participant_count, WorkerTeamPolicy policy) {
  const auto now = Clock::now();
  if (policy.watch_load && now >= next_load_check) {
    next_load_check = now + kLoadCheckPeriod;
    // Our own runnable threads: the caller and the workers not asleep.
    const int ours = 1 + std::max(0, worker_count.load() - sleepers.load());
    const bool busy_now = allowed_cores() - std::max(0, runnable_tasks() - ours) < participant_count;
    contended = busy_now && busy_before;  // two samples in a row: a task that ran for a moment is no load
    busy_before = busy_now;
  }
  return (policy.watch_load && contended) || (policy.judge_timing && solo_until > now);
}

WorkerTeam::WorkerTeam() : impl_(std::make_unique<Impl>()) {}

WorkerTeam::~WorkerTeam() {
  impl_->stopping.store(true);
  impl_->epoch.fetch_add(1);
  impl_->epoch.notify_all();
  for (std::thread& worker : impl_->workers) worker.join();
}

void WorkerTeam::run(std::int64_t chunks, int threads, ChunkBody body, WorkerTeamPolicy policy) {
  Impl& team = *impl_;
  const auto run_alone = [&] {
    for (std::int64_t c = 0; c < chunks; ++c) body(c);
  };
  if (threads <= 1 || chunks <= 1 || team.busy.exchange(true)) return run_alone();
  struct Release {
    std::atomic<bool>& busy;
    ~Release() { busy.store(false); }
  } release{team.busy};
  const int participants = static_cast<int>(std::min<std::int64_t>({threads, kMaxParticipants, chunks}));
  if (team.solo(participants, policy)) {
    ++team.totals.solo_runs;
    return run_alone();
  }
  team.ensure_workers(participants - 1);
  const auto started = Clock::now();
  team.publish(chunks, participants, &body);
  const std::int64_t caller_chunks = team.work(0);
  const auto caller_done = Clock::now();
  const auto all_done = [&] { return team.done.load(std::memory_order_acquire) == chunks; };
  while (!spin_until(all_done)) std::this_thread::yield();
  const auto finished = Clock::now();
  team.close_run();
  team.totals.caller_wait_s += std::chrono::duration<double>(finished - caller_done).count();
  team.judge(std::chrono::duration<double>(finished - started).count(),
             std::chrono::duration<double>(caller_done - started).count(), caller_chunks, policy);
  ++team.totals.shared_runs;
  team.totals.chunks_total += static_cast<std::uint64_t>(chunks);
  team.totals.chunks_by_workers += static_cast<std::uint64_t>(team.by_workers.load());
  if (team.failure) std::rethrow_exception(std::exchange(team.failure, nullptr));
}

WorkerTeamCounters WorkerTeam::counters() const { return impl_->totals; }

WorkerTeam& WorkerTeam::shared() {
  static WorkerTeam team;
  return team;
}

int free_cores() {
  const int others = std::max(0, runnable_tasks() - 1);  // the count includes the calling thread
  return std::clamp(allowed_cores() - others, 1, allowed_cores());
}
}  // namespace eti
