#pragma once
// Runs a piece of work in a child process, so that a library that crashes or hangs on hostile input (HDF5 1.10 on
// a corrupt file) takes down the child, not the command. The child is forked (no exec): it sees the parent's
// memory as it was, returns a text through a pipe and dies with its parent.
#include <chrono>
#include <functional>
#include <string>

namespace eti {

struct IsolatedRun {
  enum class Status {
    ok,         // the work returned; `output` is what it returned
    failed,     // the work threw; `output` is the exception's message
    crashed,    // the child died of a signal or exited without a result; `signal` names it (0: exit)
    timed_out,  // the child did not finish within the limit and was killed
  };
  Status status = Status::ok;
  std::string output;
  int signal = 0;
};

/// Runs `work` in a forked child with a wall-time limit. In the child, crash signals are not caught (a sanitizer's
/// report would only repeat what `crashed` says), and the child is killed if the parent dies.
/// (A worker of one request: see IsolatedWorker.)
IsolatedRun run_isolated(const std::function<std::string()>& work, std::chrono::milliseconds limit);

/// A child process that serves requests one at a time with `handler`. It is forked at the first call and kept, so
/// a request costs a round trip instead of a fork (and the child keeps the symbols and library state it resolved).
/// A request that crashes or hangs the child ends it (the call says how); the next call forks a new one. A process
/// forked from the owner does not share the owner's child: it starts its own.
class IsolatedWorker {
 public:
  using Handler = std::function<std::string(const std::string& request)>;
  explicit IsolatedWorker(Handler handler) : handler_(std::move(handler)) {}
  IsolatedWorker(const IsolatedWorker&) = delete;
  IsolatedWorker& operator=(const IsolatedWorker&) = delete;
  ~IsolatedWorker();
  IsolatedRun call(const std::string& request, std::chrono::milliseconds limit);

 private:
  void start();
  void stop(bool kill_child);
  Handler handler_;
  int pid_ = -1;
  int owner_ = -1;
  int socket_ = -1;
};

/// "SIGSEGV", "SIGABRT", ... for messages.
std::string signal_name(int signal);
}  // namespace eti
