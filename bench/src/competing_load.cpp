#include "eti/bench/competing_load.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "eti/common/error.hpp"

namespace eti::bench {
namespace {
[[noreturn]] void spin_forever() {
  prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive the benchmark
  volatile unsigned long counter = 0;
  for (;;) counter = counter + 1;
}
}  // namespace

CompetingLoad::CompetingLoad(int processes) {
  for (int k = 0; k < processes; ++k) {
    const pid_t child = fork();  // the child only spins: nothing it touches needs the parent's other threads
    if (child == 0) spin_forever();
    if (child < 0) {
      const std::string reason = std::strerror(errno);
      stop();
      throw eti::Error("bench: cannot start a competing load process: " + reason);
    }
    children_.push_back(child);
  }
}

CompetingLoad::~CompetingLoad() { stop(); }

void CompetingLoad::stop() {
  for (const pid_t child : children_) kill(child, SIGKILL);
  for (const pid_t child : children_) waitpid(child, nullptr, 0);
  children_.clear();
}
}  // namespace eti::bench
