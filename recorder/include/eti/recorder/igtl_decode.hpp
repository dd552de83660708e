#pragma once
// Decoding of the OpenIGTLink messages the live client reads (TRANSFORM, POSITION, SENSOR; others are skipped), apart
// from the socket: the client feeds it from its connection, the fuzz target and tests from a byte buffer; and the
// packing of the messages it sends (data-schema/igtl-v1.md).
#include <array>
#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace eti::recorder {

/// Where message bytes come from. receive() fills `size` bytes and returns how many it gave (a socket: `size`, or 0
/// when the peer is gone); skip() drops up to `size` bytes.
class IgtlByteSource {
 public:
  virtual ~IgtlByteSource() = default;
  virtual int receive(void* data, int size) = 0;
  virtual void skip(int size) = 0;
};

/// A byte source over a buffer that is kept alive by the caller.
class IgtlBufferSource final : public IgtlByteSource {
 public:
  explicit IgtlBufferSource(std::string_view bytes) : bytes_(bytes) {}
  int receive(void* data, int size) override;
  void skip(int size) override;

 private:
  std::string_view bytes_;
  std::size_t offset_ = 0;
};

/// One message as the client logs it: a pose (position in metres, millimetres on the wire; unit quaternion) or a
/// SENSOR message's values.
struct IgtlPose {
  std::string device_name;
  double device_time_s = 0;  // the message's time stamp
  std::array<double, 3> position_m{0, 0, 0};
  std::array<double, 4> orientation_wxyz{1, 0, 0, 0};
  std::vector<double> values;  // SENSOR: every value, in order (all finite)
};

enum class IgtlRead {
  pose,    // a TRANSFORM or POSITION with a valid body: the pose fields are filled
  sensor,  // a SENSOR with a valid body and finite values: `values` is filled
  other,   // another message type, or a message whose body did not unpack or held a non-finite value: skipped
  end,     // the source closed, sent a header or body cut short, or a pose or SENSOR message whose declared body size
           // no such message has (framing lost): nothing more can be read
};

/// Reads one message from `source`.
IgtlRead read_igtl_message(IgtlByteSource& source, IgtlPose& pose);

/// The wire bytes of one SENSOR message: `values` as float64, time stamp `time_s`, unit newton when `newton`.
std::string pack_igtl_sensor(const std::string& device, double time_s, std::span<const double> values,
                             bool newton = false);
/// The wire bytes of one POSITION message: the position in millimetres (given in metres), quaternion x, y, z, w.
std::string pack_igtl_position(const std::string& device, double time_s, const std::array<double, 3>& position_m,
                               const std::array<double, 4>& orientation_wxyz);
}  // namespace eti::recorder
