#pragma once
// A live input source: an OpenIGTLink client receiving TRANSFORM and POSITION messages (from a PLUS server or a
// tracker driver) and the hand controller's SENSOR messages, and sending the haptic force and the proxy pose back
// (data-schema/igtl-v1.md). Each message's device name is mapped to a sensor; positions arrive in millimetres (the
// OpenIGTLink / PLUS convention) and are logged in metres; the message time stamp is the device time, the host's
// monotonic clock at arrival (from connection) the receive time. The source paces the recording to wall time and
// hands every sample to the frame its time stamp falls in (see IgtlSource in igtl_source.cpp).
#include <array>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "eti/recorder/igtl_decode.hpp"
#include "eti/recorder/input_source.hpp"

namespace eti::recorder {

/// The sensor id that makes a sensor the hand controller: fed by SENSOR messages, logged with the
/// kHandControllerChannels activations.
inline constexpr const char* kIgtlHandControllerSensor = "hand_controller";
/// The device names of the messages the client sends back, one pair per haptic tick (data-schema/igtl-v1.md).
inline constexpr const char* kIgtlForceDevice = "eti_haptic_force";
inline constexpr const char* kIgtlProxyDevice = "eti_haptic_proxy";

struct IgtlOptions {
  std::string url;                                // igtl://HOST:PORT
  std::map<std::string, std::string> sensor_map;  // device name -> sensor id
  double rate_hz = 120.0;                         // nominal rate logged for every sensor
  double connect_timeout_s = 5.0;                 // a refused connection is retried this long
};

/// "DEVICE=SENSOR[,DEVICE=SENSOR...]" -> map; an empty text gives an empty map. Throws eti::Error when malformed.
std::map<std::string, std::string> parse_sensor_map(const std::string& text);

/// Connects (throws eti::Error "cannot connect to HOST:PORT: REASON" when it cannot; the library's own messages are
/// not shown) and starts receiving on a background thread. The source ends when the server disconnects
/// (ended_by_disconnect() is then true) and every sample received has been handed to a frame.
std::unique_ptr<InputSource> make_igtl_source(const IgtlOptions& options);

/// A local OpenIGTLink server for tests and demos: listens on a free port of 127.0.0.1 and, once a client
/// connects, sends `sample_count` POSITION messages for `device` at `rate_hz` (paced to wall time) with poses
/// from `pose_at(i)` (metres, converted to millimetres on the wire), each followed by a SENSOR message for the
/// device hand_controller with the values `hand_at(i)` when `hand_at` is given, and keeps every message the client
/// sends. With `close_after_sending` it then closes the connection; else it waits for the client to close it.
class IgtlPoseServer {
 public:
  struct Pose {
    std::array<double, 3> position_m{0, 0, 0};
    std::array<double, 4> orientation_wxyz{1, 0, 0, 0};
  };
  /// A message the client sent, with its arrival time (s, from the connection) and decoded content.
  struct Received {
    double arrival_s = 0;
    IgtlRead kind = IgtlRead::other;
    IgtlPose message;
  };
  IgtlPoseServer(std::string device, double rate_hz, int sample_count, std::function<Pose(int)> pose_at,
                 bool close_after_sending = true, std::function<std::vector<double>(int)> hand_at = {});
  ~IgtlPoseServer();
  IgtlPoseServer(const IgtlPoseServer&) = delete;
  IgtlPoseServer& operator=(const IgtlPoseServer&) = delete;
  int port() const;
  /// Waits until every sample has been sent and the connection closed; returns the number sent.
  int wait();
  /// What the client sent, in arrival order; call after wait().
  const std::vector<Received>& received() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};
}  // namespace eti::recorder
