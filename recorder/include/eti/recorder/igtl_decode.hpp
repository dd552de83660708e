#pragma once
// Decoding of the OpenIGTLink messages the live client reads (TRANSFORM, POSITION; others are skipped), apart from
// the socket: the client feeds it from its connection, the fuzz target and tests from a byte buffer.
#include <array>
#include <cstddef>
#include <string>
#include <string_view>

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

/// One pose message as the client logs it: position in metres (millimetres on the wire), unit quaternion.
struct IgtlPose {
  std::string device_name;
  double device_time_s = 0;  // the message's time stamp
  std::array<double, 3> position_m{0, 0, 0};
  std::array<double, 4> orientation_wxyz{1, 0, 0, 0};
};

enum class IgtlRead {
  pose,   // a TRANSFORM or POSITION with a valid body: `pose` is filled
  other,  // another message type, or a pose message whose body did not unpack: skipped
  end,    // the source closed, sent a header or body cut short, or a pose message whose declared body size no
          // pose message has (framing lost): nothing more can be read
};

/// Reads one message from `source`.
IgtlRead read_igtl_message(IgtlByteSource& source, IgtlPose& pose);
}  // namespace eti::recorder
