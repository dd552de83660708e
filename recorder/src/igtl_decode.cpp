#include "eti/recorder/igtl_decode.hpp"

#include <igtlMessageHeader.h>
#include <igtlPositionMessage.h>
#include <igtlTransformMessage.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace eti::recorder {
namespace {
constexpr double kMillimetre_m = 1e-3;
constexpr int kHeaderBodySizeOffset = 42;  // version 2, type 12, device name 20, time stamp 8 bytes
// The library trusts a header's 64-bit body size: its CRC check reads that many bytes, so a size past the body it
// allocated (a size that does not fit an int) reads out of bounds, and a body shorter than the message's fixed fields
// is unpacked past its end. No pose message comes near 64 KiB.
constexpr std::uint64_t kMaxPoseBodySize = 1 << 16;

// The body size a received header declares, read before Unpack() turns the header's bytes to host order.
std::uint64_t declared_body_size(const igtl::MessageHeader::Pointer& header) {
  const auto* bytes = static_cast<const unsigned char*>(header->GetPackPointer()) + kHeaderBodySizeOffset;
  std::uint64_t size = 0;
  for (int i = 0; i < 8; ++i) size = (size << 8) | bytes[i];  // big-endian on the wire
  return size;
}

// Receives the body announced by `header` into `message`; false when the source gives less or the size announced is
// not one a pose message with `fixed_size` bytes of fields can have.
bool receive_body(IgtlByteSource& source, const igtl::MessageHeader::Pointer& header, std::uint64_t size,
                  igtl::MessageBase& message, std::uint64_t fixed_size) {
  if (size < fixed_size || size > kMaxPoseBodySize) return false;
  message.SetMessageHeader(header);
  message.AllocatePack();
  return source.receive(message.GetPackBodyPointer(), message.GetPackBodySize()) == message.GetPackBodySize();
}

IgtlRead read_transform(IgtlByteSource& source, const igtl::MessageHeader::Pointer& header, std::uint64_t size,
                        IgtlPose& pose) {
  igtl::TransformMessage::Pointer message = igtl::TransformMessage::New();
  if (!receive_body(source, header, size, *message, 48)) return IgtlRead::end;  // a 4x3 float matrix
  if (!(message->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) return IgtlRead::other;
  igtl::Matrix4x4 matrix;
  message->GetMatrix(matrix);
  Eigen::Matrix3d rotation;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rotation(r, c) = matrix[r][c];
  const Eigen::Quaterniond q(rotation);
  pose.position_m = {matrix[0][3] * kMillimetre_m, matrix[1][3] * kMillimetre_m, matrix[2][3] * kMillimetre_m};
  pose.orientation_wxyz = {q.w(), q.x(), q.y(), q.z()};
  return IgtlRead::pose;
}

IgtlRead read_position(IgtlByteSource& source, const igtl::MessageHeader::Pointer& header, std::uint64_t size,
                       IgtlPose& pose) {
  igtl::PositionMessage::Pointer message = igtl::PositionMessage::New();
  if (!receive_body(source, header, size, *message, 12)) return IgtlRead::end;  // at least the position
  if (!(message->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) return IgtlRead::other;
  float position[3], quaternion[4];  // quaternion as x, y, z, w
  message->GetPosition(position);
  message->GetQuaternion(quaternion);
  pose.position_m = {position[0] * kMillimetre_m, position[1] * kMillimetre_m, position[2] * kMillimetre_m};
  const double norm = std::sqrt(double(quaternion[0]) * quaternion[0] + double(quaternion[1]) * quaternion[1] +
                                double(quaternion[2]) * quaternion[2] + double(quaternion[3]) * quaternion[3]);
  pose.orientation_wxyz = {quaternion[3] / norm, quaternion[0] / norm, quaternion[1] / norm, quaternion[2] / norm};
  return norm > 0 ? IgtlRead::pose : IgtlRead::other;
}
}  // namespace

int IgtlBufferSource::receive(void* data, int size) {
  const std::size_t count = std::min(static_cast<std::size_t>(std::max(size, 0)), bytes_.size() - offset_);
  if (count > 0) std::memcpy(data, bytes_.data() + offset_, count);
  offset_ += count;
  return static_cast<int>(count);
}

void IgtlBufferSource::skip(int size) {
  offset_ += std::min(static_cast<std::size_t>(std::max(size, 0)), bytes_.size() - offset_);
}

IgtlRead read_igtl_message(IgtlByteSource& source, IgtlPose& pose) {
  igtl::MessageHeader::Pointer header = igtl::MessageHeader::New();
  header->InitPack();
  const int received = source.receive(header->GetPackPointer(), header->GetPackSize());
  if (received <= 0 || received != header->GetPackSize()) return IgtlRead::end;  // closed, or a broken header
  const std::uint64_t body_size = declared_body_size(header);
  header->Unpack();
  igtl::TimeStamp::Pointer stamp = igtl::TimeStamp::New();
  header->GetTimeStamp(stamp);
  pose.device_name = header->GetDeviceName();
  pose.device_time_s = stamp->GetTimeStamp();
  const std::string type = header->GetDeviceType();
  if (type == "TRANSFORM") return read_transform(source, header, body_size, pose);
  if (type == "POSITION") return read_position(source, header, body_size, pose);
  source.skip(header->GetBodySizeToRead());
  return IgtlRead::other;
}
}  // namespace eti::recorder
