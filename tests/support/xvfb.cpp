#include "xvfb.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "run_command.hpp"

namespace eti::test {
pid_t spawn(const std::vector<std::string>& argv) {
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);  // a test that aborts leaves no server or script behind
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    const int null = open("/dev/null", O_WRONLY);
    dup2(null, 1);
    dup2(null, 2);
    execvp(args[0], args.data());
    _exit(127);
  }
  return pid;
}

Xvfb::Xvfb() {
  if (access("/usr/bin/Xvfb", X_OK) != 0 || access("/usr/bin/xdotool", X_OK) != 0) return;
  for (int attempt = 0; attempt < 8 && !ready_; ++attempt) {
    number_ = 500 + (getpid() + 53 * attempt) % 400;
    if (access(fmt::format("/tmp/.X{}-lock", number_).c_str(), F_OK) == 0) continue;
    display_ = fmt::format(":{}", number_);
    pid_ = spawn({"/usr/bin/Xvfb", display_, "-screen", "0", "1280x800x24", "-nolisten", "tcp"});
    for (int i = 0; i < 100 && alive() && !ready_; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      ready_ = access(fmt::format("/tmp/.X11-unix/X{}", number_).c_str(), F_OK) == 0 &&
               run_command(fmt::format("DISPLAY={} xdotool getmouselocation", display_)).exit_status == 0;
    }
    if (!ready_) stop();
  }
}

Xvfb::~Xvfb() { stop(); }

bool Xvfb::alive() {
  if (pid_ > 0 && waitpid(pid_, nullptr, WNOHANG) != 0) pid_ = -1;  // exited (display taken) and reaped
  return pid_ > 0;
}

void Xvfb::stop() {
  if (pid_ <= 0) return;
  kill(pid_, SIGTERM);
  waitpid(pid_, nullptr, 0);
  pid_ = -1;
}
}  // namespace eti::test
