#include "eti/recorder/igtl_source.hpp"

#include <fmt/format.h>
#include <igtlClientSocket.h>
#include <igtlPositionMessage.h>
#include <igtlServerSocket.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <random>
#include <thread>

#include "eti/common/error.hpp"
#include "eti/recorder/igtl_decode.hpp"

namespace eti::recorder {
namespace {
using Clock = std::chrono::steady_clock;
constexpr double kMillimetre_m = 1e-3;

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

class IgtlSource final : public InputSource {
 public:
  explicit IgtlSource(const IgtlOptions& options) : url_(options.url) {
    if (options.sensor_map.empty())
      throw Error(fmt::format("{}: give the device-name -> sensor map (--sensor-map DEVICE=SENSOR)", url_));
    for (const auto& [device, sensor] : options.sensor_map) {
      size_t index = sensors_.size();
      for (size_t i = 0; i < sensors_.size(); ++i)
        if (sensors_[i].id == sensor) index = i;
      if (index == sensors_.size()) sensors_.push_back({sensor, "em_tracker", options.rate_hz, {}});
      device_to_sensor_[device] = index;
    }
    const auto [host, port] = parse_url(options.url);
    socket_ = igtl::ClientSocket::New();
    const auto deadline = Clock::now() + std::chrono::duration<double>(options.connect_timeout_s);
    while (socket_->ConnectToServer(host.c_str(), port) != 0) {
      if (Clock::now() > deadline) throw Error(fmt::format("cannot connect to {}", url_));
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    start_ = Clock::now();
    receiver_ = std::thread([this] { receive_loop(); });
  }
  ~IgtlSource() override {
    stopping_ = true;
    socket_->CloseSocket();
    if (receiver_.joinable()) receiver_.join();
  }

  const std::vector<SensorInfo>& sensors() const override { return sensors_; }
  std::string description() const override { return url_; }
  bool live() const override { return true; }
  bool ended_by_disconnect() const override { return disconnected_; }

  bool poll(double until_s, std::vector<SensorSample>& out) override {
    std::unique_lock lock(mutex_);
    // Wall-time pacing: wait until the frame's end time has passed (or the connection is gone).
    arrived_.wait_until(lock,
                        start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(until_s)),
                        [&] { return disconnected_.load(); });
    while (!queue_.empty() && queue_.front().receive_time_s <= until_s) {
      out.push_back(std::move(queue_.front()));
      queue_.pop_front();
    }
    if (disconnected_ && !queue_.empty()) {
      // The peer is gone: what is left arrived before it went; hand it out with this frame.
      for (auto& sample : queue_) out.push_back(std::move(sample));
      queue_.clear();
    }
    return !(disconnected_ && queue_.empty());
  }

 private:
  void receive_loop() {
    SocketBytes bytes(*socket_);
    while (!stopping_) {
      IgtlPose pose;
      const IgtlRead read = read_igtl_message(bytes, pose);
      if (read == IgtlRead::end) break;
      const auto found = device_to_sensor_.find(pose.device_name);
      if (read != IgtlRead::pose || found == device_to_sensor_.end()) continue;  // another message, or unmapped
      SensorSample sample;
      sample.sensor = found->second;
      sample.device_time_s = pose.device_time_s;
      sample.position_m = pose.position_m;
      sample.orientation_wxyz = pose.orientation_wxyz;
      std::lock_guard lock(mutex_);
      sample.receive_time_s = std::chrono::duration<double>(Clock::now() - start_).count();
      queue_.push_back(std::move(sample));
    }
    {
      std::lock_guard lock(mutex_);
      disconnected_ = true;
    }
    arrived_.notify_all();
  }

  std::string url_;
  std::vector<SensorInfo> sensors_;
  std::map<std::string, size_t> device_to_sensor_;
  igtl::ClientSocket::Pointer socket_;
  Clock::time_point start_;
  std::thread receiver_;
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::deque<SensorSample> queue_;
  std::atomic<bool> disconnected_{false};
  std::atomic<bool> stopping_{false};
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
};

IgtlPoseServer::IgtlPoseServer(std::string device, double rate_hz, int sample_count, Pose (*pose_at)(int))
    : impl_(std::make_unique<Impl>()) {
  std::mt19937 rng(std::random_device{}());
  std::uniform_int_distribution<int> ports(20000, 60000);
  for (int attempt = 0; attempt < 50 && impl_->port == 0; ++attempt) {
    const int port = ports(rng);
    if (impl_->server->CreateServer(port) == 0) impl_->port = port;
  }
  if (impl_->port == 0) throw Error("IGTL test server: no free port");
  impl_->thread = std::thread([this, device = std::move(device), rate_hz, sample_count, pose_at] {
    igtl::ClientSocket::Pointer client;
    for (int wait = 0; wait < 100 && client.IsNull(); ++wait) client = impl_->server->WaitForConnection(100);
    if (client.IsNull()) return;
    const auto start = Clock::now();
    for (int i = 0; i < sample_count; ++i) {
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(i / rate_hz)));
      const Pose pose = pose_at(i);
      igtl::PositionMessage::Pointer message = igtl::PositionMessage::New();
      message->SetDeviceName(device.c_str());
      message->SetPosition(static_cast<float>(pose.position_m[0] / kMillimetre_m),
                           static_cast<float>(pose.position_m[1] / kMillimetre_m),
                           static_cast<float>(pose.position_m[2] / kMillimetre_m));
      message->SetQuaternion(static_cast<float>(pose.orientation_wxyz[1]), static_cast<float>(pose.orientation_wxyz[2]),
                             static_cast<float>(pose.orientation_wxyz[3]),
                             static_cast<float>(pose.orientation_wxyz[0]));
      igtl::TimeStamp::Pointer stamp = igtl::TimeStamp::New();
      const double device_time_s = 1000.0 + i / rate_hz;
      stamp->SetTime(device_time_s);
      message->SetTimeStamp(stamp);
      message->Pack();
      if (client->Send(message->GetPackPointer(), message->GetPackSize()) == 0) break;
      ++impl_->sent;
    }
    client->CloseSocket();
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
}  // namespace eti::recorder
