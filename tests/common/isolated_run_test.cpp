// Work in a child process: its result, its error, its crash and its hang each come back as what they are, and a
// hang is cut at the limit.
#include "eti/common/isolated_run.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <thread>

#include "eti/common/error.hpp"

namespace eti {
namespace {
using namespace std::chrono_literals;
using Status = IsolatedRun::Status;

TEST(IsolatedRun, ReturnsWhatTheWorkReturns) {
  const IsolatedRun run = run_isolated([] { return std::string(100'000, 'x') + "end"; }, 10s);
  EXPECT_EQ(run.status, Status::ok);
  EXPECT_EQ(run.output.size(), 100'003U);
  EXPECT_TRUE(run.output.ends_with("end"));
}

TEST(IsolatedRun, AnErrorComesBackWithItsMessage) {
  const IsolatedRun run = run_isolated([]() -> std::string { throw Error("trial.h5: no frames"); }, 10s);
  EXPECT_EQ(run.status, Status::failed);
  EXPECT_EQ(run.output, "trial.h5: no frames");
}

TEST(IsolatedRun, ACrashIsReportedAndTheParentLives) {
  const IsolatedRun run = run_isolated(
      []() -> std::string {
        std::raise(SIGSEGV);
        return "unreachable";
      },
      10s);
  EXPECT_EQ(run.status, Status::crashed);
  EXPECT_EQ(run.signal, SIGSEGV);
  EXPECT_EQ(signal_name(run.signal), "SIGSEGV");
}

TEST(IsolatedRun, AnExitWithoutAResultIsACrash) {
  const IsolatedRun run = run_isolated([]() -> std::string { _exit(1); }, 10s);
  EXPECT_EQ(run.status, Status::crashed);
  EXPECT_EQ(run.signal, 0);
}

TEST(IsolatedRun, AHangIsKilledAtTheLimit) {
  const auto start = std::chrono::steady_clock::now();
  const IsolatedRun run = run_isolated(
      []() -> std::string {
        for (;;) std::this_thread::sleep_for(1s);
      },
      300ms);
  const auto waited = std::chrono::steady_clock::now() - start;
  EXPECT_EQ(run.status, Status::timed_out);
  EXPECT_GE(waited, 300ms);
  EXPECT_LT(waited, 5s);
}
}  // namespace
}  // namespace eti

namespace eti {
namespace {
using namespace std::chrono_literals;
using Status = IsolatedRun::Status;

// Requests: "pid" answers the child's pid, "crash" raises SIGSEGV, "hang" sleeps, "fail" throws, else an echo.
std::string serve_test_request(const std::string& request) {
  if (request == "pid") return std::to_string(::getpid());
  if (request == "crash") std::raise(SIGSEGV);
  if (request == "hang") std::this_thread::sleep_for(1h);
  if (request == "fail") throw Error("asked to fail");
  return "echo " + request;
}

TEST(IsolatedWorker, OneChildServesManyRequests) {
  IsolatedWorker worker(serve_test_request);
  const IsolatedRun first = worker.call("pid", 10s);
  ASSERT_EQ(first.status, Status::ok);
  EXPECT_NE(first.output, std::to_string(::getpid())) << "the work ran in this process";
  for (int i = 0; i < 50; ++i) EXPECT_EQ(worker.call(std::to_string(i), 10s).output, "echo " + std::to_string(i));
  EXPECT_EQ(worker.call("pid", 10s).output, first.output) << "a new child for each request";
  const IsolatedRun failed = worker.call("fail", 10s);
  EXPECT_EQ(failed.status, Status::failed);
  EXPECT_EQ(failed.output, "asked to fail");
  EXPECT_EQ(worker.call("pid", 10s).output, first.output) << "an error does not end the child";
}

TEST(IsolatedWorker, ACrashOrAHangEndsTheChildAndTheNextCallStartsAnother) {
  IsolatedWorker worker(serve_test_request);
  const std::string before = worker.call("pid", 10s).output;
  const IsolatedRun crashed = worker.call("crash", 10s);
  EXPECT_EQ(crashed.status, Status::crashed);
  EXPECT_EQ(crashed.signal, SIGSEGV);
  const std::string after_crash = worker.call("pid", 10s).output;
  EXPECT_NE(after_crash, before);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(worker.call("hang", 300ms).status, Status::timed_out);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);
  EXPECT_EQ(worker.call("x", 10s).output, "echo x");
}

TEST(IsolatedWorker, AForkedProcessStartsItsOwnChild) {
  IsolatedWorker worker(serve_test_request);
  const std::string owners_child = worker.call("pid", 10s).output;
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t forked = fork();
  if (forked == 0) {
    const IsolatedRun run = worker.call("pid", 10s);
    const bool own = run.status == Status::ok && run.output != owners_child;
    _exit(own ? 0 : 1);
  }
  int status = 0;
  waitpid(forked, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(worker.call("pid", 10s).output, owners_child) << "the owner's child survived the fork";
}
}  // namespace
}  // namespace eti
