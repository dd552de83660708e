#include "eti/common/isolated_run.hpp"

#include <fmt/format.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <exception>
#include <optional>
#include <string_view>

#include "eti/common/error.hpp"

// A sanitizer's death callback (libFuzzer sets one that records the input as a crash): weak, absent without one.
extern "C" void __sanitizer_set_death_callback(void (*callback)()) __attribute__((weak));

namespace eti {
namespace {
using Clock = std::chrono::steady_clock;

// In a child, a crash is the child's answer: no crash handler or sanitizer callback of the parent's runs for it.
void forget_crash_handlers() {
  for (int crash : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) std::signal(crash, SIG_DFL);
  if (&__sanitizer_set_death_callback != nullptr) __sanitizer_set_death_callback(nullptr);
}
int wait_for(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}
}  // namespace

namespace {
// ---- framing on the worker's socket: an 8-byte length, then the bytes (replies start with a status byte).
bool send_all(int fd, std::string_view data) {
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::send(fd, data.data() + done, data.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

bool send_frame(int fd, std::string_view body) {
  const std::uint64_t size = body.size();
  return send_all(fd, std::string_view(reinterpret_cast<const char*>(&size), sizeof size)) && send_all(fd, body);
}

enum class Received { complete, closed, timed_out };

// Reads exactly `size` bytes, waiting until `deadline` (none when nullopt).
Received receive_exactly(int fd, std::size_t size, std::string& out,
                         std::optional<std::chrono::steady_clock::time_point> deadline) {
  out.resize(size);
  std::size_t done = 0;
  while (done < size) {
    if (deadline) {
      const auto left = std::chrono::ceil<std::chrono::milliseconds>(*deadline - Clock::now());
      if (left.count() <= 0) return Received::timed_out;
      pollfd waiting{fd, POLLIN, 0};
      const int ready = ::poll(&waiting, 1, static_cast<int>(std::min<long long>(left.count(), 1 << 30)));
      if (ready < 0 && errno != EINTR) return Received::closed;
      if (ready <= 0) continue;
    }
    const ssize_t n = ::recv(fd, out.data() + done, size - done, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Received::closed;
    done += static_cast<std::size_t>(n);
  }
  return Received::complete;
}

Received receive_frame(int fd, std::string& body, std::optional<std::chrono::steady_clock::time_point> deadline) {
  std::string header;
  if (const Received got = receive_exactly(fd, sizeof(std::uint64_t), header, deadline); got != Received::complete)
    return got;
  std::uint64_t size = 0;
  std::memcpy(&size, header.data(), sizeof size);
  return receive_exactly(fd, static_cast<std::size_t>(size), body, deadline);
}

[[noreturn]] void serve(const IsolatedWorker::Handler& handler, int fd) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  forget_crash_handlers();
  ::close_range(3, static_cast<unsigned>(fd) - 1, 0);  // the parent's other pipes are not the child's to hold
  ::close_range(static_cast<unsigned>(fd) + 1, ~0U, 0);
  for (std::string request; receive_frame(fd, request, std::nullopt) == Received::complete;) {
    std::string reply(1, '\0');
    try {
      reply += handler(request);
    } catch (const std::exception& e) {
      reply = std::string(1, '\1') + e.what();
    }
    if (!send_frame(fd, reply)) break;
  }
  _exit(0);  // the owner closed its end: no destructors or atexit handlers of the parent's objects
}
}  // namespace

IsolatedWorker::~IsolatedWorker() { stop(false); }

void IsolatedWorker::start() {
  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0)
    throw Error(fmt::format("isolated worker: cannot create a socket pair ({})", std::strerror(errno)));
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw Error(fmt::format("isolated worker: cannot start a child process ({})", std::strerror(errno)));
  }
  if (pid == 0) {
    ::close(fds[0]);
    serve(handler_, fds[1]);
  }
  ::close(fds[1]);
  pid_ = pid;
  owner_ = ::getpid();
  socket_ = fds[0];
}

void IsolatedWorker::stop(bool kill_child) {
  if (pid_ < 0) return;
  if (owner_ == ::getpid()) {
    if (kill_child) ::kill(pid_, SIGKILL);
    ::close(socket_);  // a child still serving reads the end of its requests and exits
    wait_for(pid_);
  } else {
    ::close(socket_);  // inherited from the owner: its child is not ours to end or wait for
  }
  pid_ = -1;
  socket_ = -1;
}

IsolatedRun IsolatedWorker::call(const std::string& request, std::chrono::milliseconds limit) {
  if (pid_ >= 0 && owner_ != ::getpid()) stop(false);
  if (pid_ < 0) start();
  IsolatedRun run;
  std::string reply;
  const Received got =
      send_frame(socket_, request) ? receive_frame(socket_, reply, Clock::now() + limit) : Received::closed;
  if (got == Received::complete && !reply.empty()) {
    run.status = reply[0] == '\0' ? IsolatedRun::Status::ok : IsolatedRun::Status::failed;
    run.output = reply.substr(1);
    return run;
  }
  const pid_t pid = pid_;
  if (got == Received::timed_out) ::kill(pid, SIGKILL);
  ::close(socket_);
  const int status = wait_for(pid);
  pid_ = -1;
  socket_ = -1;
  run.status = got == Received::timed_out ? IsolatedRun::Status::timed_out : IsolatedRun::Status::crashed;
  run.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  return run;
}

IsolatedRun run_isolated(const std::function<std::string()>& work, std::chrono::milliseconds limit) {
  IsolatedWorker worker([&work](const std::string&) { return work(); });
  return worker.call("", limit);
}

std::string signal_name(int signal) {
  switch (signal) {
    case SIGSEGV:
      return "SIGSEGV";
    case SIGBUS:
      return "SIGBUS";
    case SIGABRT:
      return "SIGABRT";
    case SIGFPE:
      return "SIGFPE";
    case SIGILL:
      return "SIGILL";
    case SIGKILL:
      return "SIGKILL";
    case 0:
      return "an exit without a result";
    default:
      return fmt::format("signal {}", signal);
  }
}
}  // namespace eti
