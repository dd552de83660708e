// No command loses a recording: a rerun after a kill refuses (the interrupted .partial stays whole), --force keeps
// it aside, a second recorder of the same name fails at once, and kills at random points of a recording (its
// close included) always leave a finished log or a .partial that `eti log recover` closes.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <random>
#include <thread>

#include "eti/schema/trial_log.hpp"
#include "recording_kills.hpp"
#include "run_command.hpp"
#include "trial_log_fixture.hpp"

namespace eti {
namespace {
namespace fs = std::filesystem;
using test::run_command;
using test::shell_quote;

std::string eti_command(const std::string& arguments) { return shell_quote(ETI_EXECUTABLE) + " " + arguments; }

std::string record_arguments(const fs::path& output, double duration_s) {
  return fmt::format("record --scene capsule-pusher --input synthetic:push --duration {} -o {}", duration_s,
                     shell_quote(output.string()));
}

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(RecordingSafety, ARerunAfterAKillRefusesAndKeepsThePartialWhole) {
  test::TempDir dir;
  const fs::path log = dir / "trial.h5";
  const fs::path partial = log.string() + ".partial";
  const test::KilledRecording killed = test::kill_recording(ETI_EXECUTABLE, record_arguments(log, 60), partial, 0.3);
  ASSERT_TRUE(killed.killed) << "the recording ended before the kill";
  ASSERT_TRUE(fs::exists(partial));
  const std::string before = file_bytes(partial);
  const auto rerun = run_command(eti_command(record_arguments(log, 1)));
  EXPECT_EQ(rerun.exit_status, 1);
  EXPECT_NE(rerun.stderr_text.find("an interrupted recording of " + log.string() + " is kept there"), std::string::npos)
      << rerun.stderr_text;
  EXPECT_NE(rerun.stderr_text.find("eti log recover"), std::string::npos);
  EXPECT_NE(rerun.stderr_text.find("--force"), std::string::npos);
  EXPECT_EQ(file_bytes(partial), before) << "the refused rerun touched the interrupted recording";
  EXPECT_FALSE(fs::exists(log));

  const auto forced = run_command(eti_command(record_arguments(log, 1) + " --force"));
  EXPECT_EQ(forced.exit_status, 0) << forced.stderr_text;
  EXPECT_EQ(file_bytes(partial.string() + ".1"), before) << "--force keeps the old recording aside, whole";
  EXPECT_TRUE(schema::validate_trial_log(log).ok());
  EXPECT_FALSE(fs::exists(partial));
}

TEST(RecordingSafety, ASecondRecorderOfTheSameNameFailsAtOnce) {
  test::TempDir dir;
  const fs::path log = dir / "trial.h5";
  const pid_t first = fork();
  if (first == 0) {
    execl("/bin/sh", "sh", "-c", (eti_command(record_arguments(log, 120)) + " >/dev/null 2>&1").c_str(), nullptr);
    _exit(127);
  }
  const fs::path partial = log.string() + ".partial";
  for (int i = 0; i < 500 && !fs::exists(partial); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(fs::exists(partial));
  const auto start = std::chrono::steady_clock::now();
  const auto second = run_command(eti_command(record_arguments(log, 1)));
  const double second_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  int status = 0;
  waitpid(first, &status, 0);
  EXPECT_EQ(second.exit_status, 1);
  EXPECT_NE(second.stderr_text.find("another `eti record` is recording"), std::string::npos) << second.stderr_text;
  EXPECT_LT(second_s, 10.0) << "the second recorder must fail before recording anything";
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the first recorder was disturbed";
  const auto report = schema::validate_trial_log(log);
  EXPECT_TRUE(report.ok());
  EXPECT_EQ(report.frame_count, 7200) << "the first recording is whole";
}

TEST(RecordingSafety, KillsAtRandomPointsNeverLoseTheRecording) {
  test::TempDir dir;
  const auto outcomes = test::kill_at_random_points(ETI_EXECUTABLE, dir.path(), 20, 20261224);
  EXPECT_EQ(outcomes.lost, 0) << outcomes.summary();
  EXPECT_GT(outcomes.finished + outcomes.recovered, 0) << outcomes.summary();
  EXPECT_GT(outcomes.recovered, 0) << "no kill landed inside the recording: " << outcomes.summary();
}
}  // namespace
}  // namespace eti
