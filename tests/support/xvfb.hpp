#pragma once
// A private X server for window tests (the rating viewer, interactive recording), and a child-process spawner.
#include <sys/types.h>

#include <string>
#include <vector>

namespace eti::test {
/// Starts argv[0] with the arguments in a child process, its stdout and stderr sent to /dev/null; the child is
/// terminated if the test process dies first.
pid_t spawn(const std::vector<std::string>& argv);

/// An Xvfb server on a display nobody holds (no lock file), counted ready only once a client (xdotool) is
/// answered: under load, or beside another test's server or a stale socket, the first number may be taken or slow to
/// come up. Not ready when Xvfb or xdotool is missing or no server came up; stopped when destroyed.
class Xvfb {
 public:
  Xvfb();
  ~Xvfb();
  Xvfb(const Xvfb&) = delete;
  Xvfb& operator=(const Xvfb&) = delete;
  bool ready() const { return ready_; }
  const std::string& display() const { return display_; }

 private:
  bool alive();
  void stop();
  pid_t pid_ = -1;
  int number_ = 0;
  std::string display_;
  bool ready_ = false;
};
}  // namespace eti::test
