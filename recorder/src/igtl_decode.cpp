#include "eti/recorder/igtl_decode.hpp"

#include <igtlMessageHeader.h>
#include <igtlPositionMessage.h>
#include <igtlSensorMessage.h>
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
// is unpacked past its end. No pose or SENSOR message comes near 64 KiB (a SENSOR holds at most 255 values).
constexpr std::uint64_t kMaxPoseBodySize = 1 << 16;

// The body size a received header declares, read before Unpack() turns the header's bytes to host order.
std::uint64_t declared_body_size(const igtl::MessageHeader::Pointer& header) {
  const auto* bytes = static_cast<const unsigned char*>(header->GetPackPointer()) + kHeaderBodySizeOffset;
  std::uint64_t size = 0;
  for (int i = 0; i < 8; ++i) size = (size << 8) | bytes[i];  // big-endian on the wire
  return size;
}

// Receives the body announced by `header` into `message`; false when the source gives less or the size announced is
// not one a message with `fixed_size` bytes of fields can have.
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
IgtlRead read_sensor(IgtlByteSource& source, const igtl::MessageHeader::Pointer& header, std::uint64_t size,
                     IgtlPose& pose) {
  igtl::SensorMessage::Pointer message = igtl::SensorMessage::New();
  constexpr std::uint64_t kFixed = 10;  // length (1 byte), status (1), unit (8)
  if (!receive_body(source, header, size, *message, kFixed)) return IgtlRead::end;
  // The library unpacks as many values as the body's first byte declares: more than the body holds is refused here.
  const unsigned int length = *static_cast<const unsigned char*>(message->GetPackBodyPointer());
  if (kFixed + 8 * std::uint64_t{length} > size) return IgtlRead::other;
  if (!(message->Unpack(1) & igtl::MessageHeader::UNPACK_BODY)) return IgtlRead::other;
  pose.values.resize(length);
  for (unsigned int i = 0; i < length; ++i) {
    pose.values[i] = message->GetValue(i);
    if (!std::isfinite(pose.values[i])) return IgtlRead::other;
  }
  return IgtlRead::sensor;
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
  pose.values.clear();
  pose.device_time_s = stamp->GetTimeStamp();
  const std::string type = header->GetDeviceType();
  if (type == "TRANSFORM") return read_transform(source, header, body_size, pose);
  if (type == "POSITION") return read_position(source, header, body_size, pose);
  if (type == "SENSOR") return read_sensor(source, header, body_size, pose);
  source.skip(header->GetBodySizeToRead());
  return IgtlRead::other;
}

namespace {
std::string packed(igtl::MessageBase& message, const std::string& device, double time_s) {
  message.SetDeviceName(device.c_str());
  igtl::TimeStamp::Pointer stamp = igtl::TimeStamp::New();
  stamp->SetTime(time_s);
  message.SetTimeStamp(stamp);
  message.Pack();
  return {static_cast<const char*>(message.GetPackPointer()), static_cast<std::size_t>(message.GetPackSize())};
}
}  // namespace

std::string pack_igtl_sensor(const std::string& device, double time_s, std::span<const double> values, bool newton) {
  igtl::SensorMessage::Pointer message = igtl::SensorMessage::New();
  message->SetLength(static_cast<unsigned int>(values.size()));
  for (unsigned int i = 0; i < values.size(); ++i) message->SetValue(i, values[i]);
  if (newton) {
    igtl::Unit::Pointer unit = igtl::Unit::New();
    unit->Append(igtl::Unit::SI_DERIVED_NEWTON, 1);
    message->SetUnit(unit);
  }
  return packed(*message, device, time_s);
}

std::string pack_igtl_position(const std::string& device, double time_s, const std::array<double, 3>& position_m,
                               const std::array<double, 4>& orientation_wxyz) {
  igtl::PositionMessage::Pointer message = igtl::PositionMessage::New();
  message->SetPosition(static_cast<float>(position_m[0] / kMillimetre_m),
                       static_cast<float>(position_m[1] / kMillimetre_m),
                       static_cast<float>(position_m[2] / kMillimetre_m));
  message->SetQuaternion(static_cast<float>(orientation_wxyz[1]), static_cast<float>(orientation_wxyz[2]),
                         static_cast<float>(orientation_wxyz[3]), static_cast<float>(orientation_wxyz[0]));
  return packed(*message, device, time_s);
}
}  // namespace eti::recorder
