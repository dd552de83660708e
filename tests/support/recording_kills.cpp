#include "recording_kills.hpp"

#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <random>
#include <thread>

#include "eti/schema/trial_log.hpp"
#include "run_command.hpp"

namespace eti::test {
namespace fs = std::filesystem;
namespace {
constexpr double kTrialSeconds = 5.0;
constexpr long long kTrialFrames = 300;

std::string record_arguments(const fs::path& output) {
  return fmt::format("record --scene capsule-pusher --input synthetic:push --duration {} -o {}", kTrialSeconds,
                     shell_quote(output.string()));
}

pid_t start_command(const std::string& executable, const std::string& arguments) {
  const pid_t child = fork();
  if (child == 0) {
    const std::string command = "exec " + shell_quote(executable) + " " + arguments + " >/dev/null 2>&1";
    execl("/bin/sh", "sh", "-c", command.c_str(), nullptr);
    _exit(127);
  }
  return child;
}

// Polls until `path` exists (true) or the child ends (false, its status in `status`).
bool wait_for_file(pid_t child, const fs::path& path, int& status) {
  while (!fs::exists(path)) {
    if (waitpid(child, &status, WNOHANG) == child) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  return true;
}

// Seconds a whole recording takes from the moment its .partial appears to its end.
double recording_seconds(const std::string& executable, const fs::path& log) {
  const pid_t child = start_command(executable, record_arguments(log));
  int status = 0;
  if (!wait_for_file(child, log.string() + ".partial", status)) return 0.0;
  const auto start = std::chrono::steady_clock::now();
  waitpid(child, &status, 0);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Sorts what one killed recording left behind.
void sort_result(const std::string& executable, const fs::path& log, KillOutcomes& outcomes) {
  const fs::path partial = log.string() + ".partial";
  if (fs::exists(log)) {
    const auto report = schema::validate_trial_log(log);
    if (report.ok() && report.frame_count == kTrialFrames) {
      ++outcomes.finished;
    } else {
      ++outcomes.lost;
      outcomes.details += fmt::format("{}: a finished log that is not whole\n", log.string());
    }
    return;
  }
  if (!fs::exists(partial)) {
    ++outcomes.not_started;
    return;
  }
  const auto recovered = run_command(shell_quote(executable) + " log recover " + shell_quote(partial.string()));
  if (recovered.exit_status == 0 && schema::validate_trial_log(log).ok()) {
    ++outcomes.recovered;
    return;
  }
  // A partial killed before its first flush holds no frame: there was nothing to keep yet.
  const auto report = schema::validate_trial_log(partial);
  if (report.frame_count <= 0) {
    ++outcomes.not_started;
    return;
  }
  ++outcomes.lost;
  outcomes.details += fmt::format("{}: recover failed: {}\n", partial.string(), recovered.stderr_text);
}
}  // namespace

KilledRecording kill_recording(const std::string& executable, const std::string& arguments, const fs::path& partial,
                               double after_s) {
  const auto start = std::chrono::steady_clock::now();
  const pid_t child = start_command(executable, arguments);
  KilledRecording result;
  int status = 0;
  if (wait_for_file(child, partial, status)) {
    std::this_thread::sleep_for(std::chrono::duration<double>(after_s));
    kill(child, SIGKILL);
    waitpid(child, &status, 0);
    result.killed = WIFSIGNALED(status);
  }
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

std::string KillOutcomes::summary() const {
  return fmt::format("{} finished, {} recovered, {} killed before the first frame, {} lost\n{}", finished, recovered,
                     not_started, lost, details);
}

KillOutcomes kill_at_random_points(const std::string& executable, const fs::path& directory, int count, unsigned seed) {
  const double whole_s = recording_seconds(executable, directory / "whole.h5");
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> kill_time(0.0, 1.1 * whole_s);
  KillOutcomes outcomes;
  for (int i = 0; i < count; ++i) {
    const fs::path log = directory / fmt::format("killed-{}.h5", i);
    kill_recording(executable, record_arguments(log), log.string() + ".partial", kill_time(random));
    sort_result(executable, log, outcomes);
  }
  return outcomes;
}
}  // namespace eti::test
