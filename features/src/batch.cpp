#include "eti/features/batch.hpp"

#include <fmt/format.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string_view>

#include "eti/common/error.hpp"
#include "eti/common/posix_io.hpp"

namespace eti::features {
namespace fs = std::filesystem;

std::vector<fs::path> collect_trial_logs(const std::vector<fs::path>& inputs) {
  std::vector<fs::path> logs;
  for (const fs::path& input : inputs) {
    std::error_code error;
    if (!fs::is_directory(input, error)) {
      logs.push_back(input);
      continue;
    }
    std::vector<fs::path> found;
    for (fs::recursive_directory_iterator it(input, fs::directory_options::skip_permission_denied, error), end;
         !error && it != end; it.increment(error))
      if (it->path().extension() == ".h5" && !it->is_directory()) found.push_back(it->path());
    if (error) throw Error(fmt::format("{}: cannot list directory ({})", input.string(), error.message()));
    if (found.empty()) throw Error(fmt::format("{}: no *.h5 trial logs in this directory", input.string()));
    std::sort(found.begin(), found.end());
    logs.insert(logs.end(), found.begin(), found.end());
  }
  return logs;
}

namespace {
// ---- a FeatureRow through a pipe: length-prefixed strings, presence byte + raw double bits.
void put_bytes(std::string& out, const void* data, std::size_t size) {
  out.append(static_cast<const char*>(data), size);
}
void put_string(std::string& out, const std::string& text) {
  const std::uint64_t size = text.size();
  put_bytes(out, &size, sizeof size);
  out += text;
}
std::string serialize_row(std::uint64_t index, const FeatureRow& row) {
  std::string body;
  put_bytes(body, &index, sizeof index);
  for (const std::string* text : {&row.trial_id, &row.subject_id, &row.session_id, &row.condition, &row.outcome,
                                  &row.features_version, &row.log_error})
    put_string(body, *text);
  for (std::size_t i = 0; i < kFeatureCount; ++i) {
    const char present = row.values[i].has_value() ? 1 : 0;
    const double value = row.values[i].value_or(0.0);
    put_bytes(body, &present, 1);
    put_bytes(body, &value, sizeof value);
    put_string(body, row.na_reasons[i]);
  }
  std::string message;
  const std::uint64_t size = body.size();
  put_bytes(message, &size, sizeof size);
  return message + body;
}

class Reader {
 public:
  explicit Reader(std::string_view data) : data_(data) {}
  template <class T>
  T get() {
    T value;
    std::memcpy(&value, take(sizeof value).data(), sizeof value);
    return value;
  }
  std::string text() { return std::string(take(get<std::uint64_t>())); }

 private:
  std::string_view take(std::size_t size) {
    if (size > data_.size()) throw Error("features batch: a worker sent a truncated row");
    std::string_view part = data_.substr(0, size);
    data_.remove_prefix(size);
    return part;
  }
  std::string_view data_;
};

FeatureRow deserialize_row(std::string_view body, std::uint64_t& index) {
  Reader reader(body);
  index = reader.get<std::uint64_t>();
  FeatureRow row;
  for (std::string* text : {&row.trial_id, &row.subject_id, &row.session_id, &row.condition, &row.outcome,
                            &row.features_version, &row.log_error})
    *text = reader.text();
  for (std::size_t i = 0; i < kFeatureCount; ++i) {
    const char present = reader.get<char>();
    const double value = reader.get<double>();
    if (present != 0) row.values[i] = value;
    row.na_reasons[i] = reader.text();
  }
  return row;
}

struct Worker {
  pid_t pid = -1;
  int fd = -1;
  std::string buffer;
};

// The rows being filled, which of them a worker has sent, and the progress callback's count.
struct BatchRows {
  const std::vector<fs::path>& logs;
  const BatchOptions& options;
  std::vector<FeatureRow> rows = std::vector<FeatureRow>(logs.size());
  std::vector<bool> received = std::vector<bool>(logs.size(), false);
  std::size_t finished = 0;

  void report_progress() {
    ++finished;
    if (options.progress) options.progress(finished, logs.size());
  }
};

// Forks the workers; worker w extracts logs w, w + workers, ... and writes each row to its pipe.
std::vector<Worker> start_workers(const std::vector<fs::path>& logs, const FeatureParameters& params,
                                  unsigned workers) {
  std::vector<Worker> pool(workers);
  for (unsigned w = 0; w < workers; ++w) {
    int fds[2];
    if (pipe(fds) != 0) throw Error("features batch: cannot create a pipe");
    const pid_t pid = fork();
    if (pid < 0) throw Error("features batch: cannot start a worker process");
    if (pid == 0) {
      ::close(fds[0]);
      for (unsigned other = 0; other < w; ++other) ::close(pool[other].fd);
      for (std::size_t i = w; i < logs.size(); i += workers) {
        const FeatureRow row = extract_features(logs[i], params);
        if (!write_all(fds[1], serialize_row(i, row))) _exit(2);
      }
      ::close(fds[1]);
      _exit(0);  // no destructors or atexit handlers of the parent's objects in the child
    }
    ::close(fds[1]);
    pool[w].pid = pid;
    pool[w].fd = fds[0];
  }
  return pool;
}

// Takes every complete row message off the front of a worker's buffer.
void take_complete_rows(Worker& worker, BatchRows& batch) {
  while (worker.buffer.size() >= sizeof(std::uint64_t)) {
    std::uint64_t size = 0;
    std::memcpy(&size, worker.buffer.data(), sizeof size);
    if (worker.buffer.size() < sizeof size + size) break;
    std::uint64_t index = 0;
    FeatureRow row = deserialize_row(std::string_view(worker.buffer).substr(sizeof size, size), index);
    worker.buffer.erase(0, sizeof size + size);
    if (index >= batch.logs.size()) throw Error("features batch: a worker sent an unknown row");
    row.source = batch.logs[index].string();
    batch.rows[index] = std::move(row);
    batch.received[index] = true;
    batch.report_progress();
  }
}

// Reads the workers' pipes until every one has closed.
void receive_rows(std::vector<Worker>& pool, BatchRows& batch) {
  std::size_t open_pipes = pool.size();
  std::vector<char> chunk(1 << 16);
  while (open_pipes > 0) {
    std::vector<pollfd> waiting;
    for (const Worker& worker : pool)
      if (worker.fd >= 0) waiting.push_back({worker.fd, POLLIN, 0});
    if (poll(waiting.data(), waiting.size(), -1) < 0) {
      if (errno == EINTR) continue;
      throw Error("features batch: poll failed");
    }
    for (Worker& worker : pool) {
      if (worker.fd < 0) continue;
      const auto ready =
          std::find_if(waiting.begin(), waiting.end(), [&](const pollfd& p) { return p.fd == worker.fd; });
      if (ready == waiting.end() || ready->revents == 0) continue;
      const ssize_t n = ::read(worker.fd, chunk.data(), chunk.size());
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        ::close(worker.fd);
        worker.fd = -1;
        --open_pipes;
        continue;
      }
      worker.buffer.append(chunk.data(), static_cast<std::size_t>(n));
      take_complete_rows(worker, batch);
    }
  }
}

void reap_workers(const std::vector<Worker>& pool) {
  for (const Worker& worker : pool) {
    int status = 0;
    waitpid(worker.pid, &status, 0);
  }
}

// A worker that died (killed, out of memory) leaves its remaining logs: do them here.
void extract_unreceived(const FeatureParameters& params, BatchRows& batch) {
  for (std::size_t i = 0; i < batch.logs.size(); ++i) {
    if (batch.received[i]) continue;
    batch.rows[i] = extract_features(batch.logs[i], params);
    batch.report_progress();
  }
}
}  // namespace

// Worker PROCESSES, not threads: Debian's HDF5 1.10 serialises every call in a process behind one global lock,
// so threads cannot read two logs at once. Each worker takes every k-th log and streams its rows back.
std::vector<FeatureRow> extract_batch(const std::vector<fs::path>& logs, const FeatureParameters& params,
                                      const BatchOptions& options) {
  BatchRows batch{logs, options};
  const unsigned workers =
      std::clamp<unsigned>(options.threads, 1, static_cast<unsigned>(std::max<std::size_t>(1, logs.size())));
  if (workers == 1) {
    for (std::size_t i = 0; i < logs.size(); ++i) {
      batch.rows[i] = extract_features(logs[i], params);
      batch.report_progress();
    }
    return std::move(batch.rows);
  }
  std::vector<Worker> pool = start_workers(logs, params, workers);
  receive_rows(pool, batch);
  reap_workers(pool);
  extract_unreceived(params, batch);
  return std::move(batch.rows);
}
}  // namespace eti::features
