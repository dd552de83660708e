#pragma once
// A live input source: an OpenIGTLink client receiving TRANSFORM and POSITION messages (from a PLUS server or a
// tracker driver). Each message's device name is mapped to a sensor; positions arrive in millimetres (the
// OpenIGTLink / PLUS convention) and are logged in metres; the message time stamp is the device time, the host's
// monotonic clock at arrival (from connection) the receive time. The source paces the recording to wall time.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "eti/recorder/input_source.hpp"

namespace eti::recorder {

struct IgtlOptions {
  std::string url;                                // igtl://HOST:PORT
  std::map<std::string, std::string> sensor_map;  // device name -> sensor id; every sensor is an em_tracker
  double rate_hz = 120.0;                         // nominal rate logged for every sensor
  double connect_timeout_s = 5.0;
};

/// "DEVICE=SENSOR[,DEVICE=SENSOR...]" -> map; an empty text gives an empty map. Throws eti::Error when malformed.
std::map<std::string, std::string> parse_sensor_map(const std::string& text);

/// Connects (throws eti::Error naming the address when it cannot) and starts receiving on a background thread.
/// The source ends when the server disconnects (ended_by_disconnect() is then true).
std::unique_ptr<InputSource> make_igtl_source(const IgtlOptions& options);

/// A local OpenIGTLink server for tests and demos: listens on a free port of 127.0.0.1 and, once a client
/// connects, sends `sample_count` POSITION messages for `device` at `rate_hz` (paced to wall time) with poses
/// from `pose_at(i)` (metres, converted to millimetres on the wire), then closes the connection.
class IgtlPoseServer {
 public:
  struct Pose {
    std::array<double, 3> position_m{0, 0, 0};
    std::array<double, 4> orientation_wxyz{1, 0, 0, 0};
  };
  IgtlPoseServer(std::string device, double rate_hz, int sample_count, Pose (*pose_at)(int));
  ~IgtlPoseServer();
  IgtlPoseServer(const IgtlPoseServer&) = delete;
  IgtlPoseServer& operator=(const IgtlPoseServer&) = delete;
  int port() const;
  /// Waits until every sample has been sent and the connection closed; returns the number sent.
  int wait();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};
}  // namespace eti::recorder
