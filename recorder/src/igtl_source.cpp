#include "eti/recorder/igtl_source.hpp"

#include <fmt/format.h>
#include <igtlClientSocket.h>
#include <igtlServerSocket.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <optional>
#include <random>
#include <thread>

#include "eti/common/error.hpp"
#include "eti/recorder/igtl_decode.hpp"

namespace eti::recorder {
namespace {
using Clock = std::chrono::steady_clock;

std::pair<std::string, int> parse_url(const std::string& url) {
  const std::string prefix = "igtl://";
  if (!url.starts_with(prefix)) throw Error(fmt::format("'{}' is not an igtl://HOST:PORT address", url));
  const std::string rest = url.substr(prefix.size());
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0) throw Error(fmt::format("'{}' has no HOST:PORT", url));
  int port = 0;
  try {
    size_t used = 0;
    port = std::stoi(rest.substr(colon + 1), &used);
    if (used != rest.size() - colon - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw Error(fmt::format("'{}': the port is not a number", url));
  }
  if (port < 1 || port > 65535) throw Error(fmt::format("'{}': port {} is out of range", url, port));
  return {rest.substr(0, colon), port};
}

// The client connection as an IGTL byte source; a skipped body is not waited for in full (skipFully = 0).
class SocketBytes final : public IgtlByteSource {
 public:
  explicit SocketBytes(igtl::Socket& socket) : socket_(socket) {}
  int receive(void* data, int size) override { return socket_.Receive(data, size); }
  void skip(int size) override { socket_.Skip(size, 0); }

 private:
  igtl::Socket& socket_;
};

// The client socket. igtl::ClientSocket::ConnectToServer reports a failure on std::cerr itself (igtlErrorMacro, which
// no switch turns off) and loses its reason (errno) when it shuts the socket; igtl::Socket never closes its
// descriptor. This one connects through the same socket calls, keeps the reason, and closes what it opened.
class QuietClientSocket final : public igtl::ClientSocket {
 public:
  typedef QuietClientSocket Self;
  typedef igtl::SmartPointer<Self> Pointer;
  igtlTypeMacro(QuietClientSocket, igtl::ClientSocket);
  igtlNewMacro(QuietClientSocket);

  /// 0 when connected, else the errno of the failure (EHOSTUNREACH when the host name does not resolve).
  int connect_to(const std::string& host, int port) {
    errno = 0;
    m_SocketDescriptor = CreateSocket();
    if (m_SocketDescriptor < 0) return errno != 0 ? errno : EMFILE;
    if (Connect(m_SocketDescriptor, host.c_str(), port) == 0) return 0;
    const int error = errno != 0 ? errno : EHOSTUNREACH;
    ::close(m_SocketDescriptor);
    m_SocketDescriptor = -1;
    return error;
  }
  /// Ends both directions (a blocked Receive returns); the destructor closes the descriptor.
  void shut_down() {
    if (m_SocketDescriptor >= 0) ::shutdown(m_SocketDescriptor, SHUT_RDWR);
  }

 protected:
  QuietClientSocket() = default;
  ~QuietClientSocket() override {
    if (m_SocketDescriptor >= 0) ::close(m_SocketDescriptor);
    m_SocketDescriptor = -1;
  }
};

// Connects, retrying a refused connection until `timeout_s` has passed; throws eti::Error with the last reason.
QuietClientSocket::Pointer connect_to(const std::string& host, int port, double timeout_s) {
  QuietClientSocket::Pointer socket = QuietClientSocket::New();
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (true) {
    const int error = socket->connect_to(host, port);
    if (error == 0) return socket;
    if (Clock::now() > deadline)
      throw Error(fmt::format("cannot connect to {}:{}: {}", host, port, std::strerror(error)));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

// The time stamp a sample is simulated at, on the receive clock (seconds from the connection): its device time
// plus the smallest receive - device offset the sensor has shown (its least-delayed message), never before the
// sensor's previous stamp and never after its arrival. A message whose device time does not advance (a sender that
// stamps nothing) or steps back (a device clock reset, which restarts the offset) is stamped with its arrival.
class StampClock {
 public:
  double stamp(double device_s, double receive_s) {
    const bool advances = started_ && device_s > last_device_s_;
    if (!advances) offset_s_ = receive_s - device_s;
    offset_s_ = std::min(offset_s_, receive_s - device_s);
    started_ = true;
    last_device_s_ = device_s;
    last_stamp_s_ = std::clamp(advances ? device_s + offset_s_ : receive_s, last_stamp_s_, receive_s);
    return last_stamp_s_;
  }

 private:
  bool started_ = false;
  double last_device_s_ = 0, offset_s_ = 0, last_stamp_s_ = 0;
};

// Sends a frame's haptic ticks back to the peer, one SENSOR (force) and one POSITION (proxy) message per tick,
// each at its tick's trial time plus two frame periods on the connection's clock: a frame's ticks are known once the
// frame has been stepped, at most a frame period after the tick plus the frame's compute time, so a simulation that
// keeps real time delivers them at the haptic loop's rate. Ticks already late are sent at once, in order. The
// destructor sends what is queued (waiting for its times) unless the peer is gone.
class FeedbackSender {
 public:
  FeedbackSender(igtl::Socket& socket, Clock::time_point start) : socket_(socket), start_(start) {
    thread_ = std::thread([this] { run(); });
  }
  ~FeedbackSender() {
    finish(Clock::now());
    thread_.join();
  }
  /// Sends what is queued, then stops; false when that has not happened by `deadline` (a peer that stops reading
  /// blocks the send: shutting the socket down ends it).
  bool finish(Clock::time_point deadline) {
    std::unique_lock lock(mutex_);
    stopping_ = true;
    wake_.notify_all();
    return done_cv_.wait_until(lock, deadline, [&] { return done_; });
  }
  FeedbackSender(const FeedbackSender&) = delete;
  FeedbackSender& operator=(const FeedbackSender&) = delete;

  void push(const FrameFeedback& feedback) {
    if (feedback.haptic.empty()) return;
    {
      std::lock_guard lock(mutex_);
      if (failed_) return;
      for (const HapticRow& row : feedback.haptic)
        items_.push_back({row.time_s + 2.0 * feedback.dt_s, row.time_s, row.force_N, feedback.proxy});
    }
    wake_.notify_all();
  }

 private:
  struct Item {
    double due_s, time_s;
    std::array<double, 3> force_N;
    std::optional<FrameFeedback::Pose> proxy;
  };

  void run() {
    send_queued();
    std::lock_guard lock(mutex_);
    done_ = true;
    done_cv_.notify_all();
  }

  void send_queued() {
    std::unique_lock lock(mutex_);
    while (true) {
      wake_.wait(lock, [&] { return stopping_ || !items_.empty(); });
      if (items_.empty()) return;
      const Item item = items_.front();
      items_.pop_front();
      lock.unlock();
      std::this_thread::sleep_until(
          start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(item.due_s)));
      std::string bytes = pack_igtl_sensor(kIgtlForceDevice, item.time_s, item.force_N, true);
      if (item.proxy)
        bytes +=
            pack_igtl_position(kIgtlProxyDevice, item.time_s, item.proxy->position_m, item.proxy->orientation_wxyz);
      const bool sent = socket_.Send(bytes.data(), static_cast<int>(bytes.size())) != 0;
      lock.lock();
      if (!sent) {  // the peer is gone: nothing more can reach it
        failed_ = true;
        items_.clear();
        return;
      }
    }
  }

  igtl::Socket& socket_;
  Clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable wake_, done_cv_;
  std::deque<Item> items_;
  bool stopping_ = false, failed_ = false, done_ = false;
  std::thread thread_;
};

// The live client. poll(until) waits until `until` has passed on the connection's clock (or the peer is gone) and
// hands out, in arrival order, every queued sample whose stamp (StampClock) is at or before `until`: each frame
// simulates the samples its time span holds, however late it runs. After a disconnect the frames run as fast as the
// simulation goes until every sample received has been handed out; the source then ends.
class IgtlSource final : public InputSource {
 public:
  explicit IgtlSource(const IgtlOptions& options) : url_(options.url) {
    if (options.sensor_map.empty())
      throw Error(fmt::format("{}: give the device-name -> sensor map (--sensor-map DEVICE=SENSOR)", url_));
    for (const auto& [device, sensor] : options.sensor_map) {
      size_t index = sensors_.size();
      for (size_t i = 0; i < sensors_.size(); ++i)
        if (sensors_[i].id == sensor) index = i;
      if (index == sensors_.size()) {
        const bool hand = sensor == kIgtlHandControllerSensor;
        sensors_.push_back({sensor, hand ? "hand_controller" : "em_tracker", options.rate_hz,
                            hand ? kHandControllerChannels : std::vector<std::string>{}});
        clocks_.emplace_back();
      }
      device_to_sensor_[device] = index;
    }
    const auto [host, port] = parse_url(options.url);
    socket_ = connect_to(host, port, options.connect_timeout_s);
    start_ = Clock::now();
    sender_.emplace(*socket_, start_);
    receiver_ = std::thread([this] { receive_loop(); });
  }
  ~IgtlSource() override {
    // The last frames' ticks go out while the peer listens; a peer that stopped reading does not hold the end up.
    if (!sender_->finish(Clock::now() + std::chrono::seconds(1))) socket_->shut_down();
    sender_.reset();
    socket_->shut_down();
    receiver_.join();
  }
  IgtlSource(const IgtlSource&) = delete;
  IgtlSource& operator=(const IgtlSource&) = delete;

  const std::vector<SensorInfo>& sensors() const override { return sensors_; }
  std::string description() const override { return url_; }
  bool live() const override { return true; }
  bool ended_by_disconnect() const override { return disconnected_; }
  std::optional<double> clock_s() const override {
    return std::chrono::duration<double>(Clock::now() - start_).count();
  }
  void feed_back(const FrameFeedback& feedback) override { sender_->push(feedback); }

  bool poll(double until_s, std::vector<SensorSample>& out) override {
    std::unique_lock lock(mutex_);
    arrived_.wait_until(lock,
                        start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(until_s)),
                        [&] { return disconnected_.load(); });
    auto kept = queue_.begin();
    for (auto it = queue_.begin(); it != queue_.end(); ++it) {
      if (it->stamp_s <= until_s) {
        out.push_back(std::move(it->sample));
      } else {
        if (kept != it) *kept = std::move(*it);
        ++kept;
      }
    }
    queue_.erase(kept, queue_.end());
    return !(disconnected_ && queue_.empty());
  }

 private:
  struct Queued {
    double stamp_s;
    SensorSample sample;
  };

  // The sample a message gives its sensor, or nullopt when the message is not one that sensor reads.
  std::optional<SensorSample> sample_of(IgtlRead read, IgtlPose& message, size_t sensor) const {
    const bool hand = !sensors_[sensor].activation_names.empty();
    if (read != (hand ? IgtlRead::sensor : IgtlRead::pose)) return std::nullopt;
    SensorSample sample;
    sample.sensor = sensor;
    sample.device_time_s = message.device_time_s;
    if (hand) {
      sample.activation = std::move(message.values);
      sample.activation.resize(kHandControllerChannels.size(), 0.0);  // missing channels read as rest
    } else {
      sample.position_m = message.position_m;
      sample.orientation_wxyz = message.orientation_wxyz;
    }
    return sample;
  }

  void receive_loop() {
    SocketBytes bytes(*socket_);
    while (true) {
      IgtlPose message;
      const IgtlRead read = read_igtl_message(bytes, message);
      if (read == IgtlRead::end) break;
      const auto found = device_to_sensor_.find(message.device_name);
      if (found == device_to_sensor_.end()) continue;  // an unmapped device
      std::optional<SensorSample> sample = sample_of(read, message, found->second);
      if (!sample) continue;
      std::lock_guard lock(mutex_);
      sample->receive_time_s = std::chrono::duration<double>(Clock::now() - start_).count();
      const double stamp_s = clocks_[sample->sensor].stamp(sample->device_time_s, sample->receive_time_s);
      queue_.push_back({stamp_s, std::move(*sample)});
    }
    {
      std::lock_guard lock(mutex_);
      disconnected_ = true;
    }
    arrived_.notify_all();
  }

  std::string url_;
  std::vector<SensorInfo> sensors_;
  std::vector<StampClock> clocks_;  // one per sensor, used under mutex_
  std::map<std::string, size_t> device_to_sensor_;
  QuietClientSocket::Pointer socket_;
  Clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<Queued> queue_;
  std::atomic<bool> disconnected_{false};
  std::optional<FeedbackSender> sender_;
  std::thread receiver_;
};
}  // namespace

std::map<std::string, std::string> parse_sensor_map(const std::string& text) {
  std::map<std::string, std::string> map;
  size_t start = 0;
  while (start < text.size()) {
    size_t comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    const std::string pair = text.substr(start, comma - start);
    const size_t equals = pair.find('=');
    if (equals == std::string::npos || equals == 0 || equals + 1 == pair.size())
      throw Error(fmt::format("sensor map entry '{}' is not DEVICE=SENSOR", pair));
    map[pair.substr(0, equals)] = pair.substr(equals + 1);
    start = comma + 1;
  }
  return map;
}

std::unique_ptr<InputSource> make_igtl_source(const IgtlOptions& options) {
  return std::make_unique<IgtlSource>(options);
}

struct IgtlPoseServer::Impl {
  igtl::ServerSocket::Pointer server = igtl::ServerSocket::New();
  int port = 0;
  std::thread thread;
  std::atomic<int> sent{0};
  std::vector<Received> received;

  // Sends the poses, paced to wall time, while a second thread keeps what the client sends.
  void serve(const std::string& device, double rate_hz, int sample_count, const std::function<Pose(int)>& pose_at,
             bool close_after_sending, const std::function<std::vector<double>(int)>& hand_at) {
    igtl::ClientSocket::Pointer client;
    for (int wait = 0; wait < 100 && client.IsNull(); ++wait) client = server->WaitForConnection(100);
    if (client.IsNull()) return;
    const auto start = Clock::now();
    std::thread reader([&] {
      SocketBytes bytes(*client);
      while (true) {
        Received message;
        message.kind = read_igtl_message(bytes, message.message);
        if (message.kind == IgtlRead::end) break;
        message.arrival_s = std::chrono::duration<double>(Clock::now() - start).count();
        received.push_back(std::move(message));
      }
    });
    for (int i = 0; i < sample_count; ++i) {
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(i / rate_hz)));
      const double device_time_s = 1000.0 + i / rate_hz;
      const Pose pose = pose_at(i);
      std::string bytes = pack_igtl_position(device, device_time_s, pose.position_m, pose.orientation_wxyz);
      if (hand_at) bytes += pack_igtl_sensor(kIgtlHandControllerSensor, device_time_s, hand_at(i));
      if (client->Send(bytes.data(), static_cast<int>(bytes.size())) == 0) break;
      ++sent;
    }
    if (close_after_sending) client->CloseSocket();
    reader.join();  // the client closed the connection, or it was closed here
    client->CloseSocket();
  }
};

IgtlPoseServer::IgtlPoseServer(std::string device, double rate_hz, int sample_count, std::function<Pose(int)> pose_at,
                               bool close_after_sending, std::function<std::vector<double>(int)> hand_at)
    : impl_(std::make_unique<Impl>()) {
  std::mt19937 rng(std::random_device{}());
  std::uniform_int_distribution<int> ports(20000, 60000);
  for (int attempt = 0; attempt < 50 && impl_->port == 0; ++attempt) {
    const int port = ports(rng);
    if (impl_->server->CreateServer(port) == 0) impl_->port = port;
  }
  if (impl_->port == 0) throw Error("IGTL test server: no free port");
  impl_->thread = std::thread([this, device = std::move(device), rate_hz, sample_count, pose_at = std::move(pose_at),
                               close_after_sending, hand_at = std::move(hand_at)] {
    impl_->serve(device, rate_hz, sample_count, pose_at, close_after_sending, hand_at);
  });
}

IgtlPoseServer::~IgtlPoseServer() {
  if (impl_->thread.joinable()) impl_->thread.join();
  impl_->server->CloseSocket();
}

int IgtlPoseServer::port() const { return impl_->port; }

int IgtlPoseServer::wait() {
  if (impl_->thread.joinable()) impl_->thread.join();
  return impl_->sent;
}

const std::vector<IgtlPoseServer::Received>& IgtlPoseServer::received() const { return impl_->received; }
}  // namespace eti::recorder
